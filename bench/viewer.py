"""Viewer update latency: slider change -> interference -> poses/colours/text queued.

Sets every slider of the GUI from Python (which runs its ``on_update`` callback
synchronously, exactly the code a browser slider runs) for a few hundred random poses of
the paper's scene and times each callback. Prints median / p95 [ms] and the ratio to the
10 ms budget. No assertions.

    python bench/viewer.py [--poses 300] [--seed 0]
"""

from __future__ import annotations

import argparse
import logging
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

    t0 = time.perf_counter()
    view = CellView(port=0, load_layers=False)
    print(f"start-up (scene, kernels, GUI): {time.perf_counter() - t0:.2f} s")
    rng = np.random.default_rng(args.seed)
    sliders = view.gui.sliders
    callback_ms, update_ms, colliding = [], [], 0
    try:
        for _ in range(args.poses):
            for s in sliders.values():
                v = float(rng.uniform(s.min, s.max))
                t = time.perf_counter()
                s.value = v  # fires the slider's on_update -> CellView.set_pose -> update
                callback_ms.append((time.perf_counter() - t) * 1e3)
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
    for label, a in (("slider callback", cb), ("  of which update()", up)):
        med, p95 = np.median(a), np.percentile(a, 95)
        print(
            f"{label:<20} median {med:6.3f} ms  p95 {p95:6.3f} ms  max {a.max():6.2f} ms"
            f"  ratio to {BUDGET_MS:g} ms budget: median {med / BUDGET_MS:.3f}, "
            f"p95 {p95 / BUDGET_MS:.3f}"
        )
    print(f"set_pose(z=...) from Python: {loop_ms:.3f} ms per call")


if __name__ == "__main__":
    main()
