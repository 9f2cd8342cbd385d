"""Timed trajectories of the whole cell: the type, its interpolation and its files.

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

The certified check: :func:`kinematics.trajectory_check.check_trajectory` (report),
:mod:`kinematics.certificate` (the proof between samples), :mod:`kinematics.motion_bounds`
(the Lipschitz bounds it uses).
"""

from __future__ import annotations

import csv
import io
import sys
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path

import numba
import numpy as np
from numba import njit, prange

from .config import _POSE_KEYS
from .params import N_Q, Q_FIELDS, RANGE_TOL, ConfigError, Configuration, Scene

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib


SCHEMA_VERSION = 1
INTERPOLATIONS = ("linear", "pchip")
TIME_KEY = "t_s"
#: file column -> (index into Q_FIELDS, SI per file unit, unit)
COLUMNS = {
    key: (Q_FIELDS.index(fld), unit, "mm" if key.endswith("_mm") else "deg")
    for key, (fld, unit) in _POSE_KEYS.items()
}
COLUMN_OF_FIELD = {Q_FIELDS[i]: key for key, (i, _, _) in COLUMNS.items()}
_TOL = RANGE_TOL  # SI slack on range checks (values written in mm / deg round-trip)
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
        q: (K, 10) configurations at the waypoints, :data:`Q_FIELDS` order [m, rad]; for
            any cell (:mod:`kinematics.cell_trajectory`) (K, dof), the cell's joint order.
        interpolation: "linear" or "pchip".
        name: label (file stem by default).
        columns: the fields (a cell's joint names) the file gave per waypoint (the others
            are constant).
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
        if t.ndim != 1 or t.size < 2 or q.ndim != 2 or q.shape[0] != t.size or q.shape[1] < 1:
            raise ConfigError(
                f"trajectory: need K ≥ 2 times and (K, {N_Q}) configurations (a cell's: (K, dof))"
            )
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
        out = np.empty((t.size, self.q.shape[1]))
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


def _ranges(scene: Scene) -> tuple[tuple[float, float, str], ...]:
    """Allowed (lo, hi, scene key) per Q field, SI (:meth:`Scene.pose_ranges`)."""
    return scene.pose_ranges()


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


def validate_waypoints(
    scene: Scene, times, q, labels, given: tuple[str, ...], *, range_check: bool = True
) -> None:
    """Raise ConfigError naming the first bad waypoint (its label) and field: NaN, a time
    not strictly increasing, a value out of the scene's range (with unit and range; not
    checked with ``range_check=False``, to read a file beyond them — but
    :func:`kinematics.trajectory_check.check_trajectory` always checks: its motion bounds
    hold within the ranges only)."""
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
    if not range_check:
        return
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
            f"[{rng[j][0] / unit:g}, {rng[j][1] / unit:g}] {name} ({rng[j][2]}; the "
            "certified check's motion bounds hold within the scene's ranges: widen them in "
            "a scene file to study a motion beyond them)"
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


def trajectory_from_dict(
    data: dict, scene: Scene, *, source: str = "<dict>", range_check: bool = True
) -> Trajectory:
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
    validate_waypoints(scene, times, q, labels, given, range_check=range_check)
    return Trajectory(times, q, interp, str(name), given)


def csv_lines(text: str) -> tuple[dict[str, str], list[str], list[int]]:
    """A trajectory CSV's options (``# interpolation = ...``, ``# base_pose = ...``,
    ``# name = ...``, ``# schema_version = ...``), its data lines (header first) and their
    line numbers; blank lines and other ``#`` lines are skipped."""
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
    return meta, lines, numbers


def trajectory_from_csv(
    text: str, scene: Scene, *, source: str = "<csv>", range_check: bool = True
) -> Trajectory:
    """Validated trajectory from CSV text: a header (``t_s`` and pose keys), one row per
    waypoint; ``#`` lines are comments, ``# interpolation = pchip``, ``# base_pose = NAME``
    and ``# name = ...`` set options."""
    meta, lines, numbers = csv_lines(text)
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
    table = csv_table(body, labels, header)
    times = table[:, header.index(TIME_KEY)]
    q = np.tile(base, (len(body), 1))
    for c_i, c in enumerate(header):
        if c != TIME_KEY:
            j, unit, _ = COLUMNS[c]
            q[:, j] = table[:, c_i] * unit
    given = tuple(Q_FIELDS[COLUMNS[c][0]] for c in header if c != TIME_KEY)
    validate_waypoints(scene, times, q, labels, given, range_check=range_check)
    return Trajectory(times, q, interp, meta.get("name", Path(source).stem), given)


def csv_table(body: list[str], labels: Labels, header: list[str]) -> np.ndarray:
    """The waypoint rows (n, len(header)) of a trajectory CSV: one fast parse, and where it
    fails the row-by-row one that names the line and column of the first bad field."""
    try:
        with np.errstate(all="ignore"):
            table = np.loadtxt(io.StringIO("\n".join(body)), delimiter=",", ndmin=2)
        if table.shape[1] != len(header):
            raise ValueError
    except ValueError:
        table = _csv_rows_slowly(body, labels, header)
    return table


def read_trajectory_file(path: Path) -> str | dict:
    """A trajectory file's CSV text (.csv) or parsed TOML table (.toml); ConfigError when
    missing, unreadable, of another suffix or not valid TOML."""
    try:
        text = path.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise ConfigError(f"trajectory file not found: {path}") from None
    except OSError as exc:
        raise ConfigError(f"trajectory file {path}: {exc}") from None
    if path.suffix.lower() == ".csv":
        return text
    if path.suffix.lower() != ".toml":
        raise ConfigError(f"{path}: unknown trajectory format (expected .toml or .csv)")
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError(f"{path}: not valid TOML: {exc}") from exc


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


def load_trajectory(path: str | Path, scene: Scene, *, range_check: bool = True) -> Trajectory:
    """Read and validate a trajectory file (.toml or .csv) against ``scene``'s ranges
    (:meth:`Scene.pose_ranges`; ``range_check=False`` skips them, not the other checks)."""
    path = Path(path)
    data = read_trajectory_file(path)
    if isinstance(data, str):
        return trajectory_from_csv(data, scene, source=str(path), range_check=range_check)
    return trajectory_from_dict(data, scene, source=str(path), range_check=range_check)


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
