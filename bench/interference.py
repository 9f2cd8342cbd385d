"""Link-interference throughput of ``check_batch`` against the paper's 10⁶ positions/s and
against coal (the maintained hpp-fcl), measured in the same run, plus an agreement check.

Shows:
  * positions/s of ``check_batch`` on the paper scene's full pair set (62 pairs), random
    configurations (z 0-700 mm, ψ/θ ±95°, φ 0-90°, serial joints in their limits,
    x_s/y_s ±600 mm, λ ±180°), with ``threads=1`` and with all cores;
  * the same pairs checked with coal: one ``coal.Capsule`` per link (local z axis,
    centred, its half length updated per configuration), the turntable and obstacles as
    ``coal.Box``, one ``coal.ComputeDistance`` functor per pair;
  * on ``--coal-n`` configurations, how often coal and we disagree on collide / no collide
    (outside a band of 1e-9 mm around zero clearance) and the largest clearance difference.

For the agreement run a pair is not sent to coal when a bounding-sphere test (centre
distance - half lengths - radii > 1 mm; for boxes, centre-to-box distance - half length -
radius > 1 mm) proves it cannot collide; that is sound, and the skipped pairs are counted.
Coal runs in worker processes (spawned, one per core). Nothing here asserts on time.

  * the data-driven capsule kernel (``kinematics.capsule_kernel.check_capsules``: any
    cell, as capsule lists) on the same cell and configurations as ``check_batch``, alone
    and with the link segments computed first, as ratios to ``check_batch``.

  * the any-cell kernel (``kinematics.cell_kernel`` behind ``Cell.check``: forward
    kinematics fused into the pair loop, every cell) on the paper cell side by side with
    ``check_batch`` on the same configurations (repeats interleaved), and on the shipped
    scenes tripod_ur5 and two_pandas (needs ``.[robots]``), 1 thread and all threads; their
    URDF chains run as ``UrdfChain.reduced_tables()`` (fixed joints merged, axes turned to z).

    python bench/interference.py [--n 2000000] [--coal-n 1000000] [--seed 0] [--quick]
    python bench/interference.py --cells-only [--cell-n 1000000]   # the any-cell rows only
"""

from __future__ import annotations

import argparse
import math
import multiprocessing as mp
import os
import time

import _offpath  # noqa: F401  (first: bench/ must not shadow the packages)
import numpy as np
from _host import cpu_model, load_average

PAPER_RATE = 1e6  # positions/s, paper Section 8
PREFILTER_MARGIN = 1e-3  # m: a pair is skipped when its sphere bound exceeds this
BAND = 1e-12  # m (= 1e-9 mm): verdicts this close to touching are not counted
CHUNK = 10_000  # configurations per worker task
#: check_batch on 2 cores of the AVX-512 host where issue 15's 5·10⁶ positions/s were set
TARGET_HOST_RATE = 1.03e7
TARGET_RATIO = 5e6 / TARGET_HOST_RATE


def random_configurations(rng: np.random.Generator, n: int, serial) -> np.ndarray:
    """q (n, 10), SI, in the benchmark's ranges (serial joints within their limits)."""
    deg = math.pi / 180
    q = np.empty((n, 10))
    q[:, 0] = rng.uniform(0.0, 0.7, n)
    q[:, 1:3] = rng.uniform(-95 * deg, 95 * deg, (n, 2))
    q[:, 3] = rng.uniform(0.0, 90 * deg, n)
    q[:, 4:7] = rng.uniform(serial.joint_min, serial.joint_max, (n, 3))
    q[:, 7:9] = rng.uniform(-0.6, 0.6, (n, 2))
    q[:, 9] = rng.uniform(-math.pi, math.pi, n)
    return q


def chunk_configurations(seed: int, index: int, n: int, serial) -> np.ndarray:
    """The configurations of agreement-run chunk ``index`` (same in every process)."""
    return random_configurations(np.random.default_rng([seed, 1, index]), n, serial)


# ----------------------------------------------------------------------------------------
# ours


def time_check_batch(model, q: np.ndarray, threads: int | None, repeat: int) -> tuple[float, float]:
    """Best positions/s of ``check_batch`` over ``repeat`` runs, and the threads really
    used in that run (process CPU time / wall time)."""
    from kinematics.interference import check_batch

    check_batch(model, q[:1000], threads=threads)  # compiled / loaded already; warm caches
    best, used = math.inf, 0.0
    for _ in range(repeat):
        c0, t0 = time.process_time(), time.perf_counter()
        check_batch(model, q, threads=threads)
        dt = time.perf_counter() - t0
        if dt < best:
            best, used = dt, (time.process_time() - c0) / dt
    return len(q) / best, used


def wide_vector_status() -> str:
    """Whether the block kernel's 512-bit vector request can take effect on this CPU: the
    attribute is in the IR of a fresh compile, and it matters only with AVX-512."""
    import llvmlite.binding as llvm
    from numba import njit

    from kinematics.interference import _prefer_wide_vectors

    @njit(cache=False)
    def probe(a):
        _prefer_wide_vectors()
        s = 0.0
        for i in range(a.size):
            s += a[i] * a[i]
        return s

    probe(np.ones(8))
    in_ir = '"prefer-vector-width"="512"' in "".join(probe.inspect_llvm().values())
    features = llvm.get_host_cpu_features()
    avx512 = bool(features.get("avx512f", False))
    zmm = "zmm" in "".join(probe.inspect_asm().values())
    effect = "in effect (zmm registers)" if zmm else "no effect (no 512-bit registers used)"
    return (f"512-bit vector attribute: {'in the IR' if in_ir else 'MISSING from the IR'}, "
            f"CPU {'has' if avx512 else 'lacks'} AVX-512 -> {effect}")  # fmt: skip


# ----------------------------------------------------------------------------------------
# coal


def _rotations_z_to(u: np.ndarray) -> np.ndarray:
    """Rotation matrices (..., 3, 3) taking the z axis to the unit vectors u (..., 3)."""
    ux, uy, uz = u[..., 0], u[..., 1], u[..., 2]
    k = 1.0 / np.maximum(1.0 + uz, 1e-300)
    rot = np.empty(u.shape[:-1] + (3, 3))
    rot[..., 0, 0] = 1 - ux * ux * k
    rot[..., 0, 1] = -ux * uy * k
    rot[..., 0, 2] = ux
    rot[..., 1, 0] = -ux * uy * k
    rot[..., 1, 1] = 1 - uy * uy * k
    rot[..., 1, 2] = uy
    rot[..., 2, 0] = -ux
    rot[..., 2, 1] = -uy
    rot[..., 2, 2] = uz
    flip = uz < -1 + 1e-12  # pointing down: rotate by π about x
    rot[flip] = np.diag([1.0, -1.0, -1.0])
    return rot


class CoalCell:
    """The model's bodies as coal shapes and one distance functor per pair."""

    def __init__(self, model):
        import coal

        from kinematics.model import KIND_CAPSULE, KIND_TURNTABLE, N_LINKS

        self.coal = coal
        self.model = model
        self.n_links = N_LINKS
        self.caps = [coal.Capsule(float(model.radii[i]), 1.0) for i in range(N_LINKS)]
        self.link_tf = [coal.Transform3s() for _ in range(N_LINKS)]
        tt = model.scene.turntable
        lo, hi = (np.array(v) for v in tt.box_frame1())
        self.tt_lo, self.tt_hi = lo, hi
        self.tt_centre1 = 0.5 * (lo + hi)
        self.tt_box = coal.Box(*(hi - lo))
        self.tt_tf = coal.Transform3s()
        self.boxes = []
        for b in model.scene.obstacles:
            blo, bhi = np.array(b.lo), np.array(b.hi)
            tf = coal.Transform3s(np.eye(3), 0.5 * (blo + bhi))
            self.boxes.append((coal.Box(*(bhi - blo)), tf, blo, bhi))
        self.functors = []
        for p, (a, b) in enumerate(model.pairs):
            kind = model.pair_kind[p]
            if kind == KIND_CAPSULE:
                other, tf = self.caps[b], self.link_tf[b]
            elif kind == KIND_TURNTABLE:
                other, tf = self.tt_box, self.tt_tf
            else:
                other, tf = self.boxes[b - N_LINKS - 1][0], self.boxes[b - N_LINKS - 1][1]
            self.functors.append((coal.ComputeDistance(self.caps[a], other), a, tf))
        self.request = coal.DistanceRequest()
        self.request.gjk_tolerance = 1e-12
        self.request.epa_tolerance = 1e-12
        self.result = coal.DistanceResult()

    def geometry(self, q: np.ndarray):
        """Per configuration: link centres (N, 13, 3), half lengths, rotations, the
        turntable's frame-0 rotation and centre."""
        from kinematics.interference import link_segments
        from kinematics.tripod import frame1_transform

        seg = link_segments(self.model, q)
        centre = seg.mean(axis=2)
        d = seg[:, :, 1] - seg[:, :, 0]
        length = np.linalg.norm(d, axis=2)
        u = d / np.maximum(length, 1e-300)[..., None]
        rot = _rotations_z_to(u)
        tp = self.model.scene.tripod
        tt_rot = np.empty((len(q), 3, 3))
        tt_t = np.empty((len(q), 3))
        for i, phi in enumerate(q[:, 3]):
            r, t = frame1_transform(phi, tp.base_offset_x, tp.base_offset_y)
            tt_rot[i] = r
            tt_t[i] = t
        tt_centre = np.einsum("nij,j->ni", tt_rot, self.tt_centre1) + tt_t
        return centre, 0.5 * length, rot, tt_rot, tt_t, tt_centre

    def needed(self, geom) -> np.ndarray:
        """(N, P) bool: pairs the bounding-sphere test cannot rule out (sound)."""
        from kinematics.model import KIND_CAPSULE, KIND_TURNTABLE

        centre, half, _, tt_rot, tt_t, _ = geom
        m = self.model
        a, b = m.pairs[:, 0], m.pairs[:, 1]
        bound = np.empty((len(centre), m.n_pairs))
        caps = m.pair_kind == KIND_CAPSULE
        ca, cb = a[caps], b[caps]
        bound[:, caps] = (
            np.linalg.norm(centre[:, ca] - centre[:, cb], axis=2)
            - half[:, ca] - half[:, cb] - m.radii[ca] - m.radii[cb]
        )  # fmt: skip
        for p in np.flatnonzero(~caps):
            la = a[p]
            if m.pair_kind[p] == KIND_TURNTABLE:  # box is axis-aligned in frame 1
                c1 = np.einsum("nji,nj->ni", tt_rot, centre[:, la] - tt_t)
                lo, hi = self.tt_lo, self.tt_hi
            else:
                _, _, lo, hi = self.boxes[b[p] - self.n_links - 1]
                c1 = centre[:, la]
            gap = np.linalg.norm(c1 - np.clip(c1, lo, hi), axis=1)
            bound[:, p] = gap - half[:, la] - m.radii[la]
        return bound <= PREFILTER_MARGIN

    def distances(self, geom, needed: np.ndarray) -> np.ndarray:
        """(N, P) coal signed distances [m] of the needed pairs (NaN for skipped ones)."""
        centre, half, rot, tt_rot, _, tt_centre = geom
        out = np.full(needed.shape, np.nan)
        links_needed = np.zeros((len(centre), self.n_links), dtype=bool)
        pa = self.model.pairs[:, 0]
        pb = self.model.pairs[:, 1]
        for p in range(self.model.n_pairs):
            links_needed[:, pa[p]] |= needed[:, p]
            if pb[p] < self.n_links:
                links_needed[:, pb[p]] |= needed[:, p]
        req, res = self.request, self.result
        caps, tfs, functors = self.caps, self.link_tf, self.functors
        for i in range(len(centre)):
            for link in np.flatnonzero(links_needed[i]):
                caps[link].halfLength = half[i, link]
                tfs[link].setRotation(rot[i, link])
                tfs[link].setTranslation(centre[i, link])
            self.tt_tf.setRotation(tt_rot[i])
            self.tt_tf.setTranslation(tt_centre[i])
            for p in np.flatnonzero(needed[i]):
                f, a, tf = functors[p]
                res.clear()  # a DistanceResult keeps the minimum over the calls it sees
                out[i, p] = f(tfs[a], tf, req, res)
        return out


# ----------------------------------------------------------------------------------------
# agreement run (worker processes)

_WORKER: dict = {}


def _worker_init(seed: int) -> None:
    import numba

    from kinematics.config import load_scene
    from kinematics.interference import warm_up
    from kinematics.model import CellModel

    numba.set_num_threads(1)
    scene = load_scene()
    model = CellModel.from_scene(scene)
    warm_up(model)
    _WORKER.update(seed=seed, model=model, cell=CoalCell(model), serial=scene.serial)


def _worker_chunk(task: tuple[int, int]) -> dict:
    """Coal vs us on one chunk of configurations: counts and worst differences."""
    from kinematics.interference import check_batch, check_detail
    from kinematics.model import KIND_CAPSULE

    index, n = task
    model, cell = _WORKER["model"], _WORKER["cell"]
    q = chunk_configurations(_WORKER["seed"], index, n, _WORKER["serial"])
    ours = check_batch(model, q)
    ours_pair = np.array([rep.clearance for rep in check_detail(model, q)])
    t0 = time.perf_counter()
    geom = cell.geometry(q)
    needed = cell.needed(geom)
    coal_d = cell.distances(geom, needed)
    t_coal = time.perf_counter() - t0
    # soundness of the prefilter: a skipped pair must not collide (for us)
    skipped_hits = int(np.sum(~needed & (ours_pair <= 0.0)))
    coal_hit_pair = needed & (coal_d <= 0.0)
    ours_hit_pair = ours_pair <= 0.0
    coal_hit = coal_hit_pair.any(axis=1)
    differ = coal_hit != ours.collide
    pair_differ = coal_hit_pair != ours_hit_pair
    in_band = np.all(~pair_differ | (np.abs(ours_pair) <= BAND), axis=1)
    # clearance differences on the pairs coal evaluated; a box pair whose segment enters
    # the box has our clearance -radius (segment distance 0) but coal's penetration depth
    caps = model.pair_kind == KIND_CAPSULE
    radius = model.radii[model.pairs[:, 0]]
    inside = ~caps[None, :] & (ours_pair <= -radius[None, :] + 1e-15)
    diff = np.abs(coal_d - ours_pair)
    cmp_caps = needed & caps[None, :]
    cmp_box = needed & ~caps[None, :] & ~inside
    worst = np.where(cmp_caps, diff, -1.0)
    row, pair = np.unravel_index(np.argmax(worst), worst.shape)
    return {
        "worst_caps": (float(worst[row, pair]), index, n, int(row), int(pair)),
        "pid": os.getpid(),
        "n": n,
        "t_coal": t_coal,
        "pairs_total": needed.size,
        "pairs_coal": int(needed.sum()),
        "disagree": int(np.sum(differ & ~in_band)),
        "disagree_band": int(np.sum(differ & in_band)),
        "skipped_hits": skipped_hits,
        "ours_collide": int(ours.collide.sum()),
        "coal_collide": int(coal_hit.sum()),
        "max_diff_caps": float(diff[cmp_caps].max(initial=0.0)),
        "max_diff_box": float(diff[cmp_box].max(initial=0.0)),
        "n_cmp_caps": int(cmp_caps.sum()),
        "n_cmp_box": int(cmp_box.sum()),
        "n_box_inside": int((needed & inside).sum()),
    }


def agreement_run(seed: int, n: int, workers: int) -> tuple[dict, float]:
    tasks = []
    index = 0
    left = n
    size = min(CHUNK, max(500, -(-n // (4 * workers))))  # keep every worker busy
    while left > 0:
        k = min(size, left)
        tasks.append((index, k))
        index += 1
        left -= k
    ctx = mp.get_context("spawn")
    t0 = time.perf_counter()
    with ctx.Pool(workers, initializer=_worker_init, initargs=(seed,)) as pool:
        pool.map(time.sleep, [0.2] * workers, chunksize=1)  # every worker initialised
        t_ready = time.perf_counter()
        parts = pool.map(_worker_chunk, tasks, chunksize=1)
    wall = time.perf_counter() - t_ready
    total: dict = {}
    per_worker: dict = {}
    total["worst_caps"] = max(part.pop("worst_caps") for part in parts)
    for part in parts:
        pid = part.pop("pid")
        per_worker[pid] = per_worker.get(pid, 0.0) + part["t_coal"]
        for k, v in part.items():
            if k.startswith("max_"):
                total[k] = max(total.get(k, 0.0), v)
            else:
                total[k] = total.get(k, 0) + v
    total["startup"] = t_ready - t0
    total["t_coal_wall"] = max(per_worker.values())  # the workers run concurrently
    total["workers_used"] = len(per_worker)
    return total, wall


def time_coal(model, q: np.ndarray, prefilter: bool) -> float:
    """Positions/s of coal on every pair or on the pairs the prefilter keeps, one process
    (the geometry and the prefilter are part of the time)."""
    cell = CoalCell(model)
    t0 = time.perf_counter()
    geom = cell.geometry(q)
    needed = cell.needed(geom) if prefilter else np.ones((len(q), model.n_pairs), dtype=bool)
    cell.distances(geom, needed)
    return len(q) / (time.perf_counter() - t0)


def segment_distance_mp(p0, p1, q0, q1, dps: int = 60) -> float:
    """Reference segment distance in mpmath (interior stationary point or the four edge
    minima of |P(s) - Q(t)|²), for the worst disagreement."""
    import mpmath

    with mpmath.workdps(dps):
        P0, P1, Q0, Q1 = ([mpmath.mpf(float(x)) for x in v] for v in (p0, p1, q0, q1))

        def sub(u, v):
            return [u[k] - v[k] for k in range(3)]

        def dot(u, v):
            return sum(u[k] * v[k] for k in range(3))

        def point_seg(p, a, b):
            d = sub(b, a)
            t = min(max(dot(sub(p, a), d) / dot(d, d), 0), 1) if dot(d, d) > 0 else 0
            w = [p[k] - a[k] - t * d[k] for k in range(3)]
            return mpmath.sqrt(dot(w, w))

        d1, d2, r = sub(P1, P0), sub(Q1, Q0), sub(P0, Q0)
        a, e, b, c, f = dot(d1, d1), dot(d2, d2), dot(d1, d2), dot(d1, r), dot(d2, r)
        cands = [point_seg(P0, Q0, Q1), point_seg(P1, Q0, Q1), point_seg(Q0, P0, P1),
                 point_seg(Q1, P0, P1)]  # fmt: skip
        den = a * e - b * b
        if den > 0:
            s, t = (b * f - c * e) / den, (a * f - b * c) / den
            if 0 <= s <= 1 and 0 <= t <= 1:
                w = [r[k] + s * d1[k] - t * d2[k] for k in range(3)]
                cands.append(mpmath.sqrt(dot(w, w)))
        return float(min(cands))


# ----------------------------------------------------------------------------------------


def time_capsule_kernel(model, q: np.ndarray, repeat: int) -> dict:
    """Positions/s of the data-driven capsule kernel (with and without computing the
    segments) and of check_batch on the same configurations; their agreement."""
    from kinematics.capsule_kernel import check_capsules, paper_cell_inputs
    from kinematics.interference import check_batch

    out: dict = {"n": len(q)}
    inputs = paper_cell_inputs(model, q[:1000])
    check_capsules(*inputs[:6])  # compiled / loaded
    inputs = paper_cell_inputs(model, q)
    for threads in (1, None):
        best = {"kernel": 0.0, "fk+kernel": 0.0, "fused": 0.0}
        for _ in range(repeat):
            t0 = time.perf_counter()
            res = check_capsules(*inputs[:6], threads=threads)
            best["kernel"] = max(best["kernel"], len(q) / (time.perf_counter() - t0))
            t0 = time.perf_counter()
            check_capsules(*paper_cell_inputs(model, q)[:6], threads=threads)
            best["fk+kernel"] = max(best["fk+kernel"], len(q) / (time.perf_counter() - t0))
            t0 = time.perf_counter()
            fused = check_batch(model, q, threads=threads)
            best["fused"] = max(best["fused"], len(q) / (time.perf_counter() - t0))
        for k, v in best.items():
            out[k, threads] = v
    out["disagree"] = int(np.sum(res.collide != fused.collide))
    out["max_diff"] = float(np.abs(res.clearance - fused.clearance).max())
    return out


def time_any_cell(model, q: np.ndarray, repeat: int, n_scene: int, seed: int) -> list:
    """Rows (label, positions/s, check_batch positions/s on the same q or None, pairs) of
    the any-cell kernel: the paper cell (q as for check_batch) with check_batch timed
    alternately on the same configurations, then tripod_ur5 and two_pandas on random
    poses in their joint ranges; each with 1 thread and all threads."""
    import numba

    from kinematics.cell import Cell
    from kinematics.config import ASSETS
    from kinematics.interference import check_batch
    from kinematics.scene_file import load_cell

    def best_rate(fn, n):
        fn(1)  # compiled / loaded; warm caches
        out = {}
        for threads in (1, None):
            best = 0.0
            for _ in range(repeat):
                t0 = time.perf_counter()
                fn(threads)
                best = max(best, n / (time.perf_counter() - t0))
            out[threads] = best
        return out

    rows = []
    all_t = f"{numba.config.NUMBA_NUM_THREADS} threads"
    cell = Cell.from_scene(model.scene)
    cell.check(q[:1000])
    check_batch(model, q[:1000])
    for threads, label in ((1, "threads=1"), (None, all_t)):
        fused = ours = 0.0
        for _ in range(repeat):  # interleaved: both see the same load
            t0 = time.perf_counter()
            check_batch(model, q, threads=threads)
            fused = max(fused, len(q) / (time.perf_counter() - t0))
            t0 = time.perf_counter()
            cell.check(q, threads=threads)
            ours = max(ours, len(q) / (time.perf_counter() - t0))
        pairs = len(cell.pair_names)
        rows.append((f"paper cell, check_batch, {label}", fused, None, pairs))
        rows.append((f"paper cell, Cell.check (any-cell), {label}", ours, fused, pairs))
    res_a, res_b = cell.check(q[:200_000]), check_batch(model, q[:200_000])
    agree = (int(np.sum(res_a.collide != res_b.collide)),
             float(np.abs(res_a.clearance - res_b.clearance).max()))  # fmt: skip
    for name in ("tripod_ur5", "two_pandas"):
        try:
            c = load_cell(ASSETS / "scenes" / f"{name}.toml").cell
        except Exception as e:  # noqa: BLE001 - e.g. example-robot-data missing
            print(f"  {name}: skipped ({e})")
            continue
        rng = np.random.default_rng(seed)
        lo = np.array([j.lower for j in c.joints])
        hi = np.array([j.upper for j in c.joints])
        qc = lo + (hi - lo) * rng.random((n_scene, len(lo)))
        rates = best_rate(lambda t, c=c, qc=qc: c.check(qc, threads=t), n_scene)
        for threads, label in ((1, "threads=1"), (None, all_t)):
            rows.append((f"{name}, Cell.check, {label}", rates[threads], None,
                         len(c.pair_names)))  # fmt: skip
    return rows, agree


def print_any_cell(rows, agree, n: int, n_scene: int, w: int) -> None:
    print(f"any-cell kernel (kinematics.cell_kernel, Cell.check) vs check_batch, same run; "
          f"paper cell N = {n:,} (the configurations above), scenes N = {n_scene:,}; load "
          f"average {load_average()}")  # fmt: skip
    print(f"  {'':<{w - 2}} {'positions/s':>12} {'pairs':>6} {'vs check_batch':>15}")
    base = {}  # threads label -> check_batch rate on the paper cell
    for name, rate, ref, pairs in rows:
        label = name.rsplit(", ", 1)[-1]
        if name.startswith("paper cell, check_batch"):
            base[label] = rate
        elif not name.startswith("paper cell") and label in base:
            ref = base[label]  # a scene against check_batch on the paper cell, same threads
        ratio = f"{rate / ref:14.2f}x" if ref else ""
        print(f"  {name:<{w - 2}} {rate:12.4g} {pairs:6d} {ratio:>15}")
    ur5 = [(n.rsplit(", ", 1)[-1], r) for n, r, _, _ in rows if n.startswith("tripod_ur5")]
    for label, rate in ur5:
        if label != "threads=1" and label in base:
            print(f"  issue 15 asks 5e6 positions/s on tripod_ur5 where check_batch ran "
                  f"{TARGET_HOST_RATE:.3g} on 2 cores (ratio {TARGET_RATIO:.2f}); here "
                  f"tripod_ur5 / check_batch ({label}) = {rate / base[label]:.2f}")  # fmt: skip
    print(f"  paper cell, 200,000 configurations: verdict disagreements with check_batch "
          f"{agree[0]}, largest clearance difference {agree[1] * 1e3:.2g} mm")  # fmt: skip


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--n", type=int, default=2_000_000, help="configurations for check_batch")
    ap.add_argument("--coal-n", type=int, default=1_000_000, help="configurations for coal")
    ap.add_argument("--coal-all-n", type=int, default=20_000,
                    help="configurations for coal without the prefilter (timing only)")  # fmt: skip
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--workers", type=int, default=os.cpu_count() or 1,
                    help="processes for the coal agreement run")  # fmt: skip
    ap.add_argument("--dd-n", type=int, default=200_000,
                    help="configurations for the data-driven capsule kernel")  # fmt: skip
    ap.add_argument("--repeat", type=int, default=3, help="timing repeats (best is kept)")
    ap.add_argument("--cell-n", type=int, default=400_000,
                    help="configurations per shipped scene for the any-cell kernel")  # fmt: skip
    ap.add_argument("--cells-only", action="store_true",
                    help="only the any-cell kernel rows (no coal, no capsule lists)")  # fmt: skip
    ap.add_argument("--quick", action="store_true", help="small sizes (CI smoke run)")
    args = ap.parse_args(argv)
    if args.quick:
        args.n, args.coal_n, args.coal_all_n, args.repeat = 20_000, 4_000, 1_000, 1
        args.dd_n = args.cell_n = 20_000

    import coal
    import llvmlite
    import numba

    from kinematics.config import load_scene
    from kinematics.interference import warm_up
    from kinematics.model import KIND_CAPSULE, CellModel

    scene = load_scene()
    model = CellModel.from_scene(scene)
    n_caps = int(np.sum(model.pair_kind == KIND_CAPSULE))
    t0 = time.perf_counter()
    warm_up(model)
    t_warm = time.perf_counter() - t0
    rng = np.random.default_rng(args.seed)
    q = random_configurations(rng, args.n, scene.serial)
    threads = numba.config.NUMBA_NUM_THREADS

    print("multirobot interference benchmark")
    diam = f"{scene.tripod.link_diameter * 1e3:g} / {scene.serial.link_diameter * 1e3:g} mm"
    print(f"  scene {scene.name}: {model.n_pairs} pairs ({n_caps} capsule-capsule, "
          f"{model.n_pairs - n_caps} capsule-box), link diameters {diam}")  # fmt: skip
    print("  configurations: z 0-700 mm, psi/theta +-95 deg, phi 0-90 deg, serial joints in "
          "limits, x_s/y_s +-600 mm, lambda +-180 deg")  # fmt: skip
    print(f"  machine: {cpu_model()}, {os.cpu_count()} CPUs, load average before "
          f"{load_average()}; numba {numba.__version__}, "
          f"llvmlite {llvmlite.__version__}, numpy {np.__version__} ({threads} threads), "
          f"coal {coal.__version__}; seed {args.seed}")  # fmt: skip
    print(f"  {wide_vector_status()}")
    print(f"  kernel warm-up (compile or cache load): {t_warm:.1f} s")
    print()

    w = 46
    if args.cells_only:
        rows, agree = time_any_cell(model, q, args.repeat, args.cell_n, args.seed)
        print_any_cell(rows, agree, len(q), args.cell_n, w)
        return
    ours1, used1 = time_check_batch(model, q, 1, args.repeat)
    oursn, usedn = time_check_batch(model, q, None, args.repeat)
    dd = time_capsule_kernel(model, q[: args.dd_n], args.repeat)
    coal_all = time_coal(model, q[: args.coal_all_n], prefilter=False)
    coal_pre = time_coal(model, q[: args.coal_all_n], prefilter=True)
    stats, wall = agreement_run(args.seed, args.coal_n, args.workers)
    coal_wall = stats["n"] / stats["t_coal_wall"]
    cell_rows, cell_agree = time_any_cell(model, q, args.repeat, args.cell_n, args.seed)

    print(f"{'throughput (same run)':<{w}} {'positions/s':>12} {'vs paper':>9} {'ours/this':>10}")
    rows = [
        (f"check_batch, threads=1 (N = {args.n:,}; used {used1:.2f})", ours1, None),
        (f"check_batch, {threads} threads (N = {args.n:,}; used {usedn:.2f})", oursn, None),
        (f"coal, all pairs, 1 process (N = {args.coal_all_n:,})", coal_all, ours1),
        (f"coal, sphere prefilter, 1 process (N = {args.coal_all_n:,})", coal_pre, ours1),
        (
            f"coal, prefilter, {stats['workers_used']} processes (N = {args.coal_n:,})",
            coal_wall,
            oursn,
        ),
    ]
    for name, rate, ref in rows:
        ratio = f"{ref / rate:9.1f}x" if ref else ""
        print(f"{name:<{w}} {rate:12.4g} {rate / PAPER_RATE:8.2f}x {ratio:>10}")
    print("  vs paper: ratio to the paper's 1e6 positions/s; ours/this: check_batch with the "
          "same number of cores divided by the row")  # fmt: skip
    print("  used: threads really used in the timed run (process CPU time / wall time); "
          f"threading layer {numba.threading_layer()}")  # fmt: skip
    print("  coal times include updating capsule lengths and transforms from Python "
          "(per-pair calls cross the Python/C++ boundary)")  # fmt: skip
    print()
    print(f"data-driven capsule kernel (kinematics.capsule_kernel) on the same cell, "
          f"N = {dd['n']:,}, side by side with check_batch on the same configurations")  # fmt: skip
    for label, key in (("threads=1", 1), (f"{threads} threads", None)):
        fused = dd["fused", key]
        for name, rate in (
            ("check_capsules on given segments", dd["kernel", key]),
            ("link_segments + check_capsules", dd["fk+kernel", key]),
        ):
            print(f"  {name + ', ' + label:<{w - 2}} {rate:12.4g} {rate / PAPER_RATE:8.2f}x "
                  f"{fused / rate:9.2f}x")  # fmt: skip
    print(f"  verdict disagreements with check_batch: {dd['disagree']}; largest clearance "
          f"difference {dd['max_diff'] * 1e3:.2g} mm")  # fmt: skip
    print()
    print_any_cell(cell_rows, cell_agree, len(q), args.cell_n, w)
    print()
    skipped = stats["pairs_total"] - stats["pairs_coal"]
    print(f"agreement on {stats['n']:,} configurations ({model.n_pairs} pairs each)")
    print(f"  pairs sent to coal: {stats['pairs_coal']:,} of {stats['pairs_total']:,}; skipped "
          f"by the bounding-sphere test (bound > {PREFILTER_MARGIN * 1e3:g} mm): {skipped:,} "
          f"({skipped / stats['pairs_total']:.1%})")  # fmt: skip
    print(f"  skipped pairs that collide for us (must be 0): {stats['skipped_hits']}")
    print(f"  colliding configurations: ours {stats['ours_collide']:,}, coal "
          f"{stats['coal_collide']:,}")  # fmt: skip
    print(f"  collide/no-collide disagreements outside +-1e-9 mm of zero clearance: "
          f"{stats['disagree']}  (inside the band: {stats['disagree_band']})")  # fmt: skip
    print(f"  max |clearance difference|: capsule-capsule {stats['max_diff_caps'] * 1e3:.3g} mm "
          f"over {stats['n_cmp_caps']:,} pairs; capsule-box {stats['max_diff_box'] * 1e3:.3g} mm "
          f"over {stats['n_cmp_box']:,} pairs")  # fmt: skip
    print(f"  (not compared: {stats['n_box_inside']:,} capsule-box pairs whose axis enters the "
          "box, where coal reports the penetration depth and we -radius)")  # fmt: skip
    diff, index, size, row, pair = stats["worst_caps"]
    if diff > 0:
        from kinematics.interference import check_detail, link_segments

        qw = chunk_configurations(args.seed, index, size, scene.serial)[row : row + 1]
        seg = link_segments(model, qw)[0]
        a, b = model.pairs[pair]
        ref = segment_distance_mp(seg[a, 0], seg[a, 1], seg[b, 0], seg[b, 1])
        ref -= model.radii[a] + model.radii[b]
        ours_c = check_detail(model, qw)[0].clearance[pair]
        cell = CoalCell(model)
        coal_c = cell.distances(cell.geometry(qw), np.ones((1, model.n_pairs), dtype=bool))[0, pair]
        u, v = seg[a, 1] - seg[a, 0], seg[b, 1] - seg[b, 0]
        cosang = abs(u @ v) / (np.linalg.norm(u) * np.linalg.norm(v))
        ang = math.acos(min(1.0, cosang))
        print(f"  worst capsule-capsule difference: {model.pair_name(pair)}, axes {ang:.2g} rad "
              f"apart; against 60-digit mpmath: ours {(ours_c - ref) * 1e3:+.2g} mm, coal "
              f"{(coal_c - ref) * 1e3:+.2g} mm")  # fmt: skip
    print(f"  worker start-up {stats['startup']:.1f} s; agreement run {wall:.1f} s wall (coal "
          f"{stats['t_coal_wall']:.1f} s of it in the busiest worker, the rest our "
          "checks)")  # fmt: skip
    print(f"  load average after {load_average()}")


if __name__ == "__main__":
    main()
