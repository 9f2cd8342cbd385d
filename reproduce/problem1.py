"""Section 8 of the paper, problem 1: the named poses checked for link interference (rows
8a-c, Fig. 12) and the speed of the batched interference check (row 10)."""

from __future__ import annotations

import statistics
import time
from pathlib import Path

import numpy as np

from kinematics.params import MM

from .figures import _equal3d, _labels3d
from .settings import PAPER, Progress, Row, paper_pair, ratio_verdict
from .state import RunState

_P1_EXPECT = ("links", "free", "turntable")
_P1_PAPER = {
    "links": "links of the two manipulators intersect (Fig. 12a)",
    "free": "no intersection (Fig. 12b)",
    "turntable": "serial link hits the turntable (Fig. 12c)",
}


class Problem1Section(RunState):
    """Steps, rows and picture of problem 1."""

    def step_problem1(self, progress: Progress) -> None:
        from kinematics.interference import check_detail, link_segments
        from kinematics.model import CellModel

        model = CellModel.from_scene(self.scene)
        cases = []
        for expect, pose in self._named(_P1_EXPECT):
            if pose is None:
                cases.append({"expect": expect, "name": None})
                continue
            q = pose.config.as_array()[None, :]
            rep = check_detail(model, q)[0]
            pairs = [(rep.names[p], float(rep.clearance[p] / MM)) for p in rep.colliding]
            names = [n for n, _ in pairs]
            turntable = any("turntable" in n for n in names)
            links = any("turntable" not in n for n in names)
            outcome = "free" if not names else ("turntable" if turntable else "links")
            ok = {"free": not names, "links": links and not turntable,
                  "turntable": turntable}[expect]  # fmt: skip
            imin = rep.min_index
            cases.append({
                "expect": expect, "name": pose.name, "outcome": outcome, "agrees": bool(ok),
                "colliding": pairs,
                "min_clearance_mm": float(rep.clearance[imin] / MM),
                "min_pair": rep.names[imin],
                "segments": link_segments(model, q)[0],
                "phi": pose.config.phi, "colliding_bodies": sorted(
                    {b for n in names for b in n.split("–")}),
            })  # fmt: skip
        self.r["problem1"] = [{k: v for k, v in c.items() if k != "segments"} for c in cases]
        self.v["problem1"] = cases

    def step_speed(self, progress: Progress) -> None:
        """Row 10: positions/s of the batched interference check on random configurations
        drawn uniformly from the scene's ranges."""
        import numba

        from kinematics.interference import check_batch, warm_up
        from kinematics.model import CellModel

        sc = self.scene
        model = CellModel.from_scene(sc)
        warm_up(model)
        n = self.settings.speed_configs
        rng = np.random.default_rng(2021)
        tp, ss, pr = sc.tripod, sc.serial, sc.placement_ranges
        ranges = [tp.z_range, tp.psi_range, tp.theta_range, tp.phi_range,
                  (ss.joint_min[0], ss.joint_max[0]), (ss.joint_min[1], ss.joint_max[1]),
                  (ss.joint_min[2], ss.joint_max[2]), pr.x_range, pr.y_range,
                  pr.lam_range]  # fmt: skip
        lo = np.array([a for a, _ in ranges])
        hi = np.array([b for _, b in ranges])
        q = np.ascontiguousarray(lo + (hi - lo) * rng.random((n, 10)))
        times = []
        colliding = 0
        for k in range(self.settings.speed_reps):
            progress(k / self.settings.speed_reps, f"run {k + 1}")
            t0 = time.perf_counter()
            res = check_batch(model, q)
            times.append(time.perf_counter() - t0)
            colliding = int(res.collide.sum())
        best = min(times)
        self.r["speed"] = {
            "configs": n, "reps": len(times), "best_s": best,
            "median_s": statistics.median(times), "rate": n / best,
            "rate_median": n / statistics.median(times), "colliding": colliding,
            "pairs": model.n_pairs, "threads": numba.get_num_threads(),
        }  # fmt: skip

    def _rows_problem1(self) -> list[Row]:
        rows = []
        for k, c in enumerate(self.r["problem1"]):
            rid = f"8{'abc'[k]}"
            if c.get("name") is None:
                rows.append(Row(rid, f"Problem 1, {c['expect']} case", _P1_PAPER[c["expect"]],
                                "no such named pose in the scene", [], "n/a", ""))  # fmt: skip
                continue
            pairs = ", ".join(f"{paper_pair(n)} ({n}, {cl:.1f} mm)" for n, cl in c["colliding"])
            ours = (f"{c['outcome']}: " + (pairs if pairs else "no colliding pair")
                    + f"; min clearance {c['min_clearance_mm']:.1f} mm "
                    f"({paper_pair(c['min_pair'])})")  # fmt: skip
            rows.append(Row(
                rid, f"Problem 1: {c['name']}", _P1_PAPER[c["expect"]], ours, [],
                "agrees" if c["agrees"] else "differs",
                "All pairs of both robots and the turntable (exact capsule distances, "
                "D_link = 30 mm both robots). Mounting of the arm: A' 235 mm below the tilt "
                "axis, λ clockwise (assets/scenes/paper.toml, SerialParams) — the only "
                "convention found that reproduces all six Section 8 outcomes."
                if k == 0 else "As row 8a.",
                {k2: v for k2, v in c.items() if k2 not in ("colliding_bodies",)},
            ))  # fmt: skip
        return rows

    def _rows_speed(self) -> list[Row]:
        r = self.r
        rows: list[Row] = []
        sp = r["speed"]
        rat = [sp["rate"] / PAPER["p1_rate"]]
        rows.append(Row(
            "10", "Interference check speed (Sec. 8)", "≈ 10⁶ positions/s",
            f"{sp['rate']:.3g} positions/s ({sp['configs']} random configurations, "
            f"{sp['pairs']} pairs each, {sp['threads']} threads, best of {sp['reps']})",
            rat, "agrees" if rat[0] >= 0.8 else ratio_verdict(rat),
            "Measured in this run: kinematics.interference.check_batch, exact capsule "
            "distances with pruning (Numba, parallel). The paper gives no hardware.",
            dict(sp),
        ))  # fmt: skip
        return rows

    def _fig_problem1(self, path: Path) -> None:
        import matplotlib.pyplot as plt

        from kinematics.model import LINK_NAMES, SERIAL_LINKS
        from kinematics.tripod import frame1_transform

        cases = [c for c in self.v["problem1"] if c.get("name")]
        fig = plt.figure(figsize=(6 * max(len(cases), 1), 6))
        tp = self.scene.tripod
        lo, hi = self.scene.turntable.box_frame1()
        for k, c in enumerate(cases):
            ax = fig.add_subplot(1, max(len(cases), 1), k + 1, projection="3d")
            seg = c["segments"] / MM
            hit = set(c["colliding_bodies"])
            pts = [seg.reshape(-1, 3)]
            for i, name in enumerate(LINK_NAMES):
                red = name in hit
                col = "red" if red else ("tab:orange" if name in SERIAL_LINKS else "tab:blue")
                ax.plot(*seg[i].T, color=col, lw=3.5 if red else 2.0)
            rot, t = frame1_transform(c["phi"], tp.base_offset_x, tp.base_offset_y)
            corners = np.array([[x, y, z] for x in (lo[0], hi[0]) for y in (lo[1], hi[1])
                                for z in (lo[2], hi[2])])  # fmt: skip
            c0 = (corners @ rot.T + t) / MM
            pts.append(c0)
            tcol = "red" if "turntable" in hit else "0.5"
            for a in range(8):
                for b in range(a + 1, 8):
                    if bin(a ^ b).count("1") == 1:
                        ax.plot(*np.array([c0[a], c0[b]]).T, color=tcol, lw=1.0)
            _equal3d(ax, np.concatenate(pts))
            ax.set_title(f"{c['name']}\n{c['outcome']}, min clearance "
                         f"{c['min_clearance_mm']:.1f} mm", fontsize=9)  # fmt: skip
            _labels3d(ax, "frame 0")
        fig.suptitle("Fig. 12-like: problem 1 (tripod blue, serial arm orange, colliding "
                     "links red, turntable outline grey)")  # fmt: skip
        fig.tight_layout(rect=(0, 0, 1, 0.95))
        fig.savefig(path, dpi=100)
        plt.close(fig)
