"""Scene files of schema 2: any robots (``[[robots]]``, kinds tripod / planar_arm / urdf) at
mounts in the cell frame, obstacles, ``allowed_pairs`` and named poses over every robot's
joints -> :class:`CellFile` (a :class:`kinematics.cell.Cell` and its poses).

Layout (complete example: ``assets/scenes/tripod_ur5.toml``; README "Scene files")::

    schema_version = 2
    name = "..."
    [[robots]]
    name = "tripod"                 # unique; link names are "<robot>/<link>"
    kind = "tripod"                 # "tripod" | "planar_arm" | "urdf"
    mount = { position_mm = [0, 0, 0], rpy_deg = [0, 0, 0] }   # base frame in the cell
    ...parameters (as schema 1's [tripod] / [serial] keys, units in the keys)...
    joints = { z_mm = [0, 700], psi_deg = [-90, 90], ... }     # ranges [min, max]
    turntable = { size_x_mm = 900, ... }                        # tripod only
    [[robots]]
    kind = "urdf"
    urdf = "example-robot-data:ur5"  # or a path relative to the scene file
    joints = { shoulder_pan_joint_deg = [-180, 180] }          # overrides URDF limits
    capsules = { wrist_3_link = { p0_mm = [...], p1_mm = [...], radius_mm = 40 } }
    [pose]                          # current pose: <robot>.<joint>_<deg|mm> (TOML dotted keys)
    tripod.z_mm = 500
    [[poses]]                       # named poses; unlisted joints come from [pose]
    name = "..."
    expect = "links"                # optional: "links" (collides) | "free" | ...
    ur5.shoulder_lift_joint_deg = -90
    [[obstacles]]                   # as schema 1: name, min_mm, max_mm (cell frame)
    allowed_pairs = [["ur5/base_link", "pedestal", "bolted on it"]]
    [covering]                      # as schema 1

Joint keys: ``<joint>_deg`` for revolute joints, ``<joint>_mm`` for prismatic ones; the tripod's
are z_mm, psi_deg, theta_deg, phi_deg, the planar arm's theta1..3_deg, x_mm, y_mm, lambda_deg
(the keys of schema 1's [pose] / [placement]). A joint missing from [pose] takes its home value
(the paper's pose for tripod / planar arm; 0, or the nearest range end, for URDF joints),
logged at info.

The paper's cell — one ``tripod`` then one ``planar_arm``, identity mounts, no
``allowed_pairs`` — also converts to a :class:`kinematics.params.Scene`
(:func:`paper_scene_from_dict`, what :func:`kinematics.config.load_scene` returns), equal to
the schema-1 file's; other cells raise :class:`ConfigError` there (:data:`PAPER_CELL_ONLY`).
"""

from __future__ import annotations

import logging
import math
import re
import sys
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from .cell import IDENTITY, Cell, mount_pose
from .config import _log_defaults, _Table, read_serial, read_tripod, read_turntable, scene_from_dict
from .pairs import AllowedPair
from .params import DEG, MM, RANGE_TOL, Box, ConfigError, Configuration, Scene
from .robots import RobotKind

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib

log = logging.getLogger(__name__)

KINDS = ("tripod", "planar_arm", "urdf")
TRIPOD_JOINT_KEYS = ("z_mm", "psi_deg", "theta_deg", "phi_deg")
ARM_JOINT_KEYS = ("theta1_deg", "theta2_deg", "theta3_deg", "x_mm", "y_mm", "lambda_deg")
#: What the commands built on the paper's two robots (covering, placement, reproduce,
#: trajectory) accept today (``view`` shows any cell: viewer/any_cell.py).
PAPER_CELL_ONLY = (
    "this command works on the paper's cell only today: one robot of kind 'tripod' followed "
    "by one of kind 'planar_arm', both with the identity mount, no allowed_pairs (kinds "
    "'urdf' and other layouts: `multirobot check`, `pairs`, `view`, `trajectory` and "
    "`placement SCENE --robots A,B` work on any scene)"
)
_NAME = re.compile(r"^[A-Za-z_][A-Za-z0-9_\-]*$")
_ROBOT_KEYS = ("name", "kind", "mount", "joints")


@dataclass(frozen=True)
class CellPose:
    """A named pose: the cell's joint vector (dof,) [SI] and the expected outcome."""

    name: str
    q: np.ndarray
    expect: str = ""


@dataclass(frozen=True, eq=False)
class CellFile:
    """A loaded scene file of any cell."""

    name: str
    source: str
    cell: Cell
    pose: np.ndarray  # (dof,) SI, the [pose]
    poses: tuple[CellPose, ...]
    scene: Scene | None  # the paper's cell as a Scene, None for other cells

    def pose_named(self, name: str) -> CellPose:
        for p in self.poses:
            if p.name == name:
                return p
        raise ConfigError(f"no pose named {name!r}; known: {[p.name for p in self.poses]}")

    def joint_key(self, k: int) -> str:
        """The scene-file key of joint k (``robot.joint_deg``)."""
        j = self.cell.joints[k]
        return f"{j.name}_{'deg' if j.unit == 'rad' else 'mm'}"

    def to_edge(self, q) -> dict[str, float]:
        """Joint vector (dof,) SI -> {key: value in deg / mm}."""
        return {
            self.joint_key(k): float(v) / (DEG if j.unit == "rad" else MM)
            for k, (j, v) in enumerate(zip(self.cell.joints, np.asarray(q, dtype=np.float64)))
        }


# ---------------------------------------------------------------------------------- parsing


def _edge_factor(key: str) -> tuple[str, float]:
    """``name_deg`` / ``name_mm`` -> (name, factor to SI)."""
    for suffix, f in (("_deg", DEG), ("_mm", MM)):
        if key.endswith(suffix) and len(key) > len(suffix):
            return key[: -len(suffix)], f
    raise ConfigError(f"{key}: a joint key ends in _deg (revolute) or _mm (prismatic)")


def _range(where: str, v: Any) -> tuple[float, float]:
    ok = isinstance(v, list) and len(v) == 2
    ok = ok and all(isinstance(x, int | float) and not isinstance(x, bool) for x in v)
    if not ok or not all(math.isfinite(x) for x in v):
        raise ConfigError(f"{where} = {v!r}: expected [min, max], two finite numbers")
    if not v[0] < v[1]:
        raise ConfigError(f"{where} = {v!r}: min must be < max")
    return float(v[0]), float(v[1])


def _mount(where: str, raw: Any) -> tuple[np.ndarray, bool]:
    """(pose (3, 4), is identity) from ``{position_mm = [3], rpy_deg = [3]}``."""
    t = _Table(where, {} if raw is None else raw)
    pos = t.nums("position_mm", 3, (0.0, 0.0, 0.0))
    rpy = t.nums("rpy_deg", 3, (0.0, 0.0, 0.0))
    t.done()
    ident = not any(pos) and not any(rpy)
    return mount_pose([v * MM for v in pos], [v * DEG for v in rpy]), ident


def _joint_table(where: str, raw: Any, allowed: tuple[str, ...] | None) -> dict[str, Any]:
    if raw is None:
        return {}
    if not isinstance(raw, dict):
        raise ConfigError(f"{where}: expected a table of [min, max] ranges")
    for k in raw:
        if allowed is not None and k not in allowed:
            raise ConfigError(f"{where}.{k}: unknown joint; the joints are {', '.join(allowed)}")
    return raw


def _tripod_tables(where: str, rt: _Table) -> tuple[dict, dict]:
    """Schema-1 [tripod] and [turntable] dicts from a schema-2 tripod robot table."""
    joints = _joint_table(f"{where}.joints", rt.data.pop("joints", None), TRIPOD_JOINT_KEYS)
    tt = rt.data.pop("turntable", {})
    params = dict(rt.data)
    rt.data.clear()
    for key, v in joints.items():
        lo, hi = _range(f"{where}.joints.{key}", v)
        stem, unit = key.rsplit("_", 1)
        params[f"{stem}_min_{unit}"], params[f"{stem}_max_{unit}"] = lo, hi
    return params, tt


def _arm_tables(where: str, rt: _Table) -> tuple[dict, dict]:
    """Schema-1 [serial] and [placement] (ranges) dicts from a planar_arm robot table."""
    joints = _joint_table(f"{where}.joints", rt.data.pop("joints", None), ARM_JOINT_KEYS)
    params = dict(rt.data)
    rt.data.clear()
    place: dict[str, float] = {}
    rng = {k: _range(f"{where}.joints.{k}", v) for k, v in joints.items()}
    if any(f"theta{k}_deg" in rng for k in (1, 2, 3)):
        miss = [f"theta{k}_deg" for k in (1, 2, 3) if f"theta{k}_deg" not in rng]
        if miss:
            raise ConfigError(f"{where}.joints: give theta1..3_deg together (missing {miss})")
        params["joint_min_deg"] = [rng[f"theta{k}_deg"][0] for k in (1, 2, 3)]
        params["joint_max_deg"] = [rng[f"theta{k}_deg"][1] for k in (1, 2, 3)]
    for key in ("x_mm", "y_mm", "lambda_deg"):
        if key in rng:
            stem, unit = key.rsplit("_", 1)
            place[f"{stem}_min_{unit}"], place[f"{stem}_max_{unit}"] = rng[key]
    return params, place


def _urdf_robot(where: str, name: str, rt: _Table, base_dir: Path) -> RobotKind:
    from .robots import example_robots as er
    from .robots.capsule_fit import Capsule
    from .robots.urdf_chain import load_urdf_chain

    ref = rt.text("urdf", None)
    joints = _joint_table(f"{where}.joints", rt.data.pop("joints", None), None)
    raw_caps = rt.data.pop("capsules", {})
    rt.done()
    package_dirs: dict[str, Path] = {}
    if ref.startswith("example-robot-data:"):
        path = er.urdf_path(ref.split(":", 1)[1])
        package_dirs = er.package_dirs()
    else:
        path = (base_dir / ref).resolve()
        if not path.is_file():
            raise ConfigError(f"{where}.urdf = {ref!r}: URDF file not found ({path})")
    limits: dict[str, tuple[float, float]] = {}
    units: dict[str, str] = {}
    for key, v in joints.items():
        jn, f = _edge_factor(key)
        lo, hi = _range(f"{where}.joints.{key}", v)
        limits[jn] = (lo * f, hi * f)
        units[jn] = "rad" if f == DEG else "m"
    caps = {}
    if not isinstance(raw_caps, dict):
        raise ConfigError(f"{where}.capsules: expected a table link = {{p0_mm, p1_mm, radius_mm}}")
    for link, raw in raw_caps.items():
        ct = _Table(f"{where}.capsules.{link}", raw)
        p0 = tuple(v * MM for v in ct.nums("p0_mm", 3, None))
        p1 = tuple(v * MM for v in ct.nums("p1_mm", 3, None))
        r = ct.num("radius_mm") * MM
        ct.done()
        if r <= 0:
            raise ConfigError(f"{where}.capsules.{link}.radius_mm: must be > 0 mm")
        caps[link] = Capsule(p0, p1, r)  # type: ignore[arg-type]
    chain = load_urdf_chain(path, name=name, limits=limits, capsules=caps, cache_dir=base_dir,
                            package_dirs=package_dirs)  # fmt: skip
    bodies = set(chain.body_names)
    for link in caps:
        if link not in bodies:
            raise ConfigError(f"{where}.capsules.{link}: no such link in {path}")
    for j in chain.joints:
        if j.name in units and units[j.name] != j.unit:
            want = "_deg" if j.unit == "rad" else "_mm"
            raise ConfigError(f"{where}.joints: joint {j.name!r} is given as {units[j.name]}"
                              f" but moves in {j.unit}: write {j.name}{want}")  # fmt: skip
    return chain


def _robot(where, sub, name, kind, rt, base_dir, defaults) -> RobotKind:
    """One robot of the given kind from its table."""
    if kind == "tripod":
        from .robots.tripod import TripodRobot

        params, tt = _tripod_tables(where, rt)
        tripod = read_tripod(_Table(sub, params, defaults))
        turntable = read_turntable(_Table(f"{sub}.turntable", tt, defaults))
        return TripodRobot(name, tripod, turntable)
    if kind == "planar_arm":
        from .config import read_placement
        from .robots.planar_arm import PlanarArmRobot

        params, place = _arm_tables(where, rt)
        serial = read_serial(_Table(sub, params, defaults))
        pl = _Table(f"{sub}.joints", place, defaults)
        ranges = read_placement(pl)
        pl.done()
        return PlanarArmRobot(name, serial, ranges)
    return _urdf_robot(where, name, rt, base_dir)


def _home(robot: RobotKind, kind: str) -> np.ndarray:
    """The joint values a [pose] without them takes (SI)."""
    c = Configuration()
    if kind == "tripod":
        return np.array([c.z, c.psi, c.theta, c.phi])
    if kind == "planar_arm":
        return np.array([c.theta1, c.theta2, c.theta3, c.x_s, c.y_s, c.lam])
    return np.array([min(max(0.0, j.lower), j.upper) for j in robot.joints])


def _pose_values(where: str, raw: Any, cell: Cell, base: np.ndarray, keys: dict) -> np.ndarray:
    """Joint vector from a pose table {robot: {joint_unit: value}} on top of ``base``."""
    q = base.copy()
    robots = {r.name for r in cell.robots}
    for rname, vals in raw.items():
        if rname not in robots:
            raise ConfigError(f"{where}.{rname}: no robot of that name (robots: {sorted(robots)})")
        if not isinstance(vals, dict):
            raise ConfigError(f"{where}.{rname}: expected <robot>.<joint>_<deg|mm> = value")
        for key, v in vals.items():
            full = f"{rname}.{key}"
            if full not in keys:
                known = [k for k in keys if k.startswith(rname + ".")]
                raise ConfigError(f"{where}.{full}: unknown joint key (keys: {', '.join(known)})")
            if isinstance(v, bool) or not isinstance(v, int | float) or not math.isfinite(v):
                raise ConfigError(f"{where}.{full} = {v!r}: expected a finite number")
            k, f = keys[full]
            q[k] = float(v) * f
    return q


def _check_ranges(where: str, cf_keys: list[str], cell: Cell, q: np.ndarray) -> None:
    for k, j in enumerate(cell.joints):
        if not j.lower - RANGE_TOL <= q[k] <= j.upper + RANGE_TOL:
            f = DEG if j.unit == "rad" else MM
            u = "deg" if j.unit == "rad" else "mm"
            raise ConfigError(
                f"{where}.{cf_keys[k]} = {q[k] / f:g} {u}: outside the joint's range"
                f" [{j.lower / f:g}, {j.upper / f:g}] {u} (range_check=False to accept it)"
            )


def _is_paper(kinds: list[str], identity: list[bool], allowed: list) -> bool:
    return kinds == ["tripod", "planar_arm"] and all(identity) and not allowed


def cell_from_dict(
    data: dict, *, source: str = "<dict>", base_dir: Path | None = None, range_check: bool = True
) -> CellFile:
    """Parse a schema-2 scene (see the module docstring); ConfigError names the element."""
    base_dir = Path(base_dir) if base_dir is not None else Path.cwd()
    data = dict(data)
    version = data.get("schema_version")
    if version != 2:
        raise ConfigError(f"{source}: schema_version = {version!r}: cell_from_dict reads 2")
    raw_robots = data.get("robots")
    if not isinstance(raw_robots, list) or not raw_robots:
        raise ConfigError(f"{source}: [[robots]]: expected at least one robot table")
    robots: list[RobotKind] = []
    mounts, kinds, identity = [], [], []
    defaults: list[str] = []
    for i, raw in enumerate(raw_robots):
        where = f"{source}: robots[{i}]"
        rt = _Table(f"robots[{i}]", raw)
        name = rt.text("name", None)
        if not _NAME.match(name):
            raise ConfigError(f"{where}.name = {name!r}: letters, digits, _ and - only")
        where = f"{source}: robots[{i}] ({name})"
        kind = rt.text("kind", None)
        if kind not in KINDS:
            raise ConfigError(f"{where}.kind = {kind!r}: unknown robot kind; one of {KINDS}")
        try:
            m, ident = _mount(f"{where}.mount", rt.data.pop("mount", None))
            robots.append(_robot(where, f"robots[{i}] ({name})", name, kind, rt, base_dir,
                                 defaults))  # fmt: skip
        except ConfigError as exc:
            msg = str(exc)
            raise ConfigError(msg if msg.startswith(source) else f"{where}: {msg}") from None
        mounts.append(m)
        kinds.append(kind)
        identity.append(ident)

    obstacles = []
    raw_obst = data.get("obstacles", [])
    if not isinstance(raw_obst, list):
        raise ConfigError(f"{source}: [[obstacles]]: expected an array of tables")
    for i, raw in enumerate(raw_obst):
        ot = _Table(f"{source}: obstacles[{i}]", raw)
        oname = ot.text("name", None)
        lo = tuple(v * MM for v in ot.nums("min_mm", 3, None))
        hi = tuple(v * MM for v in ot.nums("max_mm", 3, None))
        ot.done()
        obstacles.append(Box(oname, lo, hi))  # type: ignore[arg-type]

    raw_allowed = data.get("allowed_pairs", [])
    allowed = []
    if not isinstance(raw_allowed, list):
        raise ConfigError(f"{source}: allowed_pairs: expected a list of [a, b, reason]")
    for k, entry in enumerate(raw_allowed):
        ok = isinstance(entry, list) and len(entry) in (2, 3)
        if not ok or not all(isinstance(x, str) for x in entry):
            raise ConfigError(
                f'{source}: allowed_pairs[{k}] = {entry!r}: expected ["robot/link" or'
                ' "obstacle", "robot/link" or "obstacle", "reason"] (strings)'
            )
        allowed.append(AllowedPair(*entry))
    try:
        cell = Cell(tuple(robots), tuple(mounts), tuple(obstacles), tuple(allowed))
    except ConfigError as exc:
        raise ConfigError(f"{source}: {exc}") from None

    keys: dict[str, tuple[int, float]] = {}
    flat = []
    for k, j in enumerate(cell.joints):
        key = f"{j.name}_{'deg' if j.unit == 'rad' else 'mm'}"
        keys[key] = (k, DEG if j.unit == "rad" else MM)
        flat.append(key)
    home = np.concatenate([_home(r, kd) for r, kd in zip(robots, kinds)])
    raw_pose = data.get("pose", {})
    if not isinstance(raw_pose, dict):
        raise ConfigError(f"{source}: [pose]: expected a table")
    given = {f"{r}.{k}" for r, v in raw_pose.items() if isinstance(v, dict) for k in v}
    missing = [key for key in flat if key not in given]
    if missing:
        log.info("%s: [pose] takes the home value of %s", source, ", ".join(missing))
    pose = _pose_values(f"{source}: pose", raw_pose, cell, home, keys)
    poses = []
    raw_poses = data.get("poses", [])
    if not isinstance(raw_poses, list):
        raise ConfigError(f"{source}: [[poses]]: expected an array of tables")
    for i, raw in enumerate(raw_poses):
        if not isinstance(raw, dict):
            raise ConfigError(f"{source}: poses[{i}]: expected a table")
        raw = dict(raw)
        pt = _Table(
            f"{source}: poses[{i}]", {k: raw.pop(k) for k in ("name", "expect") if k in raw}
        )
        pname = pt.text("name", None)
        expect = pt.text("expect", "", log_default=False)
        where = f"{source}: poses[{i}] ({pname})"
        q = _pose_values(where, raw, cell, pose, keys)
        if range_check:
            _check_ranges(where, flat, cell, q)
        poses.append(CellPose(pname, q, expect))
    names = [p.name for p in poses]
    if len(set(names)) != len(names):
        raise ConfigError(f"{source}: poses: duplicate names in {names}")
    if range_check:
        _check_ranges(f"{source}: pose", flat, cell, pose)
    known = {"schema_version", "name", "defaults", "robots", "obstacles", "allowed_pairs", "pose",
             "poses", "covering"}  # fmt: skip
    unknown = sorted(set(data) - known)
    if unknown:
        raise ConfigError(f"{source}: unknown top-level key(s) {unknown}")
    wanted = data.get("defaults", "")
    if wanted not in ("", "built-in"):
        raise ConfigError(f'{source}: defaults = {wanted!r}: the only value is "built-in"')
    _log_defaults(source, defaults, bool(wanted))
    scene = None
    if _is_paper(kinds, identity, allowed):
        scene = scene_from_dict(to_schema1(data, source), source=source, range_check=range_check)
    name = data.get("name", Path(source).stem)
    if not isinstance(name, str):
        raise ConfigError(f"{source}: name: expected a string")
    return CellFile(name, source, cell, pose, tuple(poses), scene)


def to_schema1(data: dict, source: str = "<dict>") -> dict:
    """A schema-2 dict of the paper's cell (tripod, then planar_arm) as a schema-1 dict."""
    robots = data["robots"]
    tri, arm = dict(robots[0]), dict(robots[1])
    tname, aname = tri.pop("name"), arm.pop("name")
    for r in (tri, arm):
        r.pop("kind")
        r.pop("mount", None)
    tripod, turntable = _tripod_tables(f"robots[0] ({tname})", _Table("t", tri))
    serial, placement = _arm_tables(f"robots[1] ({aname})", _Table("a", arm))
    out: dict[str, Any] = {"schema_version": 1, "tripod": tripod, "turntable": turntable,
                           "serial": serial}  # fmt: skip
    for k in ("name", "defaults", "obstacles", "covering"):
        if k in data:
            out[k] = data[k]
    out.setdefault("name", Path(source).stem)

    def pose1(raw: dict, where: str) -> dict:
        p: dict[str, Any] = {}
        for rname, vals in raw.items():
            if rname not in (tname, aname) or not isinstance(vals, dict):
                if rname in ("name", "expect"):
                    p[rname] = vals
                    continue
                raise ConfigError(f"{where}.{rname}: no robot of that name")
            p.update(vals)
        return p

    pose = pose1(data.get("pose", {}), "pose")
    placement.update({k: pose.pop(k) for k in ("x_mm", "y_mm", "lambda_deg") if k in pose})
    out["placement"] = placement
    out["pose"] = pose
    out["poses"] = [pose1(p, f"poses[{i}]") for i, p in enumerate(data.get("poses", []))]
    return out


def paper_scene_from_dict(data: dict, *, source: str, range_check: bool = True) -> Scene:
    """The :class:`Scene` of a schema-2 file of the paper's cell; ConfigError otherwise."""
    cf = cell_from_dict(data, source=source, base_dir=Path(source).parent,
                        range_check=range_check)  # fmt: skip
    if cf.scene is None:
        kinds = ", ".join(
            f"{r.get('name')!r} ({r.get('kind')})" for r in data["robots"] if isinstance(r, dict)
        )
        raise ConfigError(f"{source}: robots {kinds}: {PAPER_CELL_ONLY}")
    return cf.scene


def cell_from_scene(scene: Scene, source: str) -> CellFile:
    """A schema-1 scene (the paper's cell) as a :class:`CellFile`."""
    cell = Cell.from_scene(scene)
    poses = tuple(CellPose(p.name, p.config.as_array(), p.expect) for p in scene.poses)
    return CellFile(scene.name, source, cell, scene.pose.as_array(), poses, scene)


def load_cell(path: str | Path | None = None, *, range_check: bool = True) -> CellFile:
    """Read any scene file (schema 1: the paper's cell, converted; schema 2: any cell)."""
    from .config import DEFAULT_SCENE, load_scene

    path = Path(path) if path is not None else DEFAULT_SCENE
    try:
        text = path.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise ConfigError(f"scene file not found: {path}") from None
    except OSError as exc:
        raise ConfigError(f"scene file {path}: cannot be read ({exc.strerror})") from None
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError(f"{path}: not valid TOML: {exc}") from exc
    if data.get("schema_version", 1) == 1:
        return cell_from_scene(load_scene(path, range_check=range_check), str(path))
    return cell_from_dict(data, source=str(path), base_dir=path.parent, range_check=range_check)


__all__ = [
    "IDENTITY",
    "KINDS",
    "PAPER_CELL_ONLY",
    "CellFile",
    "CellPose",
    "cell_from_dict",
    "cell_from_scene",
    "load_cell",
    "paper_scene_from_dict",
    "to_schema1",
]
