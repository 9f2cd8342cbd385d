"""The sweep file (TOML): a scene, the parameters to vary, the design, the outputs.

Parameters are named by the scene's own keys, ``table.key`` (``placement.x_mm``,
``tripod.leg_min_mm``) or ``table.key[i]`` for one entry of a list
(``serial.joint_max_deg[1]``); their values are in the key's unit (the suffix: ``_mm``,
``_deg``, ``_mm_per_rad``; none for integers such as ``det_j_sign``). A design point is
applied to the scene file's parsed TOML and the result is validated by
:func:`kinematics.config.scene_from_dict`, so every scene key is a parameter and a point
with invalid values fails exactly as the scene file would. See ``assets/sweeps/`` and the
README ("Sweeps") for complete, commented examples.

Every invalid value of the sweep file raises :class:`SpecError` naming the field, its unit
and the allowed range.
"""

from __future__ import annotations

import copy
import hashlib
import json
import math
import re
import sys
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from kinematics.config import DEFAULT_SCENE, scene_from_dict
from kinematics.params import ConfigError, Scene
from kinematics.scene_file import to_schema1

from . import SCHEMA_VERSION

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib

DESIGNS = ("grid", "random", "sobol")
#: Scene tables whose keys can be swept (the named-pose and obstacle arrays cannot).
TABLES = ("tripod", "turntable", "serial", "placement", "pose", "covering")
LAYER_NAMES = (
    "tripod_workspace",
    "tripod_area",
    "tripod_link_collisions",
    "tripod_workspace_swept",
    "tripod_area_swept",
    "serial_workspace",
    "serial_area",
)
REACH_MODES = ("none", "pose", "swept")
CURRENT = "current"  #: pose-set entry meaning the scene's current pose and placement
MAX_POINTS = 10_000_000
_KEY_RE = re.compile(r"^([a-z]+)\.([a-z0-9_]+)(?:\[(\d+)\])?$")
_NAME_RE = re.compile(r"^[A-Za-z0-9_-]+$")


class SpecError(ConfigError):
    """Invalid sweep file: the message names the field, its unit and the allowed range."""


def unit_of(key: str) -> str:
    """The unit a scene key's values are in, from its suffix ('mm', 'deg', 'mm/rad', '')."""
    name = key.split("[")[0]
    if name.endswith("_mm_per_rad"):
        return "mm/rad"
    if name.endswith("_mm"):
        return "mm"
    if name.endswith("_deg"):
        return "deg"
    return ""


def _u(unit: str) -> str:
    return f" {unit}" if unit else ""


@dataclass(frozen=True)
class Parameter:
    """One swept scene key: a range [lo, hi] (``steps`` values on a grid) or a value list."""

    key: str  # "table.name" or "table.name[i]"
    lo: float | None = None
    hi: float | None = None
    steps: int | None = None
    values: tuple[float, ...] | None = None

    @property
    def table(self) -> str:
        return self.key.split(".", 1)[0]

    @property
    def name(self) -> str:
        return self.key.split(".", 1)[1].split("[")[0]

    @property
    def index(self) -> int | None:
        m = _KEY_RE.match(self.key)
        return int(m.group(3)) if m and m.group(3) is not None else None

    @property
    def unit(self) -> str:
        return unit_of(self.key)

    def grid_values(self) -> np.ndarray:
        """The values of a full-grid design [key's unit]."""
        if self.values is not None:
            return np.array(self.values, dtype=np.float64)
        assert self.lo is not None and self.hi is not None
        n = self.steps or 1
        if n == 1:
            return np.array([0.5 * (self.lo + self.hi)])
        return np.linspace(self.lo, self.hi, n)

    def from_unit(self, u: np.ndarray | float) -> np.ndarray:
        """Map u ∈ [0, 1) to the parameter: lo + u·(hi − lo), or the ⌊u·n⌋-th listed value."""
        u = np.asarray(u, dtype=np.float64)
        if self.values is not None:
            vals = np.array(self.values, dtype=np.float64)
            return vals[np.minimum((u * len(vals)).astype(np.int64), len(vals) - 1)]
        assert self.lo is not None and self.hi is not None
        return self.lo + u * (self.hi - self.lo)

    def to_json(self) -> dict:
        if self.values is not None:
            return {"values": list(self.values)}
        return {"min": self.lo, "max": self.hi, "steps": self.steps}


@dataclass(frozen=True)
class PlacementOutput:
    """Verdict and distance of eq. (56) for named pose sets (worst pose of each set)."""

    sets: tuple[tuple[str, tuple[str, ...]], ...]
    tripod_area: str = "pose"  # "pose": the area at each pose's φ; "swept": over every φ
    voxels: str = "possible"  # "possible" (inner ∪ boundary) or "certain"
    diagonal: str = "paper"  # k = √2 ("paper") or √3 ("cube")


@dataclass(frozen=True)
class TrajectoryInput:
    """A trajectory file named in the sweep; its text travels with the spec (workers need
    no file system)."""

    label: str
    source: str
    text: str


@dataclass(frozen=True)
class Outputs:
    volumes: tuple[str, ...] = ()
    placement: PlacementOutput | None = None
    shared_reach: str = "none"  # "none" | "pose" (tripod workspace at the pose's φ) | "swept"
    reach_zone: tuple[float, ...] | None = None  # (x0, y0, z0, x1, y1, z1) [m] in frame 0
    trajectories: tuple[TrajectoryInput, ...] = ()

    def to_json(self) -> dict:
        pl = self.placement
        return {
            "volumes": list(self.volumes),
            "placement": None
            if pl is None
            else {
                "sets": {k: list(v) for k, v in pl.sets},
                "tripod_area": pl.tripod_area,
                "voxels": pl.voxels,
                "diagonal": pl.diagonal,
            },
            "shared_reach": self.shared_reach,
            "reach_zone_m": None if self.reach_zone is None else list(self.reach_zone),
            "trajectories": [
                {"label": t.label, "source": t.source, "sha256": _sha(t.text)}
                for t in self.trajectories
            ],
        }


@dataclass(frozen=True)
class SweepSpec:
    """A validated sweep file."""

    name: str
    scene_source: str
    scene_text: str
    design: str
    parameters: tuple[Parameter, ...]
    outputs: Outputs
    n: int | None = None
    seed: int | None = None
    points_per_task: int | None = None  # None: guided, 0.1 to 1 s of work per task
    source: str = "<dict>"
    _scene_data: dict = field(default_factory=dict, compare=False, repr=False)

    def scene_data(self) -> dict:
        """A copy of the scene file's parsed TOML that :func:`apply_parameters` may change
        (tables copied; lists are copied there before an entry is set)."""
        return {k: dict(v) if isinstance(v, dict) else v for k, v in self._scene_data.items()}

    @property
    def keys(self) -> tuple[str, ...]:
        return tuple(p.key for p in self.parameters)

    def to_json(self) -> dict:
        """Everything the results depend on (run options and the name excluded)."""
        return {
            "schema_version": SCHEMA_VERSION,
            "scene_sha256": _sha(self.scene_text),
            "design": {"kind": self.design, "n": self.n, "seed": self.seed},
            "parameters": {p.key: p.to_json() for p in self.parameters},
            "outputs": self.outputs.to_json(),
        }

    @property
    def hash(self) -> str:
        """sha256 (16 hex digits) of :meth:`to_json`: a store remembers the spec it serves."""
        return _sha(json.dumps(self.to_json(), sort_keys=True))[:16]


def _sha(text: str) -> str:
    return hashlib.sha256(text.encode()).hexdigest()


# ------------------------------------------------------------------------------ applying


def apply_parameters(data: dict, params: dict[str, float]) -> dict:
    """Set the scene keys ``params`` ({"table.key[i]": value}) in parsed scene TOML ``data``
    (modified in place and returned). Whole numbers are written as ints, so integer keys
    (``det_j_sign``) accept them."""
    for key, value in params.items():
        m = _KEY_RE.match(key)
        if m is None:  # validated in the spec already
            raise SpecError(f"parameter {key!r}: not a scene key 'table.key' or 'table.key[i]'")
        table, name, idx = m.group(1), m.group(2), m.group(3)
        v: float | int = float(value)
        if unit_of(key) == "" and float(v).is_integer():
            v = int(v)
        tab = data[table] = dict(data.get(table, {}))
        if idx is None:
            tab[name] = v
        else:
            lst = tab.get(name)
            i = int(idx)
            if not isinstance(lst, list) or i >= len(lst):
                raise SpecError(
                    f"parameter {key!r}: the scene has no list {table}.{name} with an entry {i}"
                )
            tab[name] = lst = list(lst)
            lst[i] = v
    return data


def scene_at(spec: SweepSpec, params: dict[str, float]) -> Scene:
    """The validated scene of a design point (raises ConfigError for invalid values)."""
    return point_scene(spec.scene_data(), params, spec.scene_source)


def point_scene(scene_data: dict, params: dict[str, float], source: str) -> Scene:
    """The validated scene of parsed scene TOML ``scene_data`` (not modified) with the
    design point ``params`` applied: what a sweep computes a point on, and what the
    viewer shows for a picked point of a store (raises ConfigError for invalid values)."""
    data = {k: dict(v) if isinstance(v, dict) else v for k, v in scene_data.items()}
    return scene_from_dict(apply_parameters(data, params), source=source)


def schema1_data(scene_data: dict, source: str) -> dict:
    """Parsed scene TOML in the schema-1 form whose keys sweeps vary (a copy; a schema-2
    file must describe the paper's cell, else ConfigError)."""
    data = copy.deepcopy(scene_data)
    if data.get("schema_version") == 2:
        scene_from_dict(copy.deepcopy(data), source=source)  # the paper's cell, else exit 2
        data = to_schema1(data, source)
    return data


def store_scene(scene_text: str, params: dict[str, float], source: str) -> Scene:
    """:func:`point_scene` of a scene file's text (a result store keeps the text its points
    were computed on, whatever the file holds now), read as :func:`spec_from_dict` reads
    it (:func:`schema1_data`)."""
    try:
        data = tomllib.loads(scene_text)
    except tomllib.TOMLDecodeError as exc:
        raise SpecError(f"scene {source}: not valid TOML: {exc}") from exc
    try:
        data = schema1_data(data, source)
    except ConfigError as exc:
        raise SpecError(f"scene {source}: {exc}") from exc
    return point_scene(data, params, source)


# ------------------------------------------------------------------------------ reading


class _T:
    """A table of the sweep file consumed key by key (leftovers are unknown keys)."""

    def __init__(self, name: str, data: Any):
        if not isinstance(data, dict):
            raise SpecError(f"[{name}]: expected a table, got {type(data).__name__}")
        self.name = name
        self.data = dict(data)

    def full(self, key: str) -> str:
        return f"{self.name}.{key}" if self.name else key

    def number(self, key: str, unit: str, default: float | None = None) -> float | None:
        if key not in self.data:
            return default
        v = self.data.pop(key)
        if isinstance(v, bool) or not isinstance(v, int | float) or not math.isfinite(v):
            raise SpecError(f"{self.full(key)} = {v!r}: expected a finite number{_u(unit)}")
        return float(v)

    def integer(self, key: str, lo: int, hi: int, default: int | None = None) -> int | None:
        if key not in self.data:
            return default
        v = self.data.pop(key)
        if isinstance(v, bool) or not isinstance(v, int) or not lo <= v <= hi:
            raise SpecError(f"{self.full(key)} = {v!r}: expected an integer in [{lo}, {hi}]")
        return int(v)

    def text(self, key: str, default: str | None = None, choices=None) -> str | None:
        if key not in self.data:
            return default
        v = self.data.pop(key)
        if not isinstance(v, str):
            raise SpecError(f"{self.full(key)} = {v!r}: expected a string")
        if choices is not None and v not in choices:
            raise SpecError(f"{self.full(key)} = {v!r}: must be one of {list(choices)}")
        return v

    def strings(self, key: str) -> list[str]:
        if key not in self.data:
            return []
        v = self.data.pop(key)
        if not isinstance(v, list) or not all(isinstance(s, str) for s in v):
            raise SpecError(f"{self.full(key)} = {v!r}: expected a list of strings")
        return list(v)

    def done(self) -> None:
        if self.data:
            where = f"[{self.name}]" if self.name else "the sweep file"
            raise SpecError(f"{where}: unknown key(s) {sorted(self.data)}")


def _parameter(key: str, raw: Any, design: str) -> Parameter:
    where = f'parameters."{key}"'
    m = _KEY_RE.match(key)
    if m is None or m.group(1) not in TABLES:
        raise SpecError(
            f"{where}: not a scene key; write 'table.key' or 'table.key[i]' with a table of "
            f"{list(TABLES)} (e.g. 'placement.x_mm')"
        )
    unit = unit_of(key)
    t = _T(where, raw)
    if "values" in t.data:
        vals = t.data.pop("values")
        if not isinstance(vals, list) or not vals:
            raise SpecError(f"{where}.values = {vals!r}: expected a non-empty list{_u(unit)}")
        out = []
        for i, v in enumerate(vals):
            if isinstance(v, bool) or not isinstance(v, int | float) or not math.isfinite(v):
                raise SpecError(f"{where}.values[{i}] = {v!r}: expected a finite number{_u(unit)}")
            out.append(float(v))
        if len(set(out)) != len(out):
            raise SpecError(f"{where}.values: duplicate values {out}")
        for k in ("min", "max", "steps"):
            if k in t.data:
                raise SpecError(f"{where}: give either values or min/max(/steps), not both")
        t.done()
        return Parameter(key, values=tuple(out))
    lo = t.number("min", unit)
    hi = t.number("max", unit)
    if lo is None or hi is None:
        raise SpecError(f"{where}: give min and max{_u(unit)} (or a list of values)")
    if not lo < hi:
        raise SpecError(f"{where}: min = {lo:g}{_u(unit)} must be < max = {hi:g}{_u(unit)}")
    steps = t.integer("steps", 1, MAX_POINTS)
    if design == "grid" and steps is None:
        raise SpecError(
            f"{where}.steps: missing; a grid design needs the number of values in "
            f"[{lo:g}, {hi:g}]{_u(unit)} (an integer >= 1)"
        )
    if design != "grid" and steps is not None:
        raise SpecError(f"{where}.steps: only for a grid design (this one is {design!r})")
    t.done()
    return Parameter(key, lo=lo, hi=hi, steps=steps)


def _read_text(path: Path, what: str) -> str:
    try:
        return path.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise SpecError(f"{what}: file not found: {path}") from None
    except OSError as exc:
        raise SpecError(f"{what}: cannot read {path}: {exc}") from None


def spec_from_dict(
    data: dict, *, source: str = "<dict>", base_dir: Path | None = None
) -> SweepSpec:
    """Build a validated :class:`SweepSpec` from parsed TOML (paths relative to base_dir)."""
    base_dir = base_dir or Path.cwd()
    top = _T("", data)
    version = top.integer("schema_version", 0, 10**6, SCHEMA_VERSION)
    if version != SCHEMA_VERSION:
        raise SpecError(f"schema_version = {version}: this program reads {SCHEMA_VERSION}")
    default_name = re.sub(r"[^A-Za-z0-9_-]", "_", Path(source).stem).strip("_") or "sweep"
    name = top.text("name", default_name) or default_name
    if not _NAME_RE.match(name):  # it names the result folder out/sweeps/<name>
        raise SpecError(f"name = {name!r}: must be letters, digits, '_' or '-'")
    scene_file = top.text("scene")
    scene_path = (base_dir / scene_file) if scene_file else DEFAULT_SCENE
    scene_text = _read_text(scene_path, "scene")
    try:
        scene_data = tomllib.loads(scene_text)
    except tomllib.TOMLDecodeError as exc:
        raise SpecError(f"scene: {scene_path} is not valid TOML: {exc}") from exc
    try:
        scene_data = schema1_data(scene_data, str(scene_path))  # sweeps vary schema-1 keys
        base = scene_from_dict(copy.deepcopy(scene_data), source=str(scene_path))
    except ConfigError as exc:
        raise SpecError(f"scene {scene_path}: {exc}") from exc

    d = _T("design", top.data.pop("design", {}))
    design = d.text("kind", "grid", DESIGNS) or "grid"
    n = d.integer("n", 1, MAX_POINTS)
    seed = d.integer("seed", 0, 2**63 - 1)
    if design == "grid":
        if n is not None or seed is not None:
            raise SpecError("design: n and seed are for random / sobol designs, not a grid")
    else:
        if n is None:
            raise SpecError(
                f"design.n: missing; a {design} design needs the number of points "
                f"(an integer in [1, {MAX_POINTS}])"
            )
        if seed is None:
            raise SpecError(f"design.seed: missing; a {design} design needs a seed (integer >= 0)")
    d.done()

    raw_params = top.data.pop("parameters", None)
    if not isinstance(raw_params, dict) or not raw_params:
        raise SpecError(
            "[parameters]: missing or empty; name at least one scene key to vary "
            '(e.g. [parameters."placement.x_mm"] min = -500, max = 500, steps = 11)'
        )
    params = tuple(_parameter(k, v, design) for k, v in raw_params.items())
    if design == "grid":
        total = math.prod(len(p.grid_values()) for p in params)
        if total > MAX_POINTS:
            raise SpecError(f"[parameters]: the grid has {total} points, more than {MAX_POINTS}")
    for p in params:  # the key must be one the scene reads (unknown keys are refused there)
        probe = apply_parameters(copy.deepcopy(scene_data), {p.key: float(p.from_unit(0.0))})
        try:
            scene_from_dict(probe, source=str(scene_path))
        except ConfigError as exc:
            if "unknown key" in str(exc):
                raise SpecError(f'parameters."{p.key}": not a key of the scene ({exc})') from None

    o = _T("outputs", top.data.pop("outputs", {}))
    volumes = o.strings("volumes")
    for v in volumes:
        if v not in LAYER_NAMES:
            raise SpecError(f"outputs.volumes: {v!r} is not a layer; known: {list(LAYER_NAMES)}")
    reach = o.text("shared_reach", "none", REACH_MODES) or "none"
    zone = None
    if "reach_zone_mm" in o.data:
        z = o.data.pop("reach_zone_mm")
        ok = (
            isinstance(z, list)
            and len(z) == 6
            and all(
                isinstance(v, int | float) and not isinstance(v, bool) and math.isfinite(v)
                for v in z
            )
        )
        if not ok or not all(z[k] < z[k + 3] for k in range(3)):
            raise SpecError(
                f"outputs.reach_zone_mm = {z!r}: expected [x0, y0, z0, x1, y1, z1] "
                "mm in frame 0 with x0 < x1, y0 < y1, z0 < z1"
            )
        if reach == "none":
            raise SpecError("outputs.reach_zone_mm: needs outputs.shared_reach = 'pose' or 'swept'")
        zone = tuple(float(v) * 1e-3 for v in z)
    traj: list[TrajectoryInput] = []
    for s in o.strings("trajectories"):
        path = base_dir / s
        label = path.stem
        if any(t.label == label for t in traj):
            raise SpecError(f"outputs.trajectories: two files named {label!r}")
        if path.suffix.lower() not in (".toml", ".csv"):
            raise SpecError(f"outputs.trajectories: {s!r} must be a .toml or .csv trajectory file")
        tr = TrajectoryInput(label, str(path), _read_text(path, "outputs.trajectories"))
        from .tasks import placed_trajectory

        try:  # readable, and valid for the scene as it is
            placed_trajectory(tr.text, tr.source, base)
        except (ConfigError, tomllib.TOMLDecodeError) as exc:
            raise SpecError(f"outputs.trajectories: {s}: {exc}") from exc
        traj.append(tr)
    placement = None
    if "placement" in o.data:
        pt = _T("outputs.placement", o.data.pop("placement"))
        tri = pt.text("tripod_area", "pose", ("pose", "swept")) or "pose"
        vox = pt.text("voxels", "possible", ("possible", "certain")) or "possible"
        diag = pt.text("diagonal", "paper", ("paper", "cube")) or "paper"
        st = _T("outputs.placement.sets", pt.data.pop("sets", {}))
        sets = []
        known = [p.name for p in base.poses]
        for set_name in list(st.data):
            if not _NAME_RE.match(set_name):
                raise SpecError(
                    f"outputs.placement.sets: set name {set_name!r} must be letters, "
                    "digits, '_' or '-'"
                )
            poses = st.strings(set_name)
            if not poses:
                raise SpecError(
                    f"outputs.placement.sets.{set_name}: empty; list pose names of "
                    f"the scene or {CURRENT!r}"
                )
            for pn in poses:
                if pn != CURRENT and pn not in known:
                    raise SpecError(
                        f"outputs.placement.sets.{set_name}: no pose named {pn!r} "
                        f"in the scene; known: {[CURRENT, *known]}"
                    )
            sets.append((set_name, tuple(poses)))
        if not sets:
            sets = [(CURRENT, (CURRENT,))]
        pt.done()
        placement = PlacementOutput(tuple(sets), tri, vox, diag)
    o.done()
    outputs = Outputs(tuple(volumes), placement, reach, zone, tuple(traj))
    if not (volumes or placement or reach != "none" or traj):
        raise SpecError(
            "[outputs]: nothing to compute; give volumes, placement, shared_reach or trajectories"
        )

    r = _T("run", top.data.pop("run", {}))
    ppt = r.integer("points_per_task", 1, 10**7)
    r.done()
    top.done()
    return SweepSpec(
        name=name,
        scene_source=str(scene_path),
        scene_text=scene_text,
        design=design,
        parameters=params,
        outputs=outputs,
        n=n,
        seed=seed,
        points_per_task=ppt,
        source=source,
        _scene_data=scene_data,
    )


def load_spec(path: str | Path) -> SweepSpec:
    """Read and validate a sweep file (paths in it are relative to its directory)."""
    path = Path(path)
    text = _read_text(path, "sweep file")
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise SpecError(f"{path}: not valid TOML: {exc}") from exc
    return spec_from_dict(data, source=str(path), base_dir=path.resolve().parent)
