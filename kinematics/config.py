"""Scene files (TOML) <-> :class:`kinematics.params.Scene`.

Every key carries its unit (``_mm``, ``_deg``); values are converted to SI here and
nowhere else. Unknown keys, wrong types, NaN and out-of-range values raise
:class:`~kinematics.params.ConfigError` naming the key (with its table), its unit and the
allowed range; so do poses outside the scene's own ranges (unless ``range_check=False``).
Missing keys are an error or a default logged once (:func:`scene_from_dict`). See
``tests/data/paper_schema1.toml`` for a complete, commented schema-1 file; schema 2
(``schema_version = 2``, any robots) is :mod:`kinematics.scene_file`.
"""

from __future__ import annotations

import logging
import math
import sys
from pathlib import Path
from typing import Any

from .params import (
    DEG,
    MM,
    Box,
    ConfigError,
    Configuration,
    CoveringSettings,
    NamedPose,
    PlacementRanges,
    Scene,
    SerialParams,
    TripodParams,
    TurntableParams,
)

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib

log = logging.getLogger(__name__)

SCHEMA_VERSION = 1
ASSETS = Path(__file__).resolve().parents[1] / "assets"
DEFAULT_SCENE = ASSETS / "scenes" / "paper.toml"

_POSE_KEYS = {
    "z_mm": ("z", MM),
    "psi_deg": ("psi", DEG),
    "theta_deg": ("theta", DEG),
    "phi_deg": ("phi", DEG),
    "theta1_deg": ("theta1", DEG),
    "theta2_deg": ("theta2", DEG),
    "theta3_deg": ("theta3", DEG),
    "x_mm": ("x_s", MM),
    "y_mm": ("y_s", MM),
    "lambda_deg": ("lam", DEG),
}


class _Table:
    """A TOML table being consumed key by key; leftovers are unknown keys. Every default
    taken for a missing key is appended to ``defaults`` (``"table.key = value"``)."""

    def __init__(self, name: str, data: Any, defaults: list[str] | None = None):
        if not isinstance(data, dict):
            raise ConfigError(f"[{name}]: expected a table, got {type(data).__name__}")
        self.name = name
        self.data = dict(data)
        self.given = set(self.data)
        self.defaults = defaults if defaults is not None else []

    def num(self, key: str, default: float | None = None) -> float:
        full = f"{self.name}.{key}"
        if key not in self.data:
            if default is None:
                raise ConfigError(f"{full}: missing (required)")
            self.defaults.append(f"{full} = {default:g}")
            return default
        v = self.data.pop(key)
        if isinstance(v, bool) or not isinstance(v, int | float):
            raise ConfigError(f"{full}: expected a number, got {v!r}")
        if not math.isfinite(v):
            raise ConfigError(f"{full} = {v!r}: must be finite")
        return float(v)

    def nums(self, key: str, n: int, default: tuple[float, ...] | None) -> tuple[float, ...]:
        full = f"{self.name}.{key}"
        if key not in self.data:
            if default is None:
                raise ConfigError(f"{full}: missing (required, a list of {n} numbers)")
            self.defaults.append(f"{full} = [{', '.join(f'{x:g}' for x in default)}]")
            return default
        v = self.data.pop(key)
        if not isinstance(v, list) or len(v) != n:
            raise ConfigError(f"{full}: expected a list of {n} numbers, got {v!r}")
        out = []
        for i, x in enumerate(v):
            if isinstance(x, bool) or not isinstance(x, int | float) or not math.isfinite(x):
                raise ConfigError(f"{full}[{i}] = {x!r}: expected a finite number")
            out.append(float(x))
        return tuple(out)

    def text(self, key: str, default: str | None = "", *, log_default: bool = True) -> str:
        if key not in self.data:
            if default is None:
                raise ConfigError(f"{self.name}.{key}: missing (required, a string)")
            if log_default:
                self.defaults.append(f"{self.name}.{key} = {default!r}")
            return default
        v = self.data.pop(key)
        if not isinstance(v, str):
            raise ConfigError(f"{self.name}.{key}: expected a string, got {v!r}")
        return v

    def pairs(self, *pairs: tuple[str, str]) -> None:
        """Both ends of a range (``x_min_mm``, ``x_max_mm``) are given, or neither: half a
        range is an error, not completed with a default (checked after reading the values,
        so that a bad value is named first)."""
        for a, b in pairs:
            if (a in self.given) != (b in self.given):
                have, miss = (a, b) if a in self.given else (b, a)
                raise ConfigError(
                    f"{self.name}.{miss}: missing while {self.name}.{have} is given; give "
                    "both ends of a range or neither (neither: the built-in range)"
                )

    def done(self) -> None:
        if self.data:
            raise ConfigError(
                f"[{self.name}]: unknown key(s) {sorted(self.data)}; check the spelling and "
                "the unit suffix (_mm, _deg)"
            )


def _integral(name: str, v: float) -> int:
    """int(v), refusing a fractional v (int() would silently truncate it)."""
    if v != int(v):
        raise ConfigError(f"{name} = {v!r}: must be an integer")
    return int(v)


def _wrap(name: str, fn, *args, **kw):
    """Construct a params dataclass, prefixing its error with the table name if needed."""
    try:
        return fn(*args, **kw)
    except ConfigError:
        raise
    except (TypeError, ValueError) as exc:  # pragma: no cover - defensive
        raise ConfigError(f"[{name}]: {exc}") from exc


def _pose(table: _Table, base: Configuration) -> Configuration:
    changes = {}
    for key, (fld, unit) in _POSE_KEYS.items():
        if key in table.data:
            changes[fld] = table.num(key) * unit
    return base.replace(**changes)


def _subtable(top: _Table, key: str) -> _Table:
    """Pop table ``key`` from ``top``; a missing table is recorded as one default."""
    if key not in top.data:
        top.defaults.append(f"[{key}] (the whole table: built-in values)")
    return _Table(key, top.data.pop(key, {}), top.defaults)


#: sources whose schema-1 format was logged
_LOGGED_SCHEMA1: set[str] = set()
#: (source, defaults) pairs already logged in this process: each is said once.
_LOGGED_DEFAULTS: set[tuple[str, tuple[str, ...]]] = set()


def _log_defaults(source: str, defaults: list[str], wanted: bool) -> None:
    """Say, once per process and file, every default a scene file took: a warning, or
    info when the file asks for them (``defaults = "built-in"``)."""
    key = (source, tuple(defaults))
    if not defaults or key in _LOGGED_DEFAULTS:
        return
    _LOGGED_DEFAULTS.add(key)
    log.log(
        logging.INFO if wanted else logging.WARNING,
        "%s: %d key(s) not in the file took built-in defaults%s: %s",
        source,
        len(defaults),
        "" if wanted else ' (write them, or defaults = "built-in" to take them quietly)',
        "; ".join(defaults),
    )


def read_tripod(t: _Table) -> TripodParams:
    """The [tripod] keys of a table (schema 1; schema 2 robots of kind "tripod")."""
    d = TripodParams()
    kw: dict[str, Any] = dict(
        base_radius=t.num("base_radius_mm", d.base_radius / MM) * MM,
        platform_radius=t.num("platform_radius_mm", d.platform_radius / MM) * MM,
        tool_offset=t.num("tool_offset_mm", d.tool_offset / MM) * MM,
        leg_min=t.num("leg_min_mm", d.leg_min / MM) * MM,
        leg_max=t.num("leg_max_mm", d.leg_max / MM) * MM,
        link_diameter=t.num("link_diameter_mm", d.link_diameter / MM) * MM,
        base_offset_x=t.num("base_offset_x_mm", d.base_offset_x / MM) * MM,
        base_offset_y=t.num("base_offset_y_mm", d.base_offset_y / MM) * MM,
        joint_angle_min=t.num("joint_angle_min_deg", d.joint_angle_min / DEG) * DEG,
        joint_angle_max=t.num("joint_angle_max_deg", d.joint_angle_max / DEG) * DEG,
        det_sign=_integral("tripod.det_j_sign", t.num("det_j_sign", d.det_sign)),
        z_range=(
            t.num("z_min_mm", d.z_range[0] / MM) * MM,
            t.num("z_max_mm", d.z_range[1] / MM) * MM,
        ),
        psi_range=(
            t.num("psi_min_deg", d.psi_range[0] / DEG) * DEG,
            t.num("psi_max_deg", d.psi_range[1] / DEG) * DEG,
        ),
        theta_range=(
            t.num("theta_min_deg", d.theta_range[0] / DEG) * DEG,
            t.num("theta_max_deg", d.theta_range[1] / DEG) * DEG,
        ),
        phi_range=(
            t.num("phi_min_deg", d.phi_range[0] / DEG) * DEG,
            t.num("phi_max_deg", d.phi_range[1] / DEG) * DEG,
        ),
    )  # fmt: skip
    t.pairs(("leg_min_mm", "leg_max_mm"), ("joint_angle_min_deg", "joint_angle_max_deg"),
            *((f"{a}_min_{u}", f"{a}_max_{u}") for a, u in
              (("z", "mm"), ("psi", "deg"), ("theta", "deg"), ("phi", "deg"))))  # fmt: skip
    out = _wrap(t.name, TripodParams, **kw)
    t.done()
    return out


def read_turntable(tt: _Table) -> TurntableParams:
    """The [turntable] keys of a table."""
    dt = TurntableParams()
    out = _wrap(
        tt.name,
        TurntableParams,
        size_x=tt.num("size_x_mm", dt.size_x / MM) * MM,
        size_y=tt.num("size_y_mm", dt.size_y / MM) * MM,
        thickness=tt.num("thickness_mm", dt.thickness / MM) * MM,
        centre_x=tt.num("centre_x_mm", dt.centre_x / MM) * MM,
        centre_y=tt.num("centre_y_mm", dt.centre_y / MM) * MM,
    )
    tt.done()
    return out


def read_serial(s: _Table) -> SerialParams:
    """The [serial] keys of a table (schema 2: robots of kind "planar_arm")."""
    ds = SerialParams()
    kw: dict[str, Any] = dict(
        link_lengths=tuple(
            v * MM for v in s.nums("link_lengths_mm", 3, tuple(x / MM for x in ds.link_lengths))
        ),
        joint_min=tuple(
            v * DEG for v in s.nums("joint_min_deg", 3, tuple(x / DEG for x in ds.joint_min))
        ),
        joint_max=tuple(
            v * DEG for v in s.nums("joint_max_deg", 3, tuple(x / DEG for x in ds.joint_max))
        ),
        link_diameter=s.num("link_diameter_mm", ds.link_diameter / MM) * MM,
        base_height=s.num("base_height_mm", ds.base_height / MM) * MM,
        plane_offset=s.num("plane_offset_deg", ds.plane_offset / DEG) * DEG,
        lambda_sign=_integral("serial.lambda_sign", s.num("lambda_sign", ds.lambda_sign)),
    )
    s.pairs(("joint_min_deg", "joint_max_deg"))
    out = _wrap(s.name, SerialParams, **kw)
    s.done()
    return out


def read_placement(pl: _Table) -> PlacementRanges:
    """The range keys of [placement] (x, y, λ); the table's other keys are left in it."""
    dr = PlacementRanges()
    kw = dict(
        x_range=(
            pl.num("x_min_mm", dr.x_range[0] / MM) * MM,
            pl.num("x_max_mm", dr.x_range[1] / MM) * MM,
        ),
        y_range=(
            pl.num("y_min_mm", dr.y_range[0] / MM) * MM,
            pl.num("y_max_mm", dr.y_range[1] / MM) * MM,
        ),
        lam_range=(
            pl.num("lambda_min_deg", dr.lam_range[0] / DEG) * DEG,
            pl.num("lambda_max_deg", dr.lam_range[1] / DEG) * DEG,
        ),
    )  # fmt: skip
    pl.pairs(("x_min_mm", "x_max_mm"), ("y_min_mm", "y_max_mm"),
             ("lambda_min_deg", "lambda_max_deg"))  # fmt: skip
    return _wrap(pl.name, PlacementRanges, **kw)


def scene_from_dict(data: dict, *, source: str = "<dict>", range_check: bool = True) -> Scene:
    """Build a validated Scene from parsed TOML data (units at the edge, SI out).

    Missing keys: half a range (``x_min_mm`` without ``x_max_mm``), a ``[[poses]]`` or
    ``[[obstacles]]`` entry without ``name``, an obstacle without ``min_mm`` / ``max_mm``
    are errors; every other missing key or table takes its built-in value (the paper's
    cell) and is logged once — a warning, or info if the file says
    ``defaults = "built-in"``. ``range_check``: the ``[pose]`` and every ``[[poses]]``
    entry must lie in the scene's ranges (:meth:`Scene.pose_ranges`), else ConfigError.
    Schema 2 (``schema_version = 2``, :mod:`kinematics.scene_file`) gives the Scene of the
    paper's cell and a ConfigError for other cells.
    """
    top = _Table(source, data)
    wanted = top.text("defaults", "", log_default=False)
    if wanted not in ("", "built-in"):
        raise ConfigError(f'{source}: defaults = {wanted!r}: the only value is "built-in"')
    version = top.num("schema_version", SCHEMA_VERSION)
    if version == 2:
        from .scene_file import paper_scene_from_dict

        return paper_scene_from_dict(data, source=source, range_check=range_check)
    if version != SCHEMA_VERSION:
        raise ConfigError(f"{source}: schema_version = {version:g}, this program reads 1 and 2")
    name = top.text("name", Path(source).stem)

    tripod = read_tripod(_subtable(top, "tripod"))
    turntable = read_turntable(_subtable(top, "turntable"))
    serial = read_serial(_subtable(top, "serial"))
    pl = _subtable(top, "placement")
    ranges = read_placement(pl)
    # the current placement lives in [placement] too (x_mm, y_mm, lambda_deg), checked here
    # so that an error names placement.<key>
    place_keys = {k: pl.num(k) for k in ("x_mm", "y_mm", "lambda_deg") if k in pl.data}
    pl.done()

    pt = _subtable(top, "pose")
    pt.data.update({k: v for k, v in place_keys.items() if k not in pt.data})
    home = Configuration()
    for key, (fld, unit) in _POSE_KEYS.items():
        if key not in pt.data:
            where = "placement" if key in ("x_mm", "y_mm", "lambda_deg") else "pose"
            top.defaults.append(f"{where}.{key} = {getattr(home, fld) / unit:g}")
    pose = _pose(pt, home)
    pt.done()

    poses = []
    raw_poses = top.data.pop("poses", [])
    if not isinstance(raw_poses, list):
        raise ConfigError("[[poses]]: expected an array of tables")
    for i, raw in enumerate(raw_poses):
        pt = _Table(f"poses[{i}]", raw)
        pname = pt.text("name", None)
        expect = pt.text("expect", "", log_default=False)  # optional: no expected outcome
        poses.append(NamedPose(pname, _pose(pt, pose), expect))
        pt.done()

    obstacles = []
    raw_obst = top.data.pop("obstacles", [])
    if not isinstance(raw_obst, list):
        raise ConfigError("[[obstacles]]: expected an array of tables")
    for i, raw in enumerate(raw_obst):
        ot = _Table(f"obstacles[{i}]", raw)
        oname = ot.text("name", None)
        lo = tuple(v * MM for v in ot.nums("min_mm", 3, None))
        hi = tuple(v * MM for v in ot.nums("max_mm", 3, None))
        obstacles.append(_wrap(f"obstacles[{i}]", Box, oname, lo, hi))
        ot.done()

    ct = _subtable(top, "covering")
    dc = CoveringSettings()
    covering = _wrap(
        "covering",
        CoveringSettings,
        delta=ct.num("delta_mm", dc.delta / MM) * MM,
        angle_scale=ct.num("angle_scale_mm_per_rad", dc.angle_scale / MM) * MM,
        phi_step=ct.num("phi_step_deg", dc.phi_step / DEG) * DEG,
    )
    ct.done()
    top.done()
    _log_defaults(source, top.defaults, bool(wanted))
    scene = Scene(
        name=name,
        tripod=tripod,
        turntable=turntable,
        serial=serial,
        placement_ranges=ranges,
        pose=pose,
        poses=tuple(poses),
        obstacles=tuple(obstacles),
        covering=covering,
    )
    if range_check:
        scene.check_pose(pose, names=_names("pose"))
        for i, p in enumerate(scene.poses):
            scene.check_pose(p.config, names=_names(f"poses[{i}] ({p.name})"))
    return scene


def _names(where: str) -> dict[str, str]:
    """Field -> scene-file key, as error messages name it (``poses[0].theta1_deg``; the
    scene pose's x, y, λ are [placement] keys)."""
    out = {fld: f"{where}.{key}" for key, (fld, _) in _POSE_KEYS.items()}
    if where == "pose":
        out.update(x_s="placement.x_mm", y_s="placement.y_mm", lam="placement.lambda_deg")
    return out


def load_scene(path: str | Path | None = None, *, range_check: bool = True) -> Scene:
    """Read and validate a scene file (default: the paper's scene in assets/);
    ``range_check=False`` lets its poses lie outside its ranges (see
    :func:`scene_from_dict`)."""
    path = Path(path) if path is not None else DEFAULT_SCENE
    try:
        text = path.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise ConfigError(f"scene file not found: {path}") from None
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError(f"{path}: not valid TOML: {exc}") from exc
    if data.get("schema_version", SCHEMA_VERSION) == 1 and str(path) not in _LOGGED_SCHEMA1:
        _LOGGED_SCHEMA1.add(str(path))
        log.info("%s: schema 1 (the paper's tripod + planar arm); schema 2 lists [[robots]]", path)
    return scene_from_dict(data, source=str(path), range_check=range_check)


def configuration_to_edge(c: Configuration) -> dict[str, float]:
    """Configuration -> {key_mm/deg: value} as written in scene files."""
    out = {}
    for key, (fld, unit) in _POSE_KEYS.items():
        out[key] = getattr(c, fld) / unit
    return out
