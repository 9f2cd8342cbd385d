"""Trajectories of any cell (:class:`kinematics.scene_file.CellFile`): files over all
robots' joints, and their certified check.

File format, schema 2 (TOML or CSV): timed waypoints whose keys are the scene's pose keys
``<robot>.<joint>_<deg|mm>`` (as in the scene's ``[[poses]]``) plus ``t_s``::

    schema_version = 2
    name = "reach"
    interpolation = "pchip"            # or "linear" (default)
    base_pose = "UR5 upright, tripod level"   # optional: a named pose of the scene
    [fixed]                            # optional: constant joints
    tripod.phi_deg = 10
    [[waypoints]]
    t_s = 0
    ur5.shoulder_lift_joint_deg = -90
    [[waypoints]]
    t_s = 2
    ur5.shoulder_lift_joint_deg = -30

CSV: a header ``t_s,ur5.shoulder_lift_joint_deg,...``, one row per waypoint, ``#`` comment
lines (``# interpolation = pchip``, ``# base_pose = NAME``, ``# name = ...``). A joint not
given is constant: the scene's ``[pose]`` or the ``base_pose``. Interpolation, the
:class:`~kinematics.trajectory.Trajectory` type and the certificate are those of the paper's
cell (:mod:`kinematics.trajectory`); the paper scene's own files (schema 1, keys ``z_mm``
...) are read by :func:`kinematics.trajectory.load_trajectory`.
"""

from __future__ import annotations

import csv
import math
import sys
import time
from collections.abc import Callable
from pathlib import Path
from types import SimpleNamespace

import numpy as np

from .cell_motion import CellBounds, cell_bounds
from .certificate import certify
from .params import DEG, MM, RANGE_TOL, ConfigError
from .scene_file import CellFile
from .trajectory import (
    INTERPOLATIONS,
    TIME_KEY,
    Labels,
    Trajectory,
    csv_lines,
    csv_table,
    read_trajectory_file,
)
from .trajectory_check import LimitInterval, TrajectoryReport, _limit_intervals, report

if sys.version_info >= (3, 11):
    pass
else:  # pragma: no cover
    pass

SCHEMA_VERSION = 2


def joint_keys(cf: CellFile) -> dict[str, tuple[int, float, str]]:
    """File key -> (column of the cell's joint vector, SI per file unit, unit)."""
    out = {}
    for k, j in enumerate(cf.cell.joints):
        rad = j.unit == "rad"
        out[cf.joint_key(k)] = (k, DEG if rad else MM, "deg" if rad else "mm")
    return out


def _unknown_key(cf: CellFile, where: str, key: str) -> ConfigError:
    robots = [r.name for r in cf.cell.robots]
    robot, dot, rest = key.partition(".")
    keys = joint_keys(cf)
    if not dot or robot not in robots:
        return ConfigError(
            f"{where}: {key}: no robot named {robot!r} (robots: {', '.join(robots)}; keys are "
            f"<robot>.<joint>_<deg|mm> and {TIME_KEY})"
        )
    known = [k for k in keys if k.startswith(robot + ".")]
    return ConfigError(f"{where}: {key}: unknown joint of {robot} (keys: {', '.join(known)})")


def _flat(row: dict, where: str) -> dict:
    """{robot: {joint_unit: v}} (TOML dotted keys) -> {"robot.joint_unit": v}."""
    out = {}
    for k, v in row.items():
        if isinstance(v, dict):
            for k2, v2 in v.items():
                if isinstance(v2, dict):
                    raise ConfigError(f"{where}: {k}.{k2}: expected <robot>.<joint>_<deg|mm> = v")
                out[f"{k}.{k2}"] = v2
        else:
            out[k] = v
    return out


def _number(v, where: str) -> float:
    if isinstance(v, bool) or not isinstance(v, int | float):
        raise ConfigError(f"{where}: expected a number, got {v!r}")
    return float(v)


def _base(cf: CellFile, name: str | None, source: str) -> np.ndarray:
    if not name:
        return np.array(cf.pose, dtype=np.float64)
    try:
        return np.array(cf.pose_named(name).q, dtype=np.float64)
    except ConfigError as exc:
        raise ConfigError(f"{source}: base_pose: {exc}") from None


def validate_cell_waypoints(cf: CellFile, times, q, labels, given: tuple[str, ...]) -> None:
    """Raise ConfigError naming the first bad waypoint (its label), key, unit and range: NaN,
    times not strictly increasing, a joint value outside the scene's range (the motion
    bounds of the certificate hold within the ranges)."""
    t = np.asarray(times, dtype=np.float64)
    q = np.asarray(q, dtype=np.float64)
    keys = {k: key for key, (k, _, _) in joint_keys(cf).items()}
    if t.size < 2:
        raise ConfigError(f"trajectory: need at least 2 waypoints, got {t.size}")
    bad = np.flatnonzero(~np.isfinite(t))
    if bad.size:
        raise ConfigError(f"{labels[bad[0]]}: {TIME_KEY} = {float(t[bad[0]])}: must be finite")
    nf = ~np.isfinite(q)
    if nf.any():
        i, j = np.argwhere(nf)[0]
        raise ConfigError(f"{labels[i]}: {keys[j]} = {float(q[i, j])}: must be a finite number")
    dec = np.flatnonzero(np.diff(t) <= 0)
    if dec.size:
        i = dec[0] + 1
        raise ConfigError(
            f"{labels[i]}: {TIME_KEY} = {t[i]:g} s must be > {TIME_KEY} = {t[i - 1]:g} s of "
            f"{labels[i - 1]} (times strictly increasing)"
        )
    joints = cf.cell.joints
    lo = np.array([j.lower for j in joints]) - RANGE_TOL
    hi = np.array([j.upper for j in joints]) + RANGE_TOL
    out = (q < lo) | (q > hi)
    if out.any():
        i, j = np.argwhere(out)[0]
        _, f, unit = joint_keys(cf)[keys[j]]
        where = (
            labels[i] if joints[j].name in given else f"{keys[j]} (constant, from the base pose)"
        )
        raise ConfigError(
            f"{where}: {keys[j]} = {q[i, j] / f:g} {unit} outside the allowed range "
            f"[{joints[j].lower / f:g}, {joints[j].upper / f:g}] {unit} (the certified "
            "check's motion bounds hold within the scene's joint ranges)"
        )


def cell_trajectory_from_dict(data: dict, cf: CellFile, *, source: str = "<dict>") -> Trajectory:
    """Validated trajectory from parsed TOML (see the module docstring)."""
    data = dict(data)
    version = data.pop("schema_version", SCHEMA_VERSION)
    if version != SCHEMA_VERSION:
        raise ConfigError(
            f"{source}: schema_version = {version!r}; trajectories of a cell other than the "
            f"paper's are schema {SCHEMA_VERSION} (keys <robot>.<joint>_<deg|mm>)"
        )
    name = data.pop("name", Path(source).stem)
    interp = data.pop("interpolation", "linear")
    if interp not in INTERPOLATIONS:
        raise ConfigError(f"{source}: interpolation = {interp!r}: must be one of {INTERPOLATIONS}")
    base = _base(cf, data.pop("base_pose", None), source)
    keys = joint_keys(cf)
    fixed = data.pop("fixed", {})
    if not isinstance(fixed, dict):
        raise ConfigError(f"{source}: [fixed] must be a table of <robot>.<joint>_<deg|mm> keys")
    for key, v in _flat(fixed, f"{source}: [fixed]").items():
        if key not in keys:
            raise _unknown_key(cf, f"{source}: [fixed]", key)
        k, f, _ = keys[key]
        base[k] = _number(v, f"[fixed].{key}") * f
    rows = data.pop("waypoints", None)
    if data:
        raise ConfigError(
            f"{source}: unknown key(s) {sorted(data)}; expected schema_version, name, "
            "interpolation, base_pose, [fixed], [[waypoints]]"
        )
    if not isinstance(rows, list) or not all(isinstance(r, dict) for r in rows):
        raise ConfigError(
            f"{source}: expected [[waypoints]] tables (t_s = ..., robot.joint_deg = ...)"
        )
    if len(rows) < 2:
        raise ConfigError(f"{source}: need at least 2 [[waypoints]], got {len(rows)}")
    labels = Labels("waypoints[{}]", range(len(rows)))
    flat = [_flat(r, labels[i]) for i, r in enumerate(rows)]
    for i, r in enumerate(flat):
        for key in r:
            if key != TIME_KEY and key not in keys:
                raise _unknown_key(cf, labels[i], key)
    cols = [c for c in keys if any(c in r for r in flat)]
    times = np.empty(len(rows))
    q = np.tile(base, (len(rows), 1))
    for i, r in enumerate(flat):
        if TIME_KEY not in r:
            raise ConfigError(f"{labels[i]}: {TIME_KEY} missing (required in every waypoint)")
        times[i] = _number(r[TIME_KEY], f"{labels[i]}: {TIME_KEY}")
        for c in cols:
            if c not in r:
                raise ConfigError(
                    f"{labels[i]}: {c} missing (given in other waypoints: a key is given in "
                    "every waypoint or in none)"
                )
            k, f, _ = keys[c]
            q[i, k] = _number(r[c], f"{labels[i]}: {c}") * f
    given = tuple(cf.cell.joints[keys[c][0]].name for c in cols)
    validate_cell_waypoints(cf, times, q, labels, given)
    return Trajectory(times, q, interp, str(name), given)


def cell_trajectory_from_csv(text: str, cf: CellFile, *, source: str = "<csv>") -> Trajectory:
    """Validated trajectory from CSV text (see the module docstring)."""
    meta, lines, numbers = csv_lines(text)
    if not lines:
        raise ConfigError(f"{source}: no header line (t_s,<robot>.<joint>_<deg|mm>,...)")
    header = [h.strip() for h in next(csv.reader([lines[0]]))]
    keys = joint_keys(cf)
    where = f"{source} line {numbers[0]} (header)"
    for h in header:
        if h != TIME_KEY and h not in keys:
            raise _unknown_key(cf, where, h)
    if TIME_KEY not in header:
        raise ConfigError(f"{where}: column {TIME_KEY} missing")
    dup = {h for h in header if header.count(h) > 1}
    if dup:
        raise ConfigError(f"{where}: duplicate column(s) {sorted(dup)}")
    if meta.get("schema_version", str(SCHEMA_VERSION)) != str(SCHEMA_VERSION):
        raise ConfigError(f"{source}: schema_version = {meta['schema_version']}, this reads 2")
    interp = meta.get("interpolation", "linear")
    if interp not in INTERPOLATIONS:
        raise ConfigError(f"{source}: interpolation = {interp!r}: must be one of {INTERPOLATIONS}")
    base = _base(cf, meta.get("base_pose"), source)
    body = lines[1:]
    labels = Labels(source.replace("{", "{{").replace("}", "}}") + " line {}", numbers[1:])
    if len(body) < 2:
        raise ConfigError(f"{source}: need at least 2 waypoint rows, got {len(body)}")
    table = csv_table(body, labels, header)
    times = table[:, header.index(TIME_KEY)]
    q = np.tile(base, (len(body), 1))
    for c_i, c in enumerate(header):
        if c != TIME_KEY:
            k, f, _ = keys[c]
            q[:, k] = table[:, c_i] * f
    given = tuple(cf.cell.joints[keys[c][0]].name for c in header if c != TIME_KEY)
    validate_cell_waypoints(cf, times, q, labels, given)
    return Trajectory(times, q, interp, meta.get("name", Path(source).stem), given)


def load_cell_trajectory(path: str | Path, cf: CellFile) -> Trajectory:
    """Read and validate a trajectory file (.toml or .csv) of the cell ``cf``."""
    path = Path(path)
    data = read_trajectory_file(path)
    if isinstance(data, str):
        return cell_trajectory_from_csv(data, cf, source=str(path))
    return cell_trajectory_from_dict(data, cf, source=str(path))


def _toml_key(key: str) -> str:
    robot, _, joint = key.partition(".")
    bare = all(c.isalnum() or c in "_-" for c in robot + joint)
    return key if bare else f'"{robot}"."{joint}"'


def save_cell_trajectory(cf: CellFile, traj: Trajectory, path: str | Path, *,
                         comment: str = "") -> Path:  # fmt: skip
    """Write ``traj`` (a trajectory of ``cf``'s cell) as TOML or CSV by suffix (mm / deg /
    s, full precision): TOML gives the joints in ``traj.columns`` per waypoint and the
    others once in [fixed]."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    keys = list(joint_keys(cf).items())
    names = [j.name for j in cf.cell.joints]
    cols = [(key, v) for key, v in keys if names[v[0]] in traj.columns]
    fixed = [(key, v) for key, v in keys if names[v[0]] not in traj.columns]

    def val(i: int, v) -> str:
        return repr(float(traj.q[i, v[0]] / v[1]))

    notes = [f"# {line}" for line in comment.splitlines()]
    if path.suffix.lower() == ".csv":
        notes += [f"# name = {traj.name}", f"# interpolation = {traj.interpolation}"]
        rows = [",".join([TIME_KEY, *(k for k, _ in cols + fixed)])]
        rows += [",".join([repr(float(t)), *(val(i, v) for _, v in cols + fixed)])
                 for i, t in enumerate(traj.times)]  # fmt: skip
        path.write_text("\n".join(notes + rows) + "\n", encoding="utf-8")
        return path
    name = traj.name.replace("\\", "\\\\").replace('"', '\\"')
    out = notes + [f"schema_version = {SCHEMA_VERSION}", f'name = "{name}"',
                   f'interpolation = "{traj.interpolation}"']  # fmt: skip
    if fixed:
        out += ["", "[fixed]"] + [f"{_toml_key(k)} = {val(0, v)}" for k, v in fixed]
    for i, t in enumerate(traj.times):
        out += ["", "[[waypoints]]", f"{TIME_KEY} = {float(t)!r}"]
        out += [f"{_toml_key(k)} = {val(i, v)}" for k, v in cols]
    path.write_text("\n".join(out) + "\n", encoding="utf-8")
    return path


def tripod_limit_intervals(
    cf: CellFile, traj: Trajectory, t: np.ndarray, time_tol: float = 1e-6,
    limit_step: float = 5e-4,
) -> list[LimitInterval]:  # fmt: skip
    """Tripod limits (legs, det J sign, joint angles) of every tripod robot of the cell over
    the samples t, as :func:`kinematics.trajectory_check.check_trajectory` checks them (its
    :func:`~kinematics.trajectory_check._limit_intervals` on the tripod's columns); the
    details name the robot."""
    from .limits import FLAG_NAMES, tripod_limits
    from .robots.tripod import TripodRobot

    out: list[LimitInterval] = []
    k = 0
    for r in cf.cell.robots:
        n = len(r.joints)
        if isinstance(r, TripodRobot):
            sub = Trajectory(traj.times, traj.q[:, k : k + n], traj.interpolation, traj.name)
            for v in _limit_intervals(SimpleNamespace(tripod=r.params), sub, t, time_tol,
                                      limit_step, tripod_limits, FLAG_NAMES):  # fmt: skip
                out.append(LimitInterval(v.t0, v.t1, v.limits,
                                         tuple(f"{r.name}: {d}" for d in v.detail)))  # fmt: skip
        k += n
    return sorted(out, key=lambda v: v.t0)


def check_cell_trajectory(
    cf: CellFile,
    traj: Trajectory,
    *,
    bounds: CellBounds | None = None,
    margin: float = 5e-3,
    floor: float = 1e-5,
    safety: float = 0.0,
    progress: Callable[[float, str], None] | None = None,
) -> TrajectoryReport:
    """Certified interference check of a trajectory of any cell (as
    :func:`kinematics.trajectory_check.check_trajectory`: a clearance ≤ ``safety`` [m] is a
    collision) and the tripod limits of its tripod robots."""
    t0 = time.perf_counter()
    if traj.q.shape[1] != cf.cell.dof:
        raise ConfigError(
            f"trajectory: {traj.q.shape[1]} columns, the cell has {cf.cell.dof} joints"
        )
    labels = Labels("waypoint {}", range(len(traj.times)))
    validate_cell_waypoints(cf, traj.times, traj.q, labels, traj.columns)
    if not (math.isfinite(margin) and math.isfinite(floor)):
        raise ConfigError("margin and floor must be finite")
    mb = bounds or cell_bounds(cf.cell)
    cert = certify(mb, traj, 1, margin=margin, floor=floor, safety=safety, progress=progress)
    limits = tripod_limit_intervals(cf, traj, cert.t)
    return report(traj, cert, mb.pair_names, limits, t0)
