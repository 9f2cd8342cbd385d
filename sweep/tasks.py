"""What one task computes: a batch of design points of a sweep, and the coverings they share.

Outputs per design point (columns of :func:`result_columns`; units in the names):

* ``<layer>.certain_m3`` / ``.possible_m3`` (``_m2`` for the planar serial layers): the
  layer's inner and inner ∪ boundary voxel counts times δ³ (δ²), :mod:`coverings.layers`;
* ``placement.<set>.distance_mm`` / ``.verdict`` / ``.pose``: the smallest distance Δ
  between the technological areas over the set's poses, its verdict (eq. 56,
  :meth:`coverings.placement.PlacementChecker.map`) and the pose that gave it; Δ beyond
  the checker's indexed margin (300 mm) is recorded as +inf (verdict ``safe``);
* ``shared_reach.certain_voxels`` / ``.possible_voxels`` (and ``_m3`` = count·δ³): voxels
  both robots can reach — the tripod workspace in frame 0 (at the pose's φ, or swept over
  every φ) ∩ the serial arm's workspace placed by the point's (x_s, y_s, λ) (re-voxelised
  sub-cell points, :meth:`coverings.voxels.VoxelSet.transformed`); certain = inner ∩ inner,
  possible = possible ∩ possible. The arm's workspace is planar, so this is a one- or
  two-voxel-thick sheet: count·δ³ is its area times about δ. With a reach zone, only voxels
  whose centres lie in the zone count;
* ``footprint_m2``: area of the xy bounding rectangle of both technological areas (frame 0);
* ``trajectory.<label>.collides`` / ``.proven_free`` / ``.min_clearance_mm`` /
  ``.limits_ok``: :func:`kinematics.trajectory_check.check_trajectory`, the trajectory's
  constant placement columns set to the point's placement;
* ``error``: why the point could not be computed (invalid parameters, a robot mounted
  inside another); its outputs are then empty and the sweep goes on.

Coverings are the expensive, shareable part: the tripod's layers depend on the scene's
``tripod`` and ``covering`` tables only, the arm's on ``serial`` and ``covering``
(:data:`coverings.store.LAYERS`). :func:`resource_keys` names them; the run loop builds each
one used by several points once and hands it to the tasks. What is derived from them
cheaply but is large (the distance transform of a placement checker, 66 MB on the paper's
scene) is built in each worker process and kept there (:func:`_memo`).
"""

from __future__ import annotations

import hashlib
import json
import logging
import math
import sys
import threading
import time
import traceback
from collections import OrderedDict
from collections.abc import Callable
from dataclasses import asdict
from typing import Any

import numpy as np

from kinematics.params import MM, ConfigError, Scene

from .design import Point
from .spec import CURRENT, SweepSpec, scene_at

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib

log = logging.getLogger(__name__)

PLACEMENT_KEYS = ("placement.x_mm", "placement.y_mm", "placement.lambda_deg")
VERDICT_ORDER = {"intersect": 0, "possible": 1, "safe": 2}


# ------------------------------------------------------------------------------ columns


def result_columns(spec: SweepSpec) -> list[tuple[str, str]]:
    """(name, type) of every result column: type 'str' | 'int' | 'float' | 'bool'."""
    cols = [("key", "str"), ("index", "int")]
    cols += [(k, "float") for k in spec.keys]
    cols.append(("error", "str"))
    o = spec.outputs
    for v in o.volumes:
        u = "m2" if v.startswith("serial") else "m3"
        cols += [(f"{v}.certain_{u}", "float"), (f"{v}.possible_{u}", "float")]
    if o.placement is not None:
        for name, _ in o.placement.sets:
            cols += [
                (f"placement.{name}.distance_mm", "float"),
                (f"placement.{name}.verdict", "str"),
                (f"placement.{name}.pose", "str"),
            ]
        cols.append(("footprint_m2", "float"))
    if o.shared_reach != "none":
        cols += [
            (f"shared_reach.{w}_{u}", t)
            for w in ("certain", "possible")
            for u, t in (("voxels", "int"), ("m3", "float"))
        ]
    for tr in o.trajectories:
        p = f"trajectory.{tr.label}"
        cols += [
            (f"{p}.collides", "bool"),
            (f"{p}.proven_free", "bool"),
            (f"{p}.min_clearance_mm", "float"),
            (f"{p}.limits_ok", "bool"),
        ]
    cols.append(("seconds", "float"))
    return cols


#: Columns that differ between two runs of the same sweep (timing): never compared.
VOLATILE = ("seconds",)


# ------------------------------------------------------------------------------ coverings


def layer_needs(spec: SweepSpec) -> tuple[tuple[str, ...], tuple[str, ...]]:
    """(tripod layer names, serial layer names) the outputs need."""
    o = spec.outputs
    tri = {v for v in o.volumes if v.startswith("tripod")}
    ser = {v for v in o.volumes if v.startswith("serial")}
    if o.placement is not None:
        tri.add("tripod_area_swept" if o.placement.tripod_area == "swept" else "tripod_area")
        ser.add("serial_area")
    if o.shared_reach != "none":
        tri.add("tripod_workspace_swept" if o.shared_reach == "swept" else "tripod_workspace")
        ser.add("serial_workspace")
    return tuple(sorted(tri)), tuple(sorted(ser))


def layer_tables(names: tuple[str, ...]) -> tuple[str, ...]:
    """The scene tables (groups) the named layers depend on, in the order
    :data:`coverings.store.LAYERS` gives them (the one place that says so)."""
    from coverings.store import LAYERS

    out: list[str] = []
    for n in names:
        out += [t for t in LAYERS[n][1] if t not in out]
    return tuple(out)


def resource_keys(spec: SweepSpec, scene: Scene) -> dict[str, str]:
    """{"tripod" | "serial": key} of the coverings a point needs: the key is the hash of the
    scene parameters those layers depend on (:func:`layer_tables`) plus the layer names."""
    out = {}
    for kind, names in zip(("tripod", "serial"), layer_needs(spec)):
        if names:
            h = scene.geometry_hash(*layer_tables(names))
            out[kind] = f"{kind}-{h}-{'+'.join(names)}"
    return out


def load_layers_if_current(scene: Scene, names: tuple[str, ...]) -> dict | None:
    """The scene's layer files (assets/coverings/<scene>/) if every named one is current."""
    from coverings.store import CoveringFileError, layer_path, load_layer

    layers = {}
    for name in names:
        try:
            layers[name] = load_layer(layer_path(scene, name), scene, name=name)
        except CoveringFileError:
            return None
    return layers


def build_layers(scene: Scene, names: tuple[str, ...]) -> dict:
    """{name: Layer}: from the scene's current layer files, else computed."""
    layers = load_layers_if_current(scene, names)
    if layers is not None:
        return layers
    from coverings.layers import compute_layers

    t0 = time.perf_counter()
    layers = compute_layers(scene, list(names))
    log.info("computed %s in %.1f s", "+".join(names), time.perf_counter() - t0)
    return layers


_MEMO: OrderedDict[str, Any] = OrderedDict()
_MEMO_LOCK = threading.Lock()
_MEMO_SIZE = 8


def _memo(key: str, build: Callable[[], Any]) -> Any:
    """Per-process cache of derived objects (placement checkers, moved workspaces)."""
    with _MEMO_LOCK:
        if key in _MEMO:
            _MEMO.move_to_end(key)
            return _MEMO[key]
    value = build()
    with _MEMO_LOCK:
        _MEMO[key] = value
        while len(_MEMO) > _MEMO_SIZE:
            _MEMO.popitem(last=False)
    return value


def _fkey(x: float) -> str:
    return float(x).hex()


# ------------------------------------------------------------------------------ one point


def mounting_error(scene: Scene) -> str | None:
    """Why the serial arm cannot be mounted where the scene puts it, or None: its base
    joint A' = (x_s, y_s, base_height) must not lie inside the turntable plate (at the
    pose's tilt φ)."""
    from kinematics.tripod import frame1_transform

    c, tp = scene.pose, scene.tripod
    a0 = np.array([c.x_s, c.y_s, scene.serial.base_height])
    rot, t = frame1_transform(c.phi, tp.base_offset_x, tp.base_offset_y)
    a1 = rot.T @ (a0 - t)
    lo, hi = scene.turntable.box_frame1()
    if all(lo[k] < a1[k] < hi[k] for k in range(3)):
        return (
            f"serial base A' = ({a0[0] / MM:g}, {a0[1] / MM:g}, {a0[2] / MM:g}) mm lies inside "
            f"the turntable plate at φ = {math.degrees(c.phi):g} deg; mount it outside"
        )
    return None


def _pose_named(scene: Scene, name: str):
    return scene.pose if name == CURRENT else scene.pose_named(name)


class _Evaluator:
    """The outputs of design points whose coverings are given (or built on demand)."""

    def __init__(self, spec: SweepSpec, shared: dict[str, dict]):
        self.spec = spec
        self.shared = shared
        self.tri_names, self.ser_names = layer_needs(spec)
        self.build_seconds = 0.0

    def layers(self, kind: str, key: str, scene: Scene) -> dict:
        if key in self.shared:
            return self.shared[key]
        names = self.tri_names if kind == "tripod" else self.ser_names
        t0 = time.perf_counter()
        out = _memo(key, lambda: build_layers(scene, names))
        self.build_seconds += time.perf_counter() - t0
        return out

    def derived(self, key: str, build: Callable[[], Any]) -> Any:
        t0 = time.perf_counter()
        out = _memo(key, build)
        self.build_seconds += time.perf_counter() - t0
        return out

    def checker(self, scene: Scene, keys: dict, tri: dict, ser: dict, phi: float):
        from coverings.placement import PlacementChecker, placement_areas

        pl = self.spec.outputs.placement
        assert pl is not None
        swept = pl.tripod_area == "swept"
        key = (
            f"checker|{keys['tripod']}|{keys['serial']}|"
            f"{'swept' if swept else _fkey(phi)}|{pl.voxels}|{pl.diagonal}"
        )

        def build():
            layers = {**tri, **ser}
            t_area, s_area = placement_areas(scene, layers, swept=swept, phi=phi, which=pl.voxels)
            return PlacementChecker(scene, t_area, s_area, diagonal=pl.diagonal)

        return self.derived(key, build)

    def reach_sets(self, scene: Scene, keys: dict, tri: dict):
        """(certain, possible) tripod workspace in frame 0."""
        from kinematics.tripod import frame1_transform

        mode = self.spec.outputs.shared_reach
        if mode == "swept":
            lay = tri["tripod_workspace_swept"]
            return lay.inner, lay.possible
        phi = scene.pose.phi
        tp = scene.tripod

        def build():
            lay = tri["tripod_workspace"]
            rot, t = frame1_transform(phi, tp.base_offset_x, tp.base_offset_y)
            return (
                lay.inner.transformed(rot, t, frame="frame0"),
                lay.possible.transformed(rot, t, frame="frame0"),
            )

        return self.derived(f"reach|{keys['tripod']}|{_fkey(phi)}", build)

    def motion_bounds(self, scene: Scene):
        from kinematics.model import CellModel
        from kinematics.motion_bounds import motion_bounds

        payload = {
            "t": asdict(scene.tripod),
            "s": asdict(scene.serial),
            "tt": asdict(scene.turntable),
            "o": [asdict(b) for b in scene.obstacles],
        }
        key = hashlib.sha256(json.dumps(payload, sort_keys=True, default=float).encode())
        return self.derived(
            f"bounds|{key.hexdigest()[:16]}", lambda: motion_bounds(CellModel.from_scene(scene))
        )

    def evaluate(self, point: Point) -> dict:
        t0 = time.perf_counter()
        b0 = self.build_seconds
        row: dict[str, Any] = {"key": point.key, "index": point.index, **point.params}
        row["error"] = None
        try:
            scene = scene_at(self.spec, point.params)
            err = mounting_error(scene)
            if err is not None:
                raise ConfigError(err)
            self._outputs(scene, row)
        except ConfigError as exc:
            row["error"] = str(exc)
        except Exception as exc:  # noqa: BLE001 - a point's failure must not stop the sweep
            log.warning("design point %s failed:\n%s", point.key, traceback.format_exc())
            row["error"] = f"{type(exc).__name__}: {exc}"
        # the time of the point itself, without building shared objects
        row["seconds"] = time.perf_counter() - t0 - (self.build_seconds - b0)
        return row

    def _outputs(self, scene: Scene, row: dict) -> None:
        from coverings.placement import verdict_of

        o = self.spec.outputs
        keys = resource_keys(self.spec, scene)
        tri = self.layers("tripod", keys["tripod"], scene) if "tripod" in keys else {}
        ser = self.layers("serial", keys["serial"], scene) if "serial" in keys else {}
        d = scene.covering.delta
        for v in o.volumes:
            lay = tri.get(v) or ser[v]
            u, scale = ("m2", d**2) if v.startswith("serial") else ("m3", d**3)
            row[f"{v}.certain_{u}"] = lay.inner.count * scale
            row[f"{v}.possible_{u}"] = lay.possible.count * scale
        c = scene.pose
        if o.placement is not None:
            for name, poses in o.placement.sets:
                best: tuple[float, str, str] | None = None
                for pn in poses:
                    cfg = _pose_named(scene, pn)
                    ch = self.checker(scene, keys, tri, ser, cfg.phi)
                    dist = float(ch.map([cfg.x_s], [cfg.y_s], [cfg.lam])[0, 0, 0])
                    if best is None or dist < best[0]:
                        best = (dist, verdict_of(dist, ch.threshold), pn)
                assert best is not None
                row[f"placement.{name}.distance_mm"] = best[0] / MM
                row[f"placement.{name}.verdict"] = best[1]
                row[f"placement.{name}.pose"] = best[2]
            ch = self.checker(scene, keys, tri, ser, c.phi)
            lo_t, hi_t = ch.index.voxels.bounds()
            lo_s, hi_s = ch.serial_voxels(c.x_s, c.y_s, c.lam).bounds()
            lo, hi = np.minimum(lo_t, lo_s), np.maximum(hi_t, hi_s)
            row["footprint_m2"] = float((hi[0] - lo[0]) * (hi[1] - lo[1]))
        if o.shared_reach != "none":
            from kinematics.serial import serial_frame_pose

            t_in, t_poss = self.reach_sets(scene, keys, tri)
            lay = ser["serial_workspace"]
            rot, t = serial_frame_pose(scene.serial, c.x_s, c.y_s, c.lam)
            s_in = lay.inner.transformed(rot, t, frame="frame0")
            s_poss = lay.possible.transformed(rot, t, frame="frame0")
            for w, a, b in (("certain", t_in, s_in), ("possible", t_poss, s_poss)):
                n = _count_in_zone(a & b, o.reach_zone)
                row[f"shared_reach.{w}_voxels"] = n
                row[f"shared_reach.{w}_m3"] = n * d**3
        if o.trajectories:
            from kinematics.trajectory_check import check_trajectory

            mb = self.motion_bounds(scene)
            for tr in o.trajectories:
                traj = placed_trajectory(tr.text, tr.source, scene)
                rep = check_trajectory(scene, traj, bounds=mb)
                p = f"trajectory.{tr.label}"
                row[f"{p}.collides"] = bool(rep.collisions)
                row[f"{p}.proven_free"] = bool(rep.proven_free)
                row[f"{p}.min_clearance_mm"] = rep.min_clearance / MM
                row[f"{p}.limits_ok"] = not rep.limit_violations


def _count_in_zone(vox, zone) -> int:
    if zone is None or vox.count == 0:
        return int(vox.count)
    p = vox.to_points()
    lo, hi = np.asarray(zone[:3]), np.asarray(zone[3:])
    return int(((p >= lo) & (p <= hi)).all(axis=1).sum())


def placed_trajectory(text: str, source: str, scene: Scene):
    """The trajectory file for ``scene``, its constant placement columns (x_s, y_s, λ not
    given per waypoint) set to the scene's placement, so that a placement sweep checks the
    same motion at every placement."""
    from kinematics.trajectory import Trajectory, trajectory_from_csv, trajectory_from_dict

    if source.lower().endswith(".csv"):
        traj = trajectory_from_csv(text, scene, source=source)
    else:
        traj = trajectory_from_dict(tomllib.loads(text), scene, source=source)
    q = traj.q.copy()
    c = scene.pose
    for col, j, v in (("x_s", 7, c.x_s), ("y_s", 8, c.y_s), ("lam", 9, c.lam)):
        if col not in traj.columns:
            q[:, j] = v
    return Trajectory(traj.times, q, traj.interpolation, traj.name, traj.columns)


# ------------------------------------------------------------------------------ one task


def run_batch(
    spec: SweepSpec, points: list[Point], shared: dict[str, dict], numba_threads: int | None = 1
) -> dict[str, Any]:
    """One task: {"rows": the result rows of ``points`` (in order), "seconds": the task's
    time in the worker, "cpu_seconds": its CPU time (this thread's with one Numba thread, else
    the process's: Numba's threads count), "build_seconds": of the
    time, building coverings and checkers}.
    ``shared`` maps resource keys (:func:`resource_keys`) to coverings built once for the
    whole sweep; others are built here. ``numba_threads``: threads of Numba's parallel
    kernels in this task (1 under a cluster of one single-threaded worker per core; None:
    leave as is)."""
    clock = time.thread_time if numba_threads == 1 else time.process_time
    t0, c0 = time.perf_counter(), clock()
    if numba_threads is not None:
        import numba

        top = numba.config.NUMBA_NUM_THREADS  # type: ignore[attr-defined]
        numba.set_num_threads(max(1, min(numba_threads, top)))
    ev = _Evaluator(spec, shared)
    rows = [ev.evaluate(p) for p in points]
    return {
        "rows": rows,
        "seconds": time.perf_counter() - t0,
        "cpu_seconds": clock() - c0,
        "build_seconds": ev.build_seconds,
    }


def plan_points(spec: SweepSpec, points: list[Point]) -> tuple[dict, dict[tuple, list[Point]]]:
    """(shared, groups): ``shared`` maps each covering key used by two or more points to
    (kind, a scene to build it from); ``groups`` maps the tuple of shared keys a point
    uses to its points (points whose covering parameters are invalid have no keys).

    A point's keys depend only on its parameters in the tables its layers depend on
    (:func:`layer_tables`; a schema-1 scene reads each group from its own table), so one
    scene is built per distinct value of those parameters, from them alone: a placement
    sweep builds one. A point whose other parameters are invalid is planned with the
    coverings of its group, and its task records the error. (The tasks compute each
    point's keys from its own scene and build any covering not handed to them, so a plan
    can cost time, never change a result.)"""
    tables = set(layer_tables(sum(layer_needs(spec), ())))
    relevant = [k for k in spec.keys if k.split(".", 1)[0] in tables]
    by_values: dict[tuple, dict[str, str]] = {}
    per_point: list[dict[str, str]] = []
    scenes: dict[str, tuple[str, Scene]] = {}
    uses: dict[str, int] = {}
    for p in points:
        sub = {k: p.params[k] for k in relevant if k in p.params}
        vk = tuple(sorted(sub.items()))
        keys = by_values.get(vk)
        if keys is None:
            try:
                scene = scene_at(spec, sub)
                keys = resource_keys(spec, scene)
            except ConfigError:
                keys = {}
            by_values[vk] = keys
            for kind, k in keys.items():
                scenes.setdefault(k, (kind, scene))
        per_point.append(keys)
        for k in keys.values():
            uses[k] = uses.get(k, 0) + 1
    shared = {k: scenes[k] for k, n in uses.items() if n >= 2}
    groups: dict[tuple, list[Point]] = {}
    for p, keys in zip(points, per_point):
        g = tuple(sorted(k for k in keys.values() if k in shared))
        groups.setdefault(g, []).append(p)
    return shared, groups
