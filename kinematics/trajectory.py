"""Timed trajectories of the whole cell and their certified interference check.

The paper checks a trajectory by discretising it and checking each position (Section 8:
"about 10⁶ positions per second ... discretely checking the trajectories"). Sampling alone
can step over a collision; here the sampling comes from a Lipschitz bound of the
kinematics, so that what lies *between* the samples is proven free too.

File format (TOML or CSV, see ``assets/trajectories/``): timed waypoints; columns carry
their unit — ``t_s`` and the scene file's pose keys ``z_mm psi_deg theta_deg phi_deg
theta1_deg theta2_deg theta3_deg x_mm y_mm lambda_deg``. A column not given is constant:
the scene's ``[pose]`` (or the named ``base_pose``; TOML also reads a ``[fixed]`` table).
Interpolation per column: ``linear`` or ``pchip`` (piecewise cubic Hermite with the
Fritsch–Butland derivatives, C¹). PCHIP is the smooth choice because every segment is
monotone between its two waypoints: it never overshoots (a trajectory whose waypoints
respect the joint ranges respects them everywhere) and the joint motion between two
samples inside a segment is exactly |q(t_b) − q(t_a)|, as for linear segments — the
certificate below needs no overshoot bound. A C² natural spline overshoots and would.
Angles are interpolated as given (no wrapping).

Certificate (:func:`certify`). Follow any body-fixed point p of a link along the motion
q(s): |dp/ds| ≤ Σ_j w_j |dq_j/ds| with w_j ≥ |∂p/∂q_j| over the scene's ranges
(:func:`body_weights`), so |p(s) − p(a)| ≤ w·TV[a, s], TV the per-coordinate total
variation of q, additive in s and equal to |q(s) − q(a)| within a segment (each coordinate
is monotone there; the samples include the waypoints). A pair's clearance (distance of the
capsule axes, or axis to box, minus the radii) moves by at most the displacement of its
two bodies' points: |c_p(s) − c_p(a)| ≤ w_p·TV[a, s], w_p = w_a + w_b, or the relative
bound of bodies that move together (:func:`pair_weights`). On [a, b] therefore
c_p(s) ≥ max(c_p(a) − w_p·TV[a, s], c_p(b) − w_p·TV[s, b]) with TV[a, s] + TV[s, b] =
|q(b) − q(a)|: if c_p(a), c_p(b) > 0 and c_p(a) + c_p(b) > w_p·|q(b) − q(a)| the pair is
free on all of [a, b], with c_p ≥ (c_p(a) + c_p(b) − w_p·|q(b) − q(a)|)/2 there. Pairs
are grouped; a group uses the largest weights and the smallest clearance of its pairs.
"""

from __future__ import annotations

import csv
import dataclasses
import io
import logging
import math
import sys
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path
from typing import Protocol

import numba
import numpy as np
from numba import njit, prange

from .config import _POSE_KEYS
from .interference import check_batch, mask_bits
from .model import SERIAL_LINKS, TRIPOD_LINKS, CellModel
from .params import N_Q, Q_FIELDS, ConfigError, Configuration, Scene
from .tripod import point_speed_bounds

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib

log = logging.getLogger(__name__)

SCHEMA_VERSION = 1
INTERPOLATIONS = ("linear", "pchip")
TIME_KEY = "t_s"
#: file column -> (index into Q_FIELDS, SI per file unit, unit)
COLUMNS = {
    key: (Q_FIELDS.index(fld), unit, "mm" if key.endswith("_mm") else "deg")
    for key, (fld, unit) in _POSE_KEYS.items()
}
COLUMN_OF_FIELD = {Q_FIELDS[i]: key for key, (i, _, _) in COLUMNS.items()}
_TOL = 1e-9  # SI slack on range checks (values written in mm / deg round-trip)
SMALL_BATCH = 4096  # batches smaller than this run on one numba thread


@contextmanager
def threads_for(n: int) -> Iterator[None]:
    """One numba thread for a batch of n < SMALL_BATCH items: waking the thread pool costs
    more than such a batch (milliseconds on a loaded machine, per kernel call)."""
    if n >= SMALL_BATCH:
        yield
        return
    old = numba.get_num_threads()
    numba.set_num_threads(1)
    try:
        yield
    finally:
        numba.set_num_threads(old)


# ---------------------------------------------------------------------------------------
# interpolation


def pchip_slopes(t: np.ndarray, y: np.ndarray) -> np.ndarray:
    """Fritsch–Butland derivatives (K, C) of the monotone cubic Hermite interpolant of
    y (K, C) at strictly increasing t (K,). Every derivative d_k has the sign of both
    adjacent secants (else 0) and |d_k| ≤ 3·|secant|, so each segment is monotone."""
    k = len(t)
    h = np.diff(t)[:, None]
    delta = np.diff(y, axis=0) / h
    d = np.zeros_like(y)
    if k == 2:
        d[:] = delta[0]
        return d
    h0, h1 = h[:-1], h[1:]
    w1, w2 = 2 * h1 + h0, h1 + 2 * h0
    same = np.sign(delta[:-1]) * np.sign(delta[1:]) > 0
    with np.errstate(divide="ignore", invalid="ignore"):
        hm = (w1 + w2) / (w1 / delta[:-1] + w2 / delta[1:])
    d[1:-1] = np.where(same, hm, 0.0)
    d[0] = _pchip_end(h[0], h[1], delta[0], delta[1])
    d[-1] = _pchip_end(h[-1], h[-2], delta[-1], delta[-2])
    return d


def _pchip_end(h0, h1, d0, d1):
    """One-sided three-point end derivative, limited to keep the end segment monotone."""
    d = ((2 * h0 + h1) * d0 - h0 * d1) / (h0 + h1)
    d = np.where(np.sign(d) != np.sign(d0), 0.0, d)
    clip = (np.sign(d0) != np.sign(d1)) & (np.abs(d) > np.abs(3 * d0))
    return np.where(clip, 3 * d0, d)


@njit(cache=True, parallel=True, error_model="numpy")
def _interp_kernel(times, q, slopes, t, cubic, out):
    """Interpolate q (K, C) at t (N,) into out (N, C): linear, or cubic Hermite with the
    derivatives ``slopes`` (K, C); t clamped to [times[0], times[-1]]."""
    k_n = times.shape[0]
    for n in prange(t.shape[0]):
        x = min(max(t[n], times[0]), times[k_n - 1])
        lo = 0
        hi = k_n - 1
        while hi - lo > 1:  # largest k ≤ K-2 with times[k] ≤ x
            mid = (lo + hi) // 2
            if times[mid] <= x:
                lo = mid
            else:
                hi = mid
        h = times[lo + 1] - times[lo]
        u = (x - times[lo]) / h
        v = 1.0 - u
        if cubic:
            h00 = (1.0 + 2.0 * u) * v * v
            h10 = u * v * v * h
            h01 = u * u * (3.0 - 2.0 * u)
            h11 = -u * u * v * h
            for j in range(q.shape[1]):
                out[n, j] = (
                    h00 * q[lo, j] + h10 * slopes[lo, j] + h01 * q[lo + 1, j]
                    + h11 * slopes[lo + 1, j]
                )  # fmt: skip
        else:
            for j in range(q.shape[1]):
                out[n, j] = v * q[lo, j] + u * q[lo + 1, j]


@dataclass(frozen=True, eq=False)
class Trajectory:
    """Timed waypoints of full configurations and their interpolation (SI).

    Attributes:
        times: (K,) strictly increasing [s], K ≥ 2.
        q: (K, 10) configurations at the waypoints, :data:`Q_FIELDS` order [m, rad].
        interpolation: "linear" or "pchip".
        name: label (file stem by default).
        columns: the fields the file gave per waypoint (the others are constant).
    """

    times: np.ndarray
    q: np.ndarray
    interpolation: str = "linear"
    name: str = ""
    columns: tuple[str, ...] = Q_FIELDS
    _slopes: np.ndarray = field(init=False, repr=False)

    def __post_init__(self) -> None:
        t = np.ascontiguousarray(self.times, dtype=np.float64)
        q = np.ascontiguousarray(self.q, dtype=np.float64)
        if t.ndim != 1 or t.size < 2 or q.shape != (t.size, N_Q):
            raise ConfigError(f"trajectory: need K ≥ 2 times and (K, {N_Q}) configurations")
        if not (np.isfinite(t).all() and np.isfinite(q).all()):
            raise ConfigError("trajectory: times and configurations must be finite")
        if not (np.diff(t) > 0).all():
            raise ConfigError("trajectory: t_s must be strictly increasing")
        if self.interpolation not in INTERPOLATIONS:
            raise ConfigError(
                f"interpolation = {self.interpolation!r}: must be one of {INTERPOLATIONS}"
            )
        object.__setattr__(self, "times", t)
        object.__setattr__(self, "q", q)
        slopes = pchip_slopes(t, q) if self.interpolation == "pchip" else np.zeros_like(q)
        object.__setattr__(self, "_slopes", slopes)

    @property
    def duration(self) -> float:
        """t_K − t_1 [s]."""
        return float(self.times[-1] - self.times[0])

    def configuration(self, t: float) -> Configuration:
        """The pose at time t [s] (clamped to the trajectory's span)."""
        return Configuration.from_array(self.at(np.array([t]))[0])

    def at(self, t, piece=None) -> np.ndarray:
        """Configurations (N, 10) at times t (N,) [s], clamped to [t_1, t_K] (exact at the
        waypoints). ``piece`` is ignored (a trajectory is one piece, see :class:`MotionPath`)."""
        t = np.ascontiguousarray(np.asarray(t, dtype=np.float64).ravel())
        out = np.empty((t.size, N_Q))
        with threads_for(t.size):
            _interp_kernel(self.times, self.q, self._slopes, t, self.interpolation == "pchip", out)
        return out

    def segment_speed(self) -> np.ndarray:
        """max |dq_j/dt| on each segment (K−1, 10) [SI/s], exact (the derivative of a cubic
        Hermite segment is a quadratic: endpoints and vertex)."""
        h = np.diff(self.times)[:, None]
        if self.interpolation == "linear":
            return np.abs(np.diff(self.q, axis=0)) / h
        y0, y1 = self.q[:-1], self.q[1:]
        d0, d1 = self._slopes[:-1], self._slopes[1:]
        a = 6 * (y0 - y1) / h + 3 * d0 + 3 * d1
        b = -6 * (y0 - y1) / h - 4 * d0 - 2 * d1
        with np.errstate(divide="ignore", invalid="ignore"):
            us = np.where(a != 0, -b / (2 * a), 0.0)
        us = np.clip(us, 0.0, 1.0)
        vertex = np.abs((a * us + b) * us + d0)
        return np.maximum(np.maximum(np.abs(d0), np.abs(d1)), vertex)

    def initial_samples(self, w: np.ndarray, margin: float) -> tuple[np.ndarray, np.ndarray]:
        """(piece (N,), t (N,)): every waypoint, and each segment cut into n equal steps
        with n·margin ≥ duration·(w · max speed): a bound w (10,) [m per SI unit] on the
        point motion then stays ≤ margin [m] per step."""
        h = np.diff(self.times)
        rate = self.segment_speed() @ w
        n = np.maximum(1, np.ceil(h * rate / margin)).astype(np.int64)
        total = int(n.sum())
        seg = np.repeat(np.arange(len(h)), n)
        i = np.arange(total) - np.repeat(np.cumsum(n) - n, n)
        t = np.empty(total + 1)
        t[:-1] = self.times[seg] + h[seg] * (i / n[seg])
        t[-1] = self.times[-1]
        return np.zeros(total + 1, dtype=np.int64), t


# ---------------------------------------------------------------------------------------
# files


def _ranges(scene: Scene) -> list[tuple[float, float, str]]:
    """Allowed (lo, hi, scene key) per Q field, SI."""
    tp, ss, pr = scene.tripod, scene.serial, scene.placement_ranges
    return [
        (*tp.z_range, "tripod.z_[min|max]_mm"),
        (*tp.psi_range, "tripod.psi_[min|max]_deg"),
        (*tp.theta_range, "tripod.theta_[min|max]_deg"),
        (*tp.phi_range, "tripod.phi_[min|max]_deg"),
        *((ss.joint_min[i], ss.joint_max[i], f"serial.joint_[min|max]_deg[{i}]") for i in range(3)),
        (*pr.x_range, "placement.x_[min|max]_mm"),
        (*pr.y_range, "placement.y_[min|max]_mm"),
        (*pr.lam_range, "placement.lambda_[min|max]_deg"),
    ]


def field_ranges(scene: Scene) -> np.ndarray:
    """(10, 2) allowed [lo, hi] of every Q field (SI): tripod ranges, serial joint limits,
    placement ranges of the scene."""
    return np.array([r[:2] for r in _ranges(scene)])


def _edge(value: float, col: str) -> str:
    return f"{value / COLUMNS[col][1]:g} {COLUMNS[col][2]}"


class Labels:
    """Row labels for messages, made on demand: ``Labels("f.csv line {}", numbers)[i]``."""

    def __init__(self, fmt: str, keys):
        self.fmt, self.keys = fmt, keys

    def __getitem__(self, i: int) -> str:
        return self.fmt.format(self.keys[i])


def validate_waypoints(scene: Scene, times, q, labels, given: tuple[str, ...]) -> None:
    """Raise ConfigError naming the first bad waypoint (its label) and field: NaN, a time
    not strictly increasing, a value out of the scene's range (with unit and range)."""
    t = np.asarray(times, dtype=np.float64)
    q = np.asarray(q, dtype=np.float64)
    if t.size < 2:
        raise ConfigError(f"trajectory: need at least 2 waypoints, got {t.size}")
    bad = np.flatnonzero(~np.isfinite(t))
    if bad.size:
        raise ConfigError(f"{labels[bad[0]]}: {TIME_KEY} = {float(t[bad[0]])}: must be finite")
    nf = ~np.isfinite(q)
    if nf.any():
        i, j = np.argwhere(nf)[0]
        col = COLUMN_OF_FIELD[Q_FIELDS[j]]
        raise ConfigError(f"{labels[i]}: {col} = {float(q[i, j])}: must be a finite number")
    dec = np.flatnonzero(np.diff(t) <= 0)
    if dec.size:
        i = dec[0] + 1
        raise ConfigError(
            f"{labels[i]}: {TIME_KEY} = {t[i]:g} s must be > {TIME_KEY} = {t[i - 1]:g} s of "
            f"{labels[i - 1]} (times strictly increasing)"
        )
    rng = _ranges(scene)
    lo = np.array([r[0] for r in rng]) - _TOL
    hi = np.array([r[1] for r in rng]) + _TOL
    out = (q < lo) | (q > hi)
    if out.any():
        i, j = np.argwhere(out)[0]
        col = COLUMN_OF_FIELD[Q_FIELDS[j]]
        _, unit, name = COLUMNS[col]
        where = labels[i] if Q_FIELDS[j] in given else f"{col} (constant, from the base pose)"
        raise ConfigError(
            f"{where}: {col} = {_edge(q[i, j], col)} outside the allowed range "
            f"[{rng[j][0] / unit:g}, {rng[j][1] / unit:g}] {name} ({rng[j][2]})"
        )


def _base(scene: Scene, base_pose: str | None, source: str) -> np.ndarray:
    if not base_pose:
        return scene.pose.as_array()
    try:
        return scene.pose_named(base_pose).as_array()
    except KeyError as exc:
        raise ConfigError(f"{source}: base_pose: {exc.args[0]}") from None


def _number(v, where: str) -> float:
    if isinstance(v, bool) or not isinstance(v, int | float):
        raise ConfigError(f"{where}: expected a number, got {v!r}")
    return float(v)


def _unknown(where: str, keys) -> ConfigError:
    known = ", ".join([TIME_KEY, *COLUMNS])
    return ConfigError(
        f"{where}: unknown column(s) {sorted(keys)}; known: {known} "
        "(every column carries its unit: _s, _mm, _deg)"
    )


def trajectory_from_dict(data: dict, scene: Scene, *, source: str = "<dict>") -> Trajectory:
    """Validated trajectory from parsed TOML: ``schema_version``, ``name``,
    ``interpolation``, ``base_pose``, ``[fixed]``, ``[[waypoints]]`` (t_s and pose keys)."""
    data = dict(data)
    version = data.pop("schema_version", SCHEMA_VERSION)
    if version != SCHEMA_VERSION:
        raise ConfigError(f"{source}: schema_version = {version!r}, this program reads 1")
    name = data.pop("name", Path(source).stem)
    interp = data.pop("interpolation", "linear")
    if interp not in INTERPOLATIONS:
        raise ConfigError(f"{source}: interpolation = {interp!r}: must be one of {INTERPOLATIONS}")
    base = _base(scene, data.pop("base_pose", None), source)
    fixed = data.pop("fixed", {})
    if not isinstance(fixed, dict):
        raise ConfigError(f"{source}: [fixed] must be a table of pose keys")
    unknown = set(fixed) - set(COLUMNS)
    if unknown:
        raise _unknown(f"{source}: [fixed]", unknown)
    for key, v in fixed.items():
        i, unit, _ = COLUMNS[key]
        base[i] = _number(v, f"[fixed].{key}") * unit
    rows = data.pop("waypoints", None)
    if data:
        raise ConfigError(
            f"{source}: unknown key(s) {sorted(data)}; expected schema_version, name, "
            "interpolation, base_pose, [fixed], [[waypoints]]"
        )
    if not isinstance(rows, list) or not all(isinstance(r, dict) for r in rows):
        raise ConfigError(f"{source}: expected [[waypoints]] tables (t_s = ..., z_mm = ...)")
    if len(rows) < 2:
        raise ConfigError(f"{source}: need at least 2 [[waypoints]], got {len(rows)}")
    labels = Labels("waypoints[{}]", range(len(rows)))
    cols = [c for c in COLUMNS if any(c in r for r in rows)]
    times = np.empty(len(rows))
    q = np.tile(base, (len(rows), 1))
    for i, r in enumerate(rows):
        unknown = set(r) - set(COLUMNS) - {TIME_KEY}
        if unknown:
            raise _unknown(labels[i], unknown)
        if TIME_KEY not in r:
            raise ConfigError(f"{labels[i]}: {TIME_KEY} missing (required in every waypoint)")
        times[i] = _number(r[TIME_KEY], f"{labels[i]}: {TIME_KEY}")
        for c in cols:
            if c not in r:
                raise ConfigError(
                    f"{labels[i]}: {c} missing (given in other waypoints: a column is given "
                    "in every waypoint or in none)"
                )
            j, unit, _ = COLUMNS[c]
            q[i, j] = _number(r[c], f"{labels[i]}: {c}") * unit
    given = tuple(Q_FIELDS[COLUMNS[c][0]] for c in cols)
    validate_waypoints(scene, times, q, labels, given)
    return Trajectory(times, q, interp, str(name), given)


def trajectory_from_csv(text: str, scene: Scene, *, source: str = "<csv>") -> Trajectory:
    """Validated trajectory from CSV text: a header (``t_s`` and pose keys), one row per
    waypoint; ``#`` lines are comments, ``# interpolation = pchip``, ``# base_pose = NAME``
    and ``# name = ...`` set options."""
    meta: dict[str, str] = {}
    lines: list[str] = []
    numbers: list[int] = []
    for n, line in enumerate(text.splitlines(), start=1):
        s = line.strip()
        if not s:
            continue
        if s.startswith("#"):
            key, eq, value = s.lstrip("#").partition("=")
            if eq and key.strip() in ("interpolation", "base_pose", "name", "schema_version"):
                meta[key.strip()] = value.strip()
            continue
        lines.append(line)
        numbers.append(n)
    if not lines:
        raise ConfigError(f"{source}: no header line (t_s,z_mm,...)")
    header = [h.strip() for h in next(csv.reader([lines[0]]))]
    unknown = set(header) - set(COLUMNS) - {TIME_KEY}
    if unknown:
        raise _unknown(f"{source} line {numbers[0]} (header)", unknown)
    if TIME_KEY not in header:
        raise ConfigError(f"{source} line {numbers[0]} (header): column {TIME_KEY} missing")
    dup = {h for h in header if header.count(h) > 1}
    if dup:
        raise ConfigError(f"{source} line {numbers[0]} (header): duplicate column(s) {sorted(dup)}")
    if meta.get("schema_version", "1") != "1":
        raise ConfigError(f"{source}: schema_version = {meta['schema_version']}, this reads 1")
    interp = meta.get("interpolation", "linear")
    if interp not in INTERPOLATIONS:
        raise ConfigError(f"{source}: interpolation = {interp!r}: must be one of {INTERPOLATIONS}")
    base = _base(scene, meta.get("base_pose"), source)
    body, labels = lines[1:], Labels(source.replace("{", "{{").replace("}", "}}") + " line {}",
                                     numbers[1:])  # fmt: skip
    if len(body) < 2:
        raise ConfigError(f"{source}: need at least 2 waypoint rows, got {len(body)}")
    try:
        with np.errstate(all="ignore"):
            table = np.loadtxt(io.StringIO("\n".join(body)), delimiter=",", ndmin=2)
        if table.shape[1] != len(header):
            raise ValueError
    except ValueError:
        table = _csv_rows_slowly(body, labels, header)
    times = table[:, header.index(TIME_KEY)]
    q = np.tile(base, (len(body), 1))
    for c_i, c in enumerate(header):
        if c != TIME_KEY:
            j, unit, _ = COLUMNS[c]
            q[:, j] = table[:, c_i] * unit
    given = tuple(Q_FIELDS[COLUMNS[c][0]] for c in header if c != TIME_KEY)
    validate_waypoints(scene, times, q, labels, given)
    return Trajectory(times, q, interp, meta.get("name", Path(source).stem), given)


def _csv_rows_slowly(body, labels, header) -> np.ndarray:
    """Row-by-row parse that names the line and column of the first bad field."""
    out = np.empty((len(body), len(header)))
    for i, row in enumerate(csv.reader(body)):
        if len(row) != len(header):
            raise ConfigError(f"{labels[i]}: {len(row)} fields, the header has {len(header)}")
        for j, v in enumerate(row):
            try:
                out[i, j] = float(v)
            except ValueError:
                msg = f"{labels[i]}: {header[j]} = {v.strip()!r} is not a number"
                raise ConfigError(msg) from None
    return out


def load_trajectory(path: str | Path, scene: Scene) -> Trajectory:
    """Read and validate a trajectory file (.toml or .csv) against ``scene``'s ranges."""
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise ConfigError(f"trajectory file not found: {path}") from None
    except OSError as exc:
        raise ConfigError(f"trajectory file {path}: {exc}") from None
    if path.suffix.lower() == ".csv":
        return trajectory_from_csv(text, scene, source=str(path))
    if path.suffix.lower() != ".toml":
        raise ConfigError(f"{path}: unknown trajectory format (expected .toml or .csv)")
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError(f"{path}: not valid TOML: {exc}") from exc
    return trajectory_from_dict(data, scene, source=str(path))


def save_trajectory(traj: Trajectory, path: str | Path, *, comment: str = "") -> Path:
    """Write ``traj`` as TOML or CSV (by suffix), mm / deg / s, full float precision.
    TOML: the fields in ``traj.columns`` per waypoint, the others once in [fixed]."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    cols = [COLUMN_OF_FIELD[f] for f in Q_FIELDS if f in traj.columns]
    fixed = [COLUMN_OF_FIELD[f] for f in Q_FIELDS if f not in traj.columns]

    def val(i: int, c: str) -> str:
        j, unit, _ = COLUMNS[c]
        return repr(float(traj.q[i, j] / unit))

    notes = [f"# {line}" for line in comment.splitlines()]
    if path.suffix.lower() == ".csv":  # no [fixed] table: every column on every row
        notes += [f"# name = {traj.name}", f"# interpolation = {traj.interpolation}"]
        rows = [",".join([TIME_KEY, *cols, *fixed])]
        rows += [",".join([repr(float(t)), *(val(i, c) for c in cols + fixed)])
                 for i, t in enumerate(traj.times)]  # fmt: skip
        path.write_text("\n".join(notes + rows) + "\n", encoding="utf-8")
        return path
    out = notes + [
        f"schema_version = {SCHEMA_VERSION}",
        f"name = {_toml_str(traj.name)}",
        f'interpolation = "{traj.interpolation}"',
    ]
    if fixed:
        out += ["", "[fixed]"] + [f"{c} = {val(0, c)}" for c in fixed]
    for i, t in enumerate(traj.times):
        out += ["", "[[waypoints]]", f"{TIME_KEY} = {float(t)!r}"]
        out += [f"{c} = {val(i, c)}" for c in cols]
    path.write_text("\n".join(out) + "\n", encoding="utf-8")
    return path


def _toml_str(s: str) -> str:
    return '"' + s.replace("\\", "\\\\").replace('"', '\\"') + '"'


# ---------------------------------------------------------------------------------------
# Lipschitz bounds


def tripod_tilt_radius(tripod) -> float:
    """Bound [m] on the distance of any tripod link point from the tilt axis (Y0): the
    tilt φ moves such a point by at most this per radian.

    In frame 1 the axis is the line x = −x0, z = 0, so a point's distance from it is
    |(x + x0, z)|. D_i: ≤ R + |x0|. O = (x1, y1, z) with |x1| = r/2 |M11 − M22| ≤ r and
    |y1| = r |M21| ≤ r, so |O − (0, 0, z)| ≤ √2 r; E_i = O + M e_i: ≤ (1 + √2) r;
    O' = O + h n: ≤ √2 r + h. Hence ≤ √(x0² + Z²) + max((1 + √2) r, √2 r + h) with
    Z = max |z| over the z range. Link points are convex combinations of these joint
    points and the distance from a line is convex, so the bound covers them.
    """
    r, h, R = tripod.platform_radius, tripod.tool_offset, tripod.base_radius
    x0 = tripod.base_offset_x
    zmax = max(abs(tripod.z_range[0]), abs(tripod.z_range[1]))
    top = math.hypot(x0, zmax) + max((1 + math.sqrt(2)) * r, math.sqrt(2) * r + h)
    return max(R + abs(x0), top)


def box_tilt_radius(lo, hi, x0: float) -> float:
    """Largest distance [m] of a frame-1 box (lo, hi corners) from the tilt axis: at a
    corner (the distance from a line is convex)."""
    return max(math.hypot(x + x0, z) for x in (lo[0], hi[0]) for z in (lo[2], hi[2]))


def body_weights(scene: Scene) -> tuple[np.ndarray, np.ndarray]:
    """Per body (model.body_names order): (w0 (B, 10), w1 (B, 10)) [m per m or rad]:
    bounds on how far any point of the body moves per unit change of each Q field, in
    frame 0 (w0) and, for the tripod side, in frame 1 (w1; frame 0 rows for the rest).

    Tripod links: (L_z, L_ψ, L_θ) of :func:`kinematics.tripod.point_speed_bounds` in
    frame 1 plus the tilt radius for φ; the base edges and the turntable move only with φ.
    Serial link k (1..3), with S_k = s1 + .. + sk: θ1 turns it about A' (≤ S_k), θ2 about
    B' (≤ S_k − s1), θ3 about C' (link 3 only, ≤ s3), λ about the vertical through A'
    (horizontal distance ≤ S_k); x_s, y_s translate it (1 per m). Obstacles do not move.
    """
    tp, ss = scene.tripod, scene.serial
    try:
        lz, lpsi, ltheta = (float(v) for v in point_speed_bounds(tp))
    except ValueError as exc:  # angle ranges reaching the undefined α of eq. (1)
        raise ConfigError(f"tripod.psi/theta ranges: {exc}") from None
    rho_t = tripod_tilt_radius(tp)
    rho_b = tp.base_radius + abs(tp.base_offset_x)
    rho_tt = box_tilt_radius(*scene.turntable.box_frame1(), tp.base_offset_x)
    names = list(TRIPOD_LINKS) + list(SERIAL_LINKS) + ["turntable"]
    names += [f"obstacle:{b.name}" for b in scene.obstacles]
    w0 = np.zeros((len(names), N_Q))
    w1 = np.zeros((len(names), N_Q))
    s = np.cumsum(ss.link_lengths)
    for b, name in enumerate(names):
        if name.startswith("base"):
            w0[b, 3] = rho_b
        elif name in TRIPOD_LINKS:
            w1[b, :3] = (lz, lpsi, ltheta)
            w0[b, :4] = (lz, lpsi, ltheta, rho_t)
        elif name == "turntable":
            w0[b, 3] = rho_tt
        elif name in SERIAL_LINKS:
            k = SERIAL_LINKS.index(name)
            w0[b, 4:10] = (s[k], s[k] - s[0], ss.link_lengths[2] if k == 2 else 0.0, 1, 1, s[k])
            w1[b] = w0[b]
    return w0, w1


def pair_weights(model: CellModel) -> np.ndarray:
    """(P, 10) [m per unit]: bound on how fast each checked pair's clearance changes per
    unit of each Q field. Pairs on the tripod side (links, base, turntable) move rigidly
    with φ, so their relative motion is measured in frame 1; two serial links i < j move
    relative to each other only by the joints between them (θ_m, i < m ≤ j, turning
    link j about joint m: ≤ s_m + .. + s_j); any other pair: the sum of the two bodies'
    frame-0 bounds."""
    w0, w1 = body_weights(model.scene)
    names = model.body_names
    tri = set(TRIPOD_LINKS) | {"turntable"}
    s = model.scene.serial.link_lengths
    out = np.zeros((model.n_pairs, N_Q))
    for p, (a, b) in enumerate(model.pairs):
        na, nb = names[a], names[b]
        if na in tri and nb in tri:
            out[p] = w1[a] + w1[b]
        elif na in SERIAL_LINKS and nb in SERIAL_LINKS:
            i, j = sorted((SERIAL_LINKS.index(na), SERIAL_LINKS.index(nb)))
            for m in range(i + 1, j + 1):
                out[p, 4 + m] = sum(s[m : j + 1])
        else:
            out[p] = w0[a] + w0[b]
    return out


def pair_group_name(na: str, nb: str) -> str:
    """The group a pair is certified in (its weights are the group's maximum)."""
    tri = set(TRIPOD_LINKS) | {"turntable"}
    if na.startswith("obstacle:") or nb.startswith("obstacle:"):
        return "obstacles"
    if na in tri and nb in tri:
        return "tripod"
    if na in SERIAL_LINKS and nb in SERIAL_LINKS:
        return "serial"
    k = na if na in SERIAL_LINKS else nb
    return f"{k}–tripod"


@dataclass(frozen=True, eq=False)
class MotionBounds:
    """Lipschitz weights of a model's pairs, grouped for the certificate.

    Attributes:
        model: the full model (all pairs).
        names: (G,) group names.
        weights: (G, 10) per group: elementwise max of its pairs' weights [m per unit].
        pair_weights: (P, 10) per pair (:func:`pair_weights`).
        pair_group: (P,) group of each pair.
        submodels: per group, the model restricted to its pairs.
        subpairs: per group, the global pair index of each of its pairs.
    """

    model: CellModel
    names: tuple[str, ...]
    weights: np.ndarray
    pair_weights: np.ndarray
    pair_group: np.ndarray
    submodels: tuple[CellModel, ...]
    subpairs: tuple[np.ndarray, ...]

    @property
    def w_all(self) -> np.ndarray:
        """(10,) weights valid for every pair."""
        return self.weights.max(axis=0)


def motion_bounds(model: CellModel) -> MotionBounds:
    """Group the model's pairs (tripod-internal, serial-internal, each serial link against
    the tripod side, obstacles) and their Lipschitz weights."""
    pw = pair_weights(model)
    bn = model.body_names
    keys = [pair_group_name(bn[a], bn[b]) for a, b in model.pairs]
    names = tuple(dict.fromkeys(keys))
    group = np.array([names.index(k) for k in keys], dtype=np.int64)
    weights = np.array([pw[group == g].max(axis=0) for g in range(len(names))])
    subs, idx = [], []
    for g in range(len(names)):
        sel = np.flatnonzero(group == g)
        subs.append(
            dataclasses.replace(
                model,
                pairs=np.ascontiguousarray(model.pairs[sel]),
                pair_kind=np.ascontiguousarray(model.pair_kind[sel]),
                pair_class=np.ascontiguousarray(model.pair_class[sel]),
            )
        )
        idx.append(sel)
    return MotionBounds(model, names, weights, pw, group, tuple(subs), tuple(idx))


# ---------------------------------------------------------------------------------------
# certificate

PROVEN, NEAR, BOUNDARY, COLLIDING = 0, 1, 2, 3
_EPS = 1e-9  # m: floating-point slack of the clearance test


class MotionPath(Protocol):
    """Pieces of continuous motion, each monotone per coordinate between its knots."""

    def at(self, t: np.ndarray, piece: np.ndarray) -> np.ndarray: ...

    def initial_samples(self, w: np.ndarray, margin: float) -> tuple[np.ndarray, np.ndarray]: ...


@dataclass(frozen=True, eq=False)
class Certificate:
    """What :func:`certify` proved about a path (times in the pieces' own parameter).

    Samples (all evaluated configurations, sorted by piece then time):
        piece, t: (N,); clearance: (N,) [m] smallest clearance of the evaluated groups
        (at refined samples only the groups not yet proven are evaluated);
        pair: (N,) global pair index attaining it; collide: (N,) bool (clearance ≤ safety);
        mask: (N, W) uint64 colliding pairs (bit p of word p // 64).
    Intervals (a partition of every piece's span, sorted):
        iv_piece, iv_t: (M,), (M, 2); iv_status: (M,) PROVEN (free, proven) / NEAR
        (unproven, refinement hit the floor: a near-contact) / BOUNDARY (one end collides)
        / COLLIDING (both ends collide).
    lower_bound: (n_pieces,) [m] certified lower bound of the clearance over the whole
        piece (negative: a penetration depth bound when it collides); dead: (n_pieces,)
        bool, refinement stopped at the first collision (the bound is then meaningless).
    """

    piece: np.ndarray
    t: np.ndarray
    clearance: np.ndarray
    pair: np.ndarray
    collide: np.ndarray
    mask: np.ndarray
    iv_piece: np.ndarray
    iv_t: np.ndarray
    iv_status: np.ndarray
    lower_bound: np.ndarray
    dead: np.ndarray
    rounds: int
    seconds: float
    margin: float
    floor: float
    safety: float
    truncated: bool = False  # max_samples / max_rounds reached: some NEAR are not near

    def piece_free(self) -> np.ndarray:
        """(n_pieces,) bool: every interval of the piece proven free."""
        n = len(self.lower_bound)
        bad = np.zeros(n, dtype=bool)
        np.logical_or.at(bad, self.iv_piece, self.iv_status != PROVEN)
        return ~bad & ~self.dead

    def pairs_at(self, i: int) -> list[int]:
        """Global indices of the pairs colliding at sample i."""
        return mask_bits(self.mask[i])


_G_PROVEN, _G_COLLIDING, _G_FREE, _G_BOUNDARY, _G_NONE = 0, 3, 4, 5, -1


@njit(cache=True, parallel=True, error_model="numpy")
def _global_test(q, c, piece, w, eps, status, lb):
    """For each pair of consecutive samples (i, i+1) of a piece: _G_PROVEN if
    c_i + c_i+1 > w·|Δq| + eps with both c > 0 (lb = the certified lower bound
    (c_i + c_i+1 − w·|Δq|)/2), _G_COLLIDING if both c ≤ 0, else _G_FREE (both free,
    unproven) or _G_BOUNDARY (one end collides); _G_NONE between pieces."""
    for i in prange(status.shape[0]):
        if piece[i] != piece[i + 1]:
            status[i] = _G_NONE
            continue
        d = 0.0
        for j in range(q.shape[1]):
            d += w[j] * abs(q[i + 1, j] - q[i, j])
        ca = c[i]
        cb = c[i + 1]
        fa = ca > 0.0
        fb = cb > 0.0
        lb[i] = 0.5 * (ca + cb - d)
        if fa and fb:
            status[i] = _G_PROVEN if ca + cb > d + eps else _G_FREE
        elif not fa and not fb:
            status[i] = _G_COLLIDING
        else:
            status[i] = _G_BOUNDARY


def _min_into(lower: np.ndarray, piece: np.ndarray, values: np.ndarray) -> None:
    """lower[piece[i]] = min(lower[piece[i]], values[i])."""
    if values.size == 0:
        return
    if piece[0] == piece[-1] and (piece == piece[0]).all():
        lower[piece[0]] = min(lower[piece[0]], float(values.min()))
    else:
        np.minimum.at(lower, piece, values)


def _order(piece: np.ndarray, t: np.ndarray) -> np.ndarray:
    """Permutation sorting by (piece, t); a stable sort of t for one piece (the samples
    come as long sorted runs, which timsort merges in linear time)."""
    if piece.size == 0 or (piece == piece[0]).all():
        return np.argsort(t, kind="stable")
    return np.lexsort((t, piece))


class _Store:
    """Growing columns of evaluated samples."""

    def __init__(self):
        self.parts: list[tuple] = []

    def add(self, piece, t, c, pair, collide, mask):
        self.parts.append((piece, t, c, pair, collide, mask))

    def arrays(self):
        cols = [np.concatenate(col) for col in zip(*self.parts)]
        order = _order(cols[0], cols[1])
        return [c[order] for c in cols]


def _group_eval(mb: MotionBounds, q: np.ndarray, which: np.ndarray):
    """Clearances of the groups ``which`` (n, G) bool at q (n, 10): c (n, G) [m] (+inf
    where not evaluated), min pair (n, G) global, colliding-pair mask (n, W) global."""
    n, g_n = which.shape
    c = np.full((n, g_n), np.inf)
    pair = np.full((n, g_n), -1, dtype=np.int64)
    words = max(1, (mb.model.n_pairs + 63) // 64)
    mask = np.zeros((n, words), dtype=np.uint64)
    for g in range(g_n):
        rows = np.flatnonzero(which[:, g])
        if rows.size == 0 or mb.subpairs[g].size == 0:
            continue
        res = check_batch(mb.submodels[g], q[rows], threads=1 if rows.size < SMALL_BATCH else None)
        c[rows, g] = res.clearance
        pair[rows, g] = mb.subpairs[g][np.maximum(res.min_pair, 0)]
        hit = np.flatnonzero(res.collide)
        if hit.size:
            local = np.unpackbits(res.mask[hit].view(np.uint8), axis=1, bitorder="little")
            for lp in np.flatnonzero(local.any(axis=0)):
                gp = int(mb.subpairs[g][lp])
                on = hit[local[:, lp].astype(bool)]
                mask[rows[on], gp >> 6] |= np.uint64(1) << np.uint64(gp & 63)
    return c, pair, mask


def certify(
    mb: MotionBounds,
    path: MotionPath,
    n_pieces: int = 1,
    *,
    margin: float = 5e-3,
    floor: float = 1e-5,
    safety: float = 0.0,
    stop_at_collision: bool = False,
    max_samples: int = 50_000_000,
    max_rounds: int = 64,
    progress: Callable[[float, str], None] | None = None,
) -> Certificate:
    """Prove a path free of collisions between its samples, or find where it is not.

    Args:
        mb: :func:`motion_bounds` of the model.
        path: the motion (a :class:`Trajectory`, or pieces such as planner edges).
        n_pieces: number of pieces of ``path``.
        margin: target bound [m] on any point's motion per initial step.
        floor: an interval whose motion bound is ≤ this [m] is not bisected further: if
            unproven it is a near-contact (clearance within ``floor`` of zero); a collision
            boundary is located to within it.
        safety: clearance [m] required (it is subtracted from every clearance).
        stop_at_collision: stop refining a piece at its first colliding sample (planner).
        max_samples: refinement stops (remaining intervals: NEAR) beyond this many samples.
        max_rounds: bisection rounds at most.
        progress: ``progress(fraction, message)`` callback.

    Method: check the initial samples with all pairs; an interval is proven when
    c(a) + c(b) > w·V for the weights w valid for every pair. Elsewhere, each group of
    pairs is tested with its own weights and clearance; intervals failing for some group
    are bisected, the midpoint evaluated for the failing groups only, until proven, or a
    sample collides, or the interval's motion bound is ≤ ``floor``. Intervals with one
    colliding end are bisected (all groups) to locate the contact.
    """
    t_start = time.perf_counter()
    if margin <= 0 or floor <= 0:
        raise ConfigError("margin and floor must be > 0 mm")
    w_all = mb.w_all
    W = mb.weights
    g_n = len(mb.names)
    all_groups = np.ones(g_n, dtype=bool)
    piece, t = path.initial_samples(w_all, margin)
    if len(t) > max_samples:
        raise ConfigError(
            f"{len(t)} samples needed for a margin of {margin * 1e3:g} mm (limit {max_samples});"
            " raise the margin"
        )
    q = path.at(t, piece)
    res = check_batch(mb.model, q, threads=1 if len(q) < SMALL_BATCH else None)
    c = res.clearance - safety
    store = _Store()
    coll = c <= 0.0
    store.add(piece, t, res.clearance, res.min_pair.astype(np.int64), coll, res.mask.copy())
    lower = np.full(n_pieces, np.inf)
    dead = np.zeros(n_pieces, dtype=bool)
    if stop_at_collision:
        dead[piece[coll]] = True
    finals: list[tuple] = []

    def final(pc, ta, tb, status, lb=None):
        if len(pc):
            finals.append((pc, ta, tb, np.full(len(pc), status, dtype=np.int8)))
            if lb is not None:
                _min_into(lower, pc, lb)

    def final_iv(iv, sel, status):  # unproven: record its clearance lower bound too
        sub = {k: v[sel] for k, v in iv.items()}
        final(sub["piece"], sub["ta"], sub["tb"], status, _unproven_bound(sub, w_all) + safety)

    # round 0: the global test on consecutive samples of the same piece
    status0 = np.empty(max(len(t) - 1, 0), dtype=np.int8)
    lb0 = np.empty(len(status0))
    with threads_for(len(t)):
        _global_test(q, c, piece, w_all, _EPS, status0, lb0)
    ok = np.flatnonzero(status0 == _G_PROVEN)
    _min_into(lower, piece[ok], lb0[ok] + safety)
    final(piece[ok], t[ok], t[ok + 1], PROVEN)
    both = np.flatnonzero(status0 == _G_COLLIDING)
    final(piece[both], t[both], t[both + 1], COLLIDING, lb0[both] + safety)
    a = np.flatnonzero(status0 >= _G_FREE)
    b = a + 1
    free2 = status0[a] == _G_FREE
    ends = np.unique(np.concatenate([a, b]))
    cg = np.full((len(ends), g_n), np.inf)
    if len(ends):
        cg_e, _, _ = _group_eval(mb, q[ends], np.ones((len(ends), g_n), dtype=bool))
        cg = cg_e - safety
    ia, ib = np.searchsorted(ends, a), np.searchsorted(ends, b)
    iv = {
        "piece": piece[a], "ta": t[a], "tb": t[b], "qa": q[a], "qb": q[b],
        "ca": cg[ia], "cb": cg[ib], "mask": np.ones((len(a), g_n), dtype=bool),
        "kind": np.where(free2, 0, 1).astype(np.int8),
    }  # fmt: skip
    del q, cg
    iv = _test(iv, W, lower, safety, final)
    n_samples = len(t)
    rounds = 0
    truncated = False
    while len(iv["piece"]) and rounds < max_rounds:
        if stop_at_collision:
            keep = ~dead[iv["piece"]]
            iv = {k: v[keep] for k, v in iv.items()}
        V = np.abs(iv["qb"] - iv["qa"])
        dg = V @ W.T
        d_fail = np.where(iv["mask"], dg, 0.0).max(axis=1) if g_n else np.zeros(len(V))
        stop = np.where(iv["kind"] == 0, d_fail, V @ w_all) <= floor
        if n_samples + int((~stop).sum()) > max_samples:
            truncated = bool((~stop).any())
            stop[:] = True
            log.warning("certify: %d samples reached, the rest stays unproven", max_samples)
        for kind, status in ((0, NEAR), (1, BOUNDARY)):
            final_iv(iv, stop & (iv["kind"] == kind), status)
        iv = {k: v[~stop] for k, v in iv.items()}
        m = len(iv["piece"])
        if m == 0:
            break
        rounds += 1
        tm = 0.5 * (iv["ta"] + iv["tb"])
        qm = path.at(tm, iv["piece"])
        which = np.where((iv["kind"] == 1)[:, None], all_groups[None, :], iv["mask"])
        cm, pm, mm = _group_eval(mb, qm, which)
        cmin = cm.min(axis=1)
        arg = cm.argmin(axis=1)
        cm = cm - safety
        collm = cmin - safety <= 0.0
        store.add(iv["piece"], tm, cmin, pm[np.arange(m), arg], collm, mm)
        n_samples += m
        if stop_at_collision:
            dead[iv["piece"][collm]] = True
        child_mask = np.where((iv["kind"] == 1)[:, None], all_groups[None, :], iv["mask"])
        left = {
            "piece": iv["piece"], "ta": iv["ta"], "tb": tm, "qa": iv["qa"], "qb": qm,
            "ca": iv["ca"], "cb": cm, "mask": child_mask,
        }  # fmt: skip
        right = {
            "piece": iv["piece"], "ta": tm, "tb": iv["tb"], "qa": qm, "qb": iv["qb"],
            "ca": cm, "cb": iv["cb"], "mask": child_mask,
        }  # fmt: skip
        kids = {k: np.concatenate([left[k], right[k]]) for k in left}
        ca_coll = (kids["ca"] <= 0.0).any(axis=1)
        cb_coll = (kids["cb"] <= 0.0).any(axis=1)
        inside = ca_coll & cb_coll
        final_iv(kids, inside, COLLIDING)
        kids["kind"] = np.where(ca_coll | cb_coll, 1, 0).astype(np.int8)
        kids = {k: v[~inside] for k, v in kids.items()}
        iv = _test(kids, W, lower, safety, final)
        if progress is not None:
            progress(min(1.0, rounds / 20), f"round {rounds}: {len(iv['piece'])} open")
    if len(iv["piece"]):  # max_rounds reached
        truncated = True
        for kind, status in ((0, NEAR), (1, BOUNDARY)):
            final_iv(iv, iv["kind"] == kind, status)
    sp, st, sc, spair, scoll, smask = store.arrays()
    if finals:
        fp, fa, fb, fs = (np.concatenate(col) for col in zip(*finals))
    else:
        fp, fa, fb, fs = (np.zeros(0, dtype=np.int64), np.zeros(0), np.zeros(0),
                          np.zeros(0, dtype=np.int8))  # fmt: skip
    order = _order(fp, fa)
    return Certificate(
        piece=sp, t=st, clearance=sc, pair=spair, collide=scoll, mask=smask,
        iv_piece=fp[order], iv_t=np.column_stack([fa[order], fb[order]]), iv_status=fs[order],
        lower_bound=lower, dead=dead, rounds=rounds, seconds=time.perf_counter() - t_start,
        margin=margin, floor=floor, safety=safety, truncated=truncated,
    )  # fmt: skip


def _unproven_bound(iv: dict, w_all: np.ndarray) -> np.ndarray:
    """Lower bound of the (safety-reduced) clearance on unproven intervals: with ĉ the
    smallest evaluated clearance at an end (exact at a colliding end, and a bound for the
    groups still failing at a free end; the others are bounded where they were proven),
    (ĉ_a + ĉ_b − w·V)/2 if both ends are alike, else ĉ_colliding − w·V."""
    ca, cb = iv["ca"].min(axis=1), iv["cb"].min(axis=1)
    d = np.abs(iv["qb"] - iv["qa"]) @ w_all
    two = 0.5 * (ca + cb - d)
    one = np.where(ca <= 0, ca, cb) - d
    return np.where((ca <= 0) == (cb <= 0), two, one)


def _test(iv: dict, W: np.ndarray, lower: np.ndarray, safety: float, final) -> dict:
    """Per-group proof test of free intervals (kind 0): groups passing leave the mask
    (their lower bound is recorded); intervals with an empty mask are PROVEN. Returns the
    intervals still open."""
    if len(iv["piece"]) == 0:
        return iv
    dg = np.abs(iv["qb"] - iv["qa"]) @ W.T
    with np.errstate(invalid="ignore"):
        s = iv["ca"] + iv["cb"]
        ok = (s > dg + _EPS) & (iv["ca"] > 0) & (iv["cb"] > 0)
    free = iv["kind"] == 0
    now = ok & iv["mask"] & free[:, None]
    if now.any():
        lb = np.where(now, 0.5 * (s - dg), np.inf).min(axis=1) + safety
        rows = np.flatnonzero(now.any(axis=1))
        _min_into(lower, iv["piece"][rows], lb[rows])
    mask = iv["mask"] & ~now
    done = free & ~mask.any(axis=1)
    final(iv["piece"][done], iv["ta"][done], iv["tb"][done], PROVEN)
    iv = dict(iv, mask=mask)
    return {k: v[~done] for k, v in iv.items()}


# ---------------------------------------------------------------------------------------
# trajectory report


@dataclass(frozen=True)
class CollisionEvent:
    """A stretch of the motion that collides (times [s], clearances [m]).

    The motion is proven free up to ``free_until`` and collides at ``first`` (a sample):
    contact begins in (free_until, first]; likewise it collides at ``last`` and is proven
    free again from ``free_from`` (None: it collides until the end)."""

    free_until: float | None
    first: float
    last: float
    free_from: float | None
    pairs: tuple[str, ...]  # colliding pairs at ``first``
    all_pairs: tuple[str, ...]  # colliding pairs at any sample of the event
    min_clearance: float


@dataclass(frozen=True)
class NearContact:
    """An interval [t0, t1] [s] where refinement reached the floor without proof: the
    clearance there is within the floor of zero (sampled: ``min_clearance`` [m])."""

    t0: float
    t1: float
    min_clearance: float
    pair: str


@dataclass(frozen=True)
class LimitInterval:
    """Tripod limits broken on [t0, t1] [s] (ends located by bisection between samples)."""

    t0: float
    t1: float
    limits: tuple[str, ...]  # FLAG_NAMES of every limit broken in the interval
    detail: tuple[str, ...]  # LimitReport.explain at the first bad sample


@dataclass(frozen=True, eq=False)
class TrajectoryReport:
    """Everything ``multirobot trajectory check`` says about a trajectory (SI)."""

    trajectory: Trajectory
    certificate: Certificate
    collisions: tuple[CollisionEvent, ...]
    near_contacts: tuple[NearContact, ...]
    min_clearance: float
    min_time: float
    min_pair: str
    lower_bound: float  # certified lower bound of the clearance over the whole motion [m]
    limit_violations: tuple[LimitInterval, ...]
    seconds: float

    @property
    def first_collision(self) -> CollisionEvent | None:
        return self.collisions[0] if self.collisions else None

    @property
    def proven_free(self) -> bool:
        """Every interval between samples proven free (no collision, no near-contact)."""
        return bool((self.certificate.iv_status == PROVEN).all())

    @property
    def n_samples(self) -> int:
        return len(self.certificate.t)

    def to_dict(self) -> dict:
        """JSON-ready summary, units at the edge (s, mm)."""
        mm = 1e3
        tr, cert = self.trajectory, self.certificate

        def event(e: CollisionEvent) -> dict:
            return {
                "free_until_s": e.free_until, "first_s": e.first, "last_s": e.last,
                "free_from_s": e.free_from, "pairs": list(e.pairs),
                "all_pairs": list(e.all_pairs), "min_clearance_mm": e.min_clearance * mm,
            }  # fmt: skip

        fc = self.first_collision
        return {
            "trajectory": tr.name,
            "duration_s": tr.duration,
            "waypoints": len(tr.times),
            "interpolation": tr.interpolation,
            "collides": bool(self.collisions),
            "first_collision": event(fc) if fc else None,
            "collisions": [event(e) for e in self.collisions],
            "min_clearance_mm": self.min_clearance * mm,
            "min_clearance_t_s": self.min_time,
            "min_pair": self.min_pair,
            "proof": "complete" if self.proven_free else "incomplete",
            "refinement_truncated": cert.truncated,
            "certified_min_clearance_mm": self.lower_bound * mm,
            "near_contacts": [
                {"t_s": [n.t0, n.t1], "min_clearance_mm": n.min_clearance * mm, "pair": n.pair}
                for n in self.near_contacts
            ],
            "tripod_limits_ok": not self.limit_violations,
            "limit_violations": [
                {"t_s": [v.t0, v.t1], "limits": list(v.limits), "detail": list(v.detail)}
                for v in self.limit_violations
            ],
            "samples": self.n_samples,
            "rounds": cert.rounds,
            "margin_mm": cert.margin * mm,
            "floor_mm": cert.floor * mm,
            "safety_mm": cert.safety * mm,
            "seconds": self.seconds,
        }


def check_trajectory(
    scene: Scene,
    traj: Trajectory,
    *,
    bounds: MotionBounds | None = None,
    margin: float = 5e-3,
    floor: float = 1e-5,
    safety: float = 0.0,
    time_tol: float = 1e-6,
    limit_step: float = 5e-4,
    progress: Callable[[float, str], None] | None = None,
) -> TrajectoryReport:
    """Certified interference check of a trajectory (see :func:`certify`; a clearance
    ≤ ``safety`` [m] counts as a collision) and its tripod limits (legs, det J sign, joint
    angles) at the samples, wherever the tripod has moved by ``limit_step`` [m] since the
    last evaluation, each broken-limit interval's ends located by bisection to
    ``time_tol`` [s]."""
    from .limits import FLAG_NAMES, tripod_limits

    t0 = time.perf_counter()
    # the Lipschitz bounds hold over the scene's ranges (the interpolants stay within the
    # waypoints' values): a trajectory built in Python is checked like a file
    labels = Labels("waypoint {}", range(len(traj.times)))
    validate_waypoints(scene, traj.times, traj.q, labels, traj.columns)
    mb = bounds or motion_bounds(CellModel.from_scene(scene))
    cert = certify(mb, traj, 1, margin=margin, floor=floor, safety=safety, progress=progress)
    names = mb.model.pair_names()
    t = cert.t
    status = cert.iv_status
    bad = status != PROVEN
    collisions: list[CollisionEvent] = []
    near: list[NearContact] = []
    if bad.any():
        edges = np.diff(np.concatenate([[0], bad.astype(np.int8), [0]]))
        starts, stops = np.flatnonzero(edges == 1), np.flatnonzero(edges == -1) - 1
        for s0, s1 in zip(starts, stops):
            lo, hi = cert.iv_t[s0, 0], cert.iv_t[s1, 1]
            inside = np.arange(np.searchsorted(t, lo, "left"), np.searchsorted(t, hi, "right"))
            hits = inside[cert.collide[inside]]
            k = inside[np.argmin(cert.clearance[inside])]
            if hits.size:
                every = np.bitwise_or.reduce(cert.mask[hits], axis=0)
                collisions.append(
                    CollisionEvent(
                        free_until=None if s0 == 0 and cert.collide[0] else float(lo),
                        first=float(t[hits[0]]),
                        last=float(t[hits[-1]]),
                        free_from=None if s1 == len(status) - 1 and cert.collide[-1] else float(hi),
                        # within the safety distance but not touching: the closest pair
                        pairs=tuple(names[p] for p in cert.pairs_at(int(hits[0])))
                        or (names[cert.pair[hits[0]]],),
                        all_pairs=tuple(names[p] for p in mask_bits(every))
                        or (names[cert.pair[hits[0]]],),
                        min_clearance=float(cert.clearance[k]),
                    )
                )
            else:
                near.append(NearContact(float(lo), float(hi), float(cert.clearance[k]),
                                        names[cert.pair[k]]))  # fmt: skip
    i_min = int(np.argmin(cert.clearance))
    limits = _limit_intervals(scene, traj, t, time_tol, limit_step, tripod_limits, FLAG_NAMES)
    return TrajectoryReport(
        trajectory=traj,
        certificate=cert,
        collisions=tuple(collisions),
        near_contacts=tuple(near),
        min_clearance=float(cert.clearance[i_min]),
        min_time=float(t[i_min]),
        min_pair=names[cert.pair[i_min]],
        lower_bound=float(cert.lower_bound[0]),
        limit_violations=tuple(limits),
        seconds=time.perf_counter() - t0,
    )


def _limit_intervals(
    scene, traj, t, time_tol, limit_step, tripod_limits, flag_names
) -> list[LimitInterval]:
    """Runs of samples breaking a tripod limit, their ends bisected between samples.

    The limits depend on (z, ψ, θ) only; they are evaluated at the samples where the
    tripod links have moved by ``limit_step`` [m] (point-motion bound) since the last
    evaluated one (so a leg length is known to within about that between evaluations)."""
    tp = scene.tripod
    q = traj.at(t)[:, :3]
    cum = np.concatenate([[0.0], np.cumsum(np.abs(np.diff(q, axis=0)) @ point_speed_bounds(tp))])
    bucket = np.floor(cum / limit_step)
    keep = np.ones(len(t), dtype=bool)
    keep[1:] = bucket[1:] != bucket[:-1]
    keep[-1] = True
    t, q = t[keep], q[keep]
    with threads_for(len(t)):
        rep = tripod_limits(tp, q)
    bad = ~rep.ok
    if not bad.any():
        return []
    edges = np.diff(np.concatenate([[0], bad.astype(np.int8), [0]]))
    starts, stops = np.flatnonzero(edges == 1), np.flatnonzero(edges == -1) - 1
    # bisect each ok|bad transition: (lo ok, hi bad) for entries, (lo bad, hi ok) for exits
    enter = starts[starts > 0]
    leave = stops[stops < len(t) - 1]
    lo = np.concatenate([t[enter - 1], t[leave]])
    hi = np.concatenate([t[enter], t[leave + 1]])
    bad_hi = np.concatenate([np.ones(len(enter), bool), np.zeros(len(leave), bool)])
    while len(lo) and (hi - lo).max() > time_tol:
        mid = 0.5 * (lo + hi)
        with threads_for(len(mid)):
            mbad = ~tripod_limits(tp, traj.at(mid)).ok
        go_lo = mbad == bad_hi  # the transition lies in [lo, mid]
        hi = np.where(go_lo, mid, hi)
        lo = np.where(go_lo, lo, mid)
    t_in = dict(zip(enter.tolist(), hi[: len(enter)].tolist()))
    t_out = dict(zip(leave.tolist(), lo[len(enter) :].tolist()))
    out = []
    for s0, s1 in zip(starts, stops):
        flags = int(np.bitwise_or.reduce(rep.flags[s0 : s1 + 1]))
        out.append(
            LimitInterval(
                t0=float(t_in.get(int(s0), t[s0])),
                t1=float(t_out.get(int(s1), t[s1])),
                limits=tuple(n for k, n in enumerate(flag_names) if flags >> k & 1),
                detail=tuple(rep.explain(int(s0), tp)),
            )
        )
    return out
