"""Cell verdicts (Cell.check: kinematics.cell_kernel) against coal on many random poses per shipped
scene, and the kernel's speed against coal's in the same run.

    python bench/cell_oracle.py [--n 1000000] [--scenes paper tripod_ur5 two_pandas]

Prints per scene: poses, colliding fraction, disagreements outside the ±1e-9 mm band (the
kernel's clearance |c| > 1e-12 m and a different verdict), the largest |clearance| of any
disagreement, and poses/s of the kernel (all threads) and of the coal oracle (one Python
thread, bounding-sphere pruning)."""

from __future__ import annotations

import argparse
import os
import sys
import time

import _offpath  # noqa: F401  (first: the real packages, not this folder's scripts)
import numpy as np

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, ROOT)

from kinematics.config import ASSETS  # noqa: E402
from kinematics.scene_file import load_cell  # noqa: E402
from tests.coal_oracle import coal_verdicts, random_poses  # noqa: E402

TOL = 1e-12  # [m]
CHUNK = 100_000


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=1_000_000, help="random poses per scene")
    ap.add_argument("--scenes", nargs="+", default=["paper", "tripod_ur5", "two_pandas"])
    ap.add_argument("--seed", type=int, default=2021)
    args = ap.parse_args()
    for scene in args.scenes:
        cell = load_cell(ASSETS / "scenes" / f"{scene}.toml").cell
        cell.check(random_poses(cell, 100, 0))  # compile / load the kernel
        n_bad = n_hit = done = 0
        worst = 0.0
        t_ours = t_coal = 0.0
        for k in range(0, args.n, CHUNK):
            m = min(CHUNK, args.n - k)
            q = random_poses(cell, m, args.seed + k)
            t = time.perf_counter()
            ours = cell.check(q)
            t_ours += time.perf_counter() - t
            t = time.perf_counter()
            theirs, _ = coal_verdicts(cell, q)
            t_coal += time.perf_counter() - t
            diff = ours.collide != theirs
            bad = diff & (np.abs(ours.clearance) > TOL)
            n_bad += int(bad.sum())
            n_hit += int(ours.collide.sum())
            if diff.any():
                worst = max(worst, float(np.abs(ours.clearance[diff]).max()))
            done += m
        print(  # noqa: T201
            f"{scene}: {done} poses, {n_hit / done:.1%} colliding, {n_bad} disagreements "
            f"outside ±1e-9 mm (largest |clearance| at any disagreement {worst * 1e3:.3g} mm); "
            f"kernel {done / t_ours:.3g} poses/s, coal {done / t_coal:.3g} poses/s "
            f"(ratio {t_coal / t_ours:.0f})",
            flush=True,
        )


if __name__ == "__main__":
    main()
