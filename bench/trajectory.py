"""Throughput of the certified trajectory check against plain per-sample ``check_batch``
and the paper's 10⁶ positions/s, all measured in the same run.

Shows:
  * a long PCHIP trajectory (random waypoints around the paper's Fig. 12b pose: the arm
    swings in and out of leg3, the tripod moves a little), checked by ``check_trajectory``
    with the margin chosen so that ≈ ``--n`` samples are used: samples/s of the whole check
    (sampling, certificate, refinement, tripod limits, report) and of ``certify`` alone;
  * plain sampling of the same trajectory at the same number of uniform samples
    (interpolation + ``check_batch``), and ``check_batch`` alone: the ratios;
  * the ratio to the paper's 10⁶ positions per second;
  * the λ-swing example (serial1 cuts leg3 in 20 ms): what plain uniform sampling finds at
    10 Hz and at the certified check's sample count, and what the certificate finds;
  * a logged trajectory of ``--n`` CSV rows (the long trajectory sampled, linear): time
    to read and validate the file, and to check it.
Nothing is asserted; best of ``--repeat`` runs.

    python bench/trajectory.py [--n 1000000] [--repeat 3] [--seed 0] [--threads N]
"""

from __future__ import annotations

import argparse
import math
import os
import platform
import time
from pathlib import Path

import _offpath  # noqa: F401  (first: bench/ must not shadow the packages)
import numba
import numpy as np

PAPER_RATE = 1e6  # positions/s, paper Section 8
ROOT = Path(__file__).resolve().parents[1]


def long_trajectory(scene, k: int, seed: int):
    """K random waypoints 1 s apart around Fig. 12b (SI), PCHIP."""
    from kinematics.params import DEG, MM
    from kinematics.trajectory import Trajectory

    rng = np.random.default_rng(seed)
    q = np.tile(scene.pose_named("Fig. 12b: no intersection").as_array(), (k, 1))
    q[:, 0] = rng.uniform(440 * MM, 500 * MM, k)
    q[:, 1:3] = rng.uniform(-5 * DEG, 5 * DEG, (k, 2))
    q[:, 3] = rng.uniform(70 * DEG, 85 * DEG, k)
    q[:, 4:6] = rng.uniform(30 * DEG, 60 * DEG, (k, 2))
    q[:, 6] = rng.uniform(-180 * DEG, 180 * DEG, k)
    return Trajectory(np.arange(k, dtype=float), q, "pchip", "bench")


def best(fn, repeat: int) -> tuple[float, object]:
    out, t_best = None, math.inf
    for _ in range(repeat):
        t0 = time.perf_counter()
        out = fn()
        t_best = min(t_best, time.perf_counter() - t0)
    return t_best, out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=1_000_000, help="target number of samples")
    ap.add_argument("--waypoints", type=int, default=2000)
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--threads", type=int, default=None, help="numba threads (default all)")
    args = ap.parse_args()
    if args.threads:
        numba.set_num_threads(args.threads)

    from kinematics.certificate import certify
    from kinematics.config import load_scene
    from kinematics.interference import check_batch
    from kinematics.model import CellModel
    from kinematics.motion_bounds import motion_bounds
    from kinematics.params import MM
    from kinematics.trajectory import load_trajectory
    from kinematics.trajectory_check import check_trajectory

    scene = load_scene()
    model = CellModel.from_scene(scene)
    mb = motion_bounds(model)
    tr = long_trajectory(scene, args.waypoints, args.seed)
    n5 = len(tr.initial_samples(mb.w_all, 5 * MM)[1])
    margin = 5 * MM * n5 / args.n
    check_trajectory(scene, long_trajectory(scene, 20, 1), bounds=mb)  # compile / load caches

    t_all, rep = best(lambda: check_trajectory(scene, tr, bounds=mb, margin=margin), args.repeat)
    t_cert, cert = best(lambda: certify(mb, tr, margin=margin), args.repeat)
    n = rep.n_samples
    grid = np.linspace(tr.times[0], tr.times[-1], n)
    t_plain, plain = best(lambda: check_batch(model, tr.at(grid)), args.repeat)
    q = tr.at(grid)
    t_kernel, _ = best(lambda: check_batch(model, q), args.repeat)

    print(
        f"machine: {platform.processor() or platform.machine()}, {os.cpu_count()} cpus, "
        f"numba threads {numba.get_num_threads()}"
    )
    print(
        f"trajectory: {len(tr.times)} waypoints, {tr.duration:g} s, pchip; margin "
        f"{margin / MM:.3g} mm -> {n} samples ({n - len(tr.initial_samples(mb.w_all, margin)[1])}"
        f" from refinement, {cert.rounds} rounds)"
    )
    print(
        f"  collisions: {len(rep.collisions)} stretches, first at t = "
        f"{rep.first_collision.first if rep.first_collision else float('nan'):.6g} s; "
        f"near-contacts {len(rep.near_contacts)}; limit intervals {len(rep.limit_violations)}"
    )
    rows = [
        ("check_trajectory (certificate + limits + report)", t_all),
        ("certify (certificate only)", t_cert),
        ("plain: interpolate + check_batch, same sample count", t_plain),
        ("plain: check_batch alone", t_kernel),
    ]
    for name, t in rows:
        print(
            f"  {name:<52} {t:7.3f} s  {n / t / 1e6:6.2f} M samples/s  "
            f"x{t / t_kernel:5.2f} of check_batch  x{n / t / PAPER_RATE:5.2f} of the paper"
        )
    print(
        f"  plain uniform sampling found {int(plain.collide.sum())} colliding samples; the "
        f"certified check {int(cert.collide.sum())} (and proves the rest free)"
    )

    import tempfile

    from kinematics.trajectory import Trajectory, save_trajectory

    with tempfile.TemporaryDirectory() as tmp:
        log = Trajectory(grid, q, "linear", "log")
        path = save_trajectory(log, Path(tmp) / "log.csv")
        t_read, log2 = best(lambda: load_trajectory(path, scene), 1)
        t_log, lrep = best(lambda: check_trajectory(scene, log2, bounds=mb), args.repeat)
        mb_size = path.stat().st_size / 1e6
    print(
        f"CSV log of {n} rows ({mb_size:.0f} MB): read + validate {t_read:.2f} s; check "
        f"(margin 5 mm) {t_log:.3f} s = {lrep.n_samples / t_log / 1e6:.2f} M samples/s "
        f"({lrep.n_samples} samples), x{t_log / t_kernel:.2f} of check_batch on {n}"
    )

    swing = load_trajectory(ROOT / "assets" / "trajectories" / "lambda_swing.csv", scene)
    srep = check_trajectory(scene, swing, bounds=mb)
    print(
        f"λ swing (1 s, serial1 cuts leg3 in 20 ms): certified check {srep.n_samples} samples,"
        f" first collision at t = {srep.first_collision.first:.6f} s"
    )
    for m in (11, srep.n_samples, 10 * srep.n_samples):
        g = np.linspace(0, 1, m)
        hit = check_batch(model, swing.at(g)).collide
        first = f"first at t = {g[np.argmax(hit)]:.6f} s" if hit.any() else "MISSED"
        print(f"  plain uniform, {m:6d} samples: {first}")


if __name__ == "__main__":
    main()
