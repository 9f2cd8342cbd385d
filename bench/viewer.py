"""Viewer update latency: slider change -> interference -> poses/colours/text queued.

Sets every slider of the GUI from Python (which runs its ``on_update`` callback
synchronously, exactly the code a browser slider runs) for a few hundred random poses of
the paper's scene and times each callback: wall time, and the CPU time of the calling
thread (what the callback itself costs; wall time on a busy host adds the waits for a
core). Prints median / p95 [ms], the ratio to the 10 ms budget, and the host's load
average before and after (figures from hosts under different load are not comparable).
No assertions.

    python bench/viewer.py [--poses 300] [--seed 0]
"""

from __future__ import annotations

import argparse
import logging
import os
import time

import _offpath  # noqa: F401  (first: bench/ must not shadow the packages)
import numpy as np

from kinematics.params import from_edge_units
from viewer.cell_view import CellView

BUDGET_MS = 10.0


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--poses", type=int, default=300)
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args()
    logging.basicConfig(level=logging.WARNING)

    load0 = os.getloadavg()
    print(
        f"host: {os.cpu_count()} cores, load average (1, 5, 15 min) before: "
        + ", ".join(f"{v:.2f}" for v in load0)
    )
    t0 = time.perf_counter()
    view = CellView(port=0, load_layers=False)
    print(f"start-up (scene, kernels, GUI): {time.perf_counter() - t0:.2f} s")
    rng = np.random.default_rng(args.seed)
    sliders = view.gui.sliders
    callback_ms, cpu_ms, update_ms, colliding = [], [], [], 0
    try:
        for _ in range(args.poses):
            for s in sliders.values():
                v = float(rng.uniform(s.min, s.max))
                # the value message this assignment queues is held until the callback has
                # run (atomic): a browser's value arrives without it, and its forward to
                # the other clients happens on viser's event loop, not in the callback
                with view.server.atomic():
                    c, t = time.thread_time(), time.perf_counter()
                    s.value = v  # fires the slider's on_update -> CellView.follow_sliders
                    callback_ms.append((time.perf_counter() - t) * 1e3)
                    cpu_ms.append((time.thread_time() - c) * 1e3)
                update_ms.append(view.last.seconds * 1e3)
            colliding += view.last.collides
        # the kinematics alone, for scale
        t = time.perf_counter()
        n = 200
        for _ in range(n):
            view.set_pose(z=from_edge_units("z", float(rng.uniform(300, 600))))
        loop_ms = (time.perf_counter() - t) * 1e3 / n
    finally:
        view.close()

    cb = np.array(callback_ms)
    up = np.array(update_ms)
    print(f"{len(cb)} slider changes over {args.poses} random poses ({colliding} colliding)")
    rows = (("slider callback", cb), ("  its CPU time", np.array(cpu_ms)),
            ("  of which update()", up))  # fmt: skip
    for label, a in rows:
        med, p95 = np.median(a), np.percentile(a, 95)
        print(
            f"{label:<20} median {med:6.3f} ms  p95 {p95:6.3f} ms  max {a.max():6.2f} ms"
            f"  ratio to {BUDGET_MS:g} ms budget: median {med / BUDGET_MS:.3f}, "
            f"p95 {p95 / BUDGET_MS:.3f}"
        )
    print(f"set_pose(z=...) from Python: {loop_ms:.3f} ms per call")
    print("load average after: " + ", ".join(f"{v:.2f}" for v in os.getloadavg()))


if __name__ == "__main__":
    main()
