"""The certified trajectory check and the planner on a cell other than the paper's
(tripod_ur5), against plain per-sample ``Cell.check`` in the same run.

Shows:
  * ``check_cell_trajectory`` of the shipped reach (it collides) and of a free motion: wall
    time, samples, samples/s;
  * plain sampling of the same motions at the same number of uniform samples
    (interpolation + ``Cell.check``) and ``Cell.pair_clearances`` (what refinement uses):
    poses/s and the ratios;
  * ``plan_cell`` between the free start pose and a goal the straight motion cannot reach.
Nothing is asserted; best of ``--repeat`` runs (the plan: once).

    python bench/cell_trajectory.py [--repeat 3] [--no-plan]
"""

from __future__ import annotations

import argparse
import os
import time
from pathlib import Path

import _offpath  # noqa: F401  (first: bench/ must not shadow the packages)
import numpy as np

ROOT = Path(__file__).resolve().parents[1]


def best(fn, repeat: int) -> tuple[float, object]:
    out, t_best = None, np.inf
    for _ in range(repeat):
        t0 = time.perf_counter()
        out = fn()
        t_best = min(t_best, time.perf_counter() - t0)
    return t_best, out


def main() -> None:
    from kinematics.cell_planner import plan_cell
    from kinematics.cell_trajectory import check_cell_trajectory, load_cell_trajectory
    from kinematics.params import DEG
    from kinematics.scene_file import load_cell
    from kinematics.trajectory import Trajectory

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--no-plan", action="store_true")
    args = ap.parse_args()
    cf = load_cell(ROOT / "assets" / "scenes" / "tripod_ur5.toml")
    cell = cf.cell
    reach = load_cell_trajectory(ROOT / "assets" / "trajectories" / "tripod_ur5_reach.toml", cf)
    q1 = np.array(cf.pose)
    q1[0] -= 0.1
    q1[4] += 90 * DEG
    free = Trajectory(np.array([0.0, 3.0]), np.stack([cf.pose, q1]), "linear", "free",
                      tuple(j.name for j in cell.joints))  # fmt: skip
    check_cell_trajectory(cf, reach)  # compile
    print(f"tripod_ur5: {cell.dof} joints, {len(cell.pair_names)} pairs; "  # noqa: T201
          f"load average {os.getloadavg()[0]:.1f}")  # fmt: skip
    for traj in (reach, free):
        sec, rep = best(lambda traj=traj: check_cell_trajectory(cf, traj), args.repeat)
        n = rep.n_samples  # type: ignore[attr-defined]
        t = np.linspace(traj.times[0], traj.times[-1], n)
        sec_plain, _ = best(lambda t=t, traj=traj: cell.check(traj.at(t)), args.repeat)
        sec_pc, _ = best(lambda t=t, traj=traj: cell.pair_clearances(traj.at(t)), args.repeat)
        verdict = "collides" if rep.collisions else "proven free"  # type: ignore[attr-defined]
        print(  # noqa: T201
            f"  {traj.name}: certified check {sec:.3f} s, {n} samples ({n / sec:.3g}/s), "
            f"{verdict}; plain Cell.check of {n} samples {sec_plain:.3f} s ({n / sec_plain:.3g}"
            f"/s, certified / plain = {sec / sec_plain:.1f}); pair_clearances "
            f"{n / sec_pc:.3g}/s"
        )
    if not args.no_plan:
        start = cf.pose_named("UR5 upright, tripod level").q
        goal = start.copy()
        goal[4:7] = np.array([-27, -68, 153]) * DEG
        t0 = time.perf_counter()
        res = plan_cell(cf, start, goal, nodes=60, max_nodes=480, margin=0.02)
        sec = time.perf_counter() - t0
        if res is None:
            print(f"  plan: no path ({sec:.1f} s)")  # noqa: T201
        else:
            print(  # noqa: T201
                f"  plan: {sec:.1f} s, {res.nodes} nodes, {res.edges} edges, {res.samples} "
                f"samples ({res.samples / sec:.3g}/s), {len(res.path)} waypoints"
            )
    print(f"load average after: {os.getloadavg()[0]:.1f}")  # noqa: T201


if __name__ == "__main__":
    main()
