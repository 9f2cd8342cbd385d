"""Benchmark of problem 2 (distance between technological areas, coverings.placement).

Prints, measured in this run: the time to index the tripod's area once; the time per
placement for the paper's three Fig. 13 placements against (a) exact brute force over all
voxel pairs and (b) the paper's 14 s, as ratios; placements per second for a placement map.
"""

from __future__ import annotations

import argparse
import math
import statistics
import time

import _offpath  # noqa: F401  (first: bench/ must not shadow the packages)
import numpy as np
from numba import njit, prange

from coverings.placement import PlacementChecker, placement_areas
from coverings.store import load_layers
from kinematics.config import load_scene
from kinematics.params import DEG, MM

PAPER_SECONDS = 14.0


@njit(cache=True, parallel=True)
def _brute(a, b):
    out = np.empty(a.shape[0])
    for i in prange(a.shape[0]):
        best = np.inf
        for j in range(b.shape[0]):
            d = (a[i, 0] - b[j, 0]) ** 2 + (a[i, 1] - b[j, 1]) ** 2 + (a[i, 2] - b[j, 2]) ** 2
            if d < best:
                best = d
        out[i] = best
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--repeat", type=int, default=30)
    ap.add_argument("--map-step-mm", type=float, default=50.0)
    ap.add_argument("--quick", action="store_true", help="fewer repetitions, coarse map")
    args = ap.parse_args()
    if args.quick:
        args.repeat, args.map_step_mm = 3, 200.0
    scene = load_scene()
    layers, problems = load_layers(scene, names=["tripod_area", "serial_area"])
    if problems:
        raise SystemExit(f"layers unusable: {problems}; run `multirobot covering`")
    tri, ser = placement_areas(scene, layers)
    t0 = time.perf_counter()
    pc = PlacementChecker(scene, tri, ser)
    t_index = time.perf_counter() - t0
    cases = [p for p in scene.poses if p.expect in ("safe", "possible", "intersect")]
    pc.check(cases[0].config.x_s, cases[0].config.y_s, cases[0].config.lam)  # compile
    _brute(np.zeros((2, 3)), np.zeros((2, 3)))
    print(
        f"tripod area: {tri.count} voxels (δ = {tri.delta / MM:g} mm), serial area: "
        f"{ser.count} voxels; index built in {t_index:.2f} s (once)"
    )
    print(
        f"{'placement':<42} {'Δ [mm]':>8} {'verdict':>10} {'ours [ms]':>10} "
        f"{'brute [ms]':>11} {'brute/ours':>11} {'paper/ours':>11}"
    )
    a_pts = tri.to_points()
    for p in cases:
        c = p.config
        times = []
        for _ in range(args.repeat):
            t = time.perf_counter()
            r = pc.check(c.x_s, c.y_s, c.lam)
            times.append(time.perf_counter() - t)
        ours = statistics.median(times)
        b_pts = pc.serial_voxels(c.x_s, c.y_s, c.lam).to_points()
        t = time.perf_counter()
        d2 = _brute(b_pts, a_pts)
        brute = time.perf_counter() - t
        assert abs(math.sqrt(d2.min()) - r.distance) < 1e-9, "brute force disagrees"
        print(
            f"{p.name:<42} {r.distance / MM:8.1f} {r.verdict:>10} {ours * 1e3:10.2f} "
            f"{brute * 1e3:11.0f} {brute / ours:11.0f} {PAPER_SECONDS / ours:11.0f}"
        )
    pr = scene.placement_ranges
    xs = np.arange(pr.x_range[0], pr.x_range[1] + 1e-9, args.map_step_mm * MM)
    ys = np.arange(pr.y_range[0], pr.y_range[1] + 1e-9, args.map_step_mm * MM)
    lams = np.arange(0, 360, 45) * DEG
    pc.map(xs[:2], ys[:2], lams[:1])  # compile
    t = time.perf_counter()
    pc.map(xs, ys, lams)
    dt = time.perf_counter() - t
    n = len(xs) * len(ys) * len(lams)
    print(
        f"placement map: {n} placements in {dt:.2f} s = {n / dt:.0f} placements/s "
        f"({dt / n * 1e3:.2f} ms each)"
    )
    # certified verdicts (coverings.placement_proof) beside condition (56)
    from coverings.placement_proof import prover_for

    layers_all, _ = load_layers(scene, names=["tripod_area", "serial_area"])
    t0 = time.perf_counter()
    prover = prover_for(scene, layers_all)
    t_idx = time.perf_counter() - t0
    print(f"certified prover: index + witness tables {t_idx:.2f} s (once)")
    for p in cases:
        c = p.config
        prover.lower_bound(c.x_s, c.y_s, c.lam)
        times = []
        for _ in range(args.repeat):
            t = time.perf_counter()
            lb = prover.lower_bound(c.x_s, c.y_s, c.lam)[0]
            times.append(time.perf_counter() - t)
        t = time.perf_counter()
        proof = prover.prove(c.x_s, c.y_s, c.lam)
        t_proof = time.perf_counter() - t
        ratio = statistics.median(times) / statistics.median(
            [pc.check(c.x_s, c.y_s, c.lam).seconds for _ in range(args.repeat)]
        )
        print(
            f"{p.name:<42} bound {lb / MM:6.1f} mm  {proof.verdict:<16} bound "
            f"{statistics.median(times) * 1e3:.2f} ms (x{ratio:.1f} condition 56), "
            f"verdict with witness search {t_proof * 1e3:.0f} ms"
        )
    # the proven map and single verdicts through its fast path (coverings.placement_proof_map)
    import os

    from coverings.placement_proof_map import ProofMap

    t0 = time.perf_counter()
    pm = ProofMap(prover)
    t_tab = time.perf_counter() - t0
    pm.fast(xs[:2], ys[:2], lams[:1])  # compile
    print(f"proven map: witness tables {t_tab:.2f} s (once); load average {os.getloadavg()[0]:.2f}")
    print(f"{'placement':<42} {'certified':>17} {'ms':>7} {'condition 56 ms':>16} {'ratio':>6}")
    for p in cases:
        c = p.config
        pm.prove(c.x_s, c.y_s, c.lam)
        times = []
        for _ in range(args.repeat):
            t = time.perf_counter()
            v = pm.prove(c.x_s, c.y_s, c.lam).verdict
            times.append(time.perf_counter() - t)
        paper = statistics.median([pc.check(c.x_s, c.y_s, c.lam).seconds
                                   for _ in range(args.repeat)])  # fmt: skip
        ours = statistics.median(times)
        print(f"{p.name:<42} {v:>17} {ours * 1e3:7.2f} {paper * 1e3:16.2f} {ours / paper:6.2f}")
    t = time.perf_counter()
    m = pm.map(xs, ys, lams)
    dt_c = time.perf_counter() - t
    und = m["counts"]["undecided"]
    print(
        f"placement map, same grid ({n} placements): condition 56 {n / dt:.0f} placements/s, "
        f"certified {n / dt_c:.0f} placements/s (fast pass {n / m['fast_seconds']:.0f}/s, "
        f"{m['exact_bounds']} exact bounds); undecided {und} ({100 * und / n:.2f} %, "
        f"before --refine); load average {os.getloadavg()[0]:.2f}"
    )


if __name__ == "__main__":
    main()
