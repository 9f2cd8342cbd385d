"""Section 8 of the paper, problem 2: placements of the serial arm checked by the distance
between the technological areas (rows 9a-c, 9s, 11, Fig. 13), and the recomputed areas
against the shipped layers (row 12)."""

from __future__ import annotations

import math
import statistics
import time
from pathlib import Path
from typing import Any

import numpy as np

from kinematics.params import DEG, MM

from .figures import _dot, _equal3d, _labels3d, _subsample
from .settings import PAPER, Progress, Row, ratio_verdict
from .state import RunState

_P2_EXPECT = ("safe", "possible", "intersect")
_P2_PAPER = {
    "safe": "no intersection (Fig. 13a)",
    "possible": "areas apart, (56) not met: collision possible (Fig. 13b)",
    "intersect": "technological areas intersect (Fig. 13c)",
}


class Problem2Section(RunState):
    """Step, rows and picture of problem 2."""

    def step_problem2(self, progress: Progress) -> None:
        """Problem 2 with the scene's own constraints (det J < 0, joint-angle limits), the
        tripod's area at the problem-1 tilt φ (and, for comparison, swept over φ)."""
        from coverings.layers import sweep_possible
        from coverings.placement import PlacementChecker, placement_areas
        from coverings.store import Layer, load_layers
        from coverings.workspace import tripod_workspace

        sc = self.scene
        ws = tripod_workspace(sc, area=True, progress=lambda f, m: progress(0.6 * f, m))
        sw = self.v["serial"]
        layers = {
            "tripod_area": Layer("tripod_area", "frame1", ws.area_inner, ws.area_boundary),
            "serial_area": Layer("serial_area", "serial", sw.area_inner, sw.area_boundary),
        }
        # the recomputed layers against the shipped ones (same δ only)
        shipped: dict[str, Any] = {"compared": False}
        if math.isclose(sc.covering.delta, self.base_scene.covering.delta):
            got, problems = load_layers(self.base_scene, names=["tripod_area", "serial_area"])
            shipped = {"compared": not problems, "problems": problems, "equal": {},
                       "diff": {}}  # fmt: skip
            for n, lay in got.items():
                new = layers[n]
                shipped["equal"][n] = bool(lay.inner == new.inner and lay.boundary == new.boundary)
                sym = (lay.possible - new.possible).count + (new.possible - lay.possible).count
                shipped["diff"][n] = {
                    "shipped_voxels": [lay.inner.count, lay.boundary.count],
                    "ours_voxels": [new.inner.count, new.boundary.count],
                    "possible_symmetric_difference": sym,
                    "relative": sym / max(new.possible.count, 1),
                    "shipped_nodes": lay.meta.get("figures", {}).get("nodes"),
                }
            shipped["ours_nodes"] = int(ws.stats["nodes"])
        self.r["shipped"] = shipped
        progress(0.6, "index the tripod area")
        tri, ser = placement_areas(sc, layers)
        t0 = time.perf_counter()
        checker = PlacementChecker(sc, tri, ser)
        index_s = time.perf_counter() - t0
        reps = self.settings.placement_reps
        cases = []
        for expect, pose in self._named(_P2_EXPECT):
            if pose is None:
                cases.append({"expect": expect, "name": None})
                continue
            c = pose.config
            checker.check(c.x_s, c.y_s, c.lam)  # warm-up (kernels loaded from the cache)
            res = [checker.check(c.x_s, c.y_s, c.lam) for _ in range(reps)]
            r0 = res[0]
            cases.append({
                "expect": expect, "name": pose.name, "x_mm": c.x_s / MM, "y_mm": c.y_s / MM,
                "lambda_deg": c.lam / DEG, "distance_mm": r0.distance / MM,
                "verdict": r0.verdict, "agrees": r0.verdict == expect,
                "seconds_median": statistics.median(r.seconds for r in res),
                "seconds_max": max(r.seconds for r in res),
                "closest_mm": (r0.closest / MM).round(1).tolist(),
            })  # fmt: skip
        progress(0.8, "swept tripod area")
        swept = sweep_possible(sc, ws.area_inner | ws.area_boundary)
        sw_checker = PlacementChecker(sc, swept, ser)
        swept_cases = []
        for expect, pose in self._named(_P2_EXPECT):
            if pose is None:
                continue
            c = pose.config
            rr = sw_checker.check(c.x_s, c.y_s, c.lam)
            swept_cases.append({"expect": expect, "verdict": rr.verdict,
                                "distance_mm": rr.distance / MM})  # fmt: skip
        lattice = self._lattice_sensitivity(ws, ser, tri)
        self.r["problem2"] = {
            "lattice": lattice,
            "cases": cases, "index_s": index_s, "threshold_mm": checker.threshold / MM,
            "phi_deg": sc.pose.phi / DEG, "reps": reps, "swept": swept_cases,
            "tripod_voxels": tri.count, "serial_voxels": ser.count,
        }  # fmt: skip
        self.v["problem2"] = (checker, tri)

    def _lattice_sensitivity(self, ws, ser, tri) -> dict:
        """Condition (56) on tripod areas recomputed on frame-1 lattices shifted by random
        fractions of δ (the first unshifted; the serial area and the frame-0 lattice kept),
        beside the certified verdict (:mod:`coverings.placement_proof`, lattice-free): the
        verdicts per placement and, for Fig. 13c, how many shared voxels decide it."""
        from coverings.placement import PlacementChecker
        from coverings.placement_proof import PlacementProver
        from coverings.workspace import certified_tripod_area
        from kinematics.tripod import frame1_transform

        sc = self.scene
        tp = sc.tripod
        rot, t = frame1_transform(sc.pose.phi, tp.base_offset_x, tp.base_offset_y)
        rng = np.random.default_rng(16)
        poses = [(e, p.config) for e, p in self._named(_P2_EXPECT) if p is not None]
        verdicts: dict[str, list[str]] = {e: [] for e, _ in poses}
        offsets = []
        for k in range(self.settings.lattice_shifts):
            off = np.zeros(3) if k == 0 else rng.random(3) * sc.covering.delta
            area = certified_tripod_area(sc, ws.paving, offset=off)
            chk = PlacementChecker(sc, area.transformed(rot, t + rot @ off, frame="frame0"), ser)
            for e, c in poses:
                verdicts[e].append(chk.check(c.x_s, c.y_s, c.lam).verdict)
            offsets.append((off / MM).round(3).tolist())
        prover = PlacementProver(sc, ws.area_inner | ws.area_boundary, ser, phi=sc.pose.phi)
        checker = PlacementChecker(sc, tri, ser)
        out: dict[str, Any] = {"offsets_mm": offsets, "cases": {}}
        for e, c in poses:
            shared = (checker.serial_voxels(c.x_s, c.y_s, c.lam) & tri).count
            v = verdicts[e]
            out["cases"][e] = {
                "verdicts": v, "counts": {x: v.count(x) for x in _P2_EXPECT},
                "shared_voxels": shared, "certified": prover.prove(c.x_s, c.y_s, c.lam).verdict,
            }  # fmt: skip
        return out

    def _rows_problem2(self) -> list[Row]:
        p2 = self.r["problem2"]
        rows = []
        for k, c in enumerate(p2["cases"]):
            rid = f"9{'abc'[k]}"
            if c.get("name") is None:
                rows.append(Row(rid, f"Problem 2, {c['expect']} case", _P2_PAPER[c["expect"]],
                                "no such named pose in the scene", [], "n/a", ""))  # fmt: skip
                continue
            ours = (f"Δ = {c['distance_mm']:.1f} mm → {c['verdict']} (threshold "
                    f"D_link + √2δ = {p2['threshold_mm']:.1f} mm)")  # fmt: skip
            note = "As row 9a."
            if k == 0:
                note = (f"Possible voxels of the tripod's area at the problem-1 tilt φ = "
                        f"{p2['phi_deg']:g}° (scene constraints: det J < 0, joint angles "
                        "10°-170°) against the serial arm's area; with the φ-swept area the "
                        "three placements cannot all be reproduced together with problem 1 "
                        "(row 9s).")  # fmt: skip
            rows.append(Row(
                rid, f"Problem 2: {c['name']} (x_s = {c['x_mm']:g}, y_s = {c['y_mm']:g} mm, "
                f"λ = {c['lambda_deg']:g}°)", _P2_PAPER[c["expect"]], ours, [],
                "agrees" if c["agrees"] else "differs", note, dict(c),
            ))  # fmt: skip
        lat = p2.get("lattice", {}).get("cases", {})
        if "intersect" in lat:
            c = lat["intersect"]
            n = len(c["verdicts"])
            cnt = ", ".join(f"{c['counts'][x]} {x}" for x in _P2_EXPECT)
            rows.append(Row(
                "9l", "Problem 2, Fig. 13c under shifted lattices (extra)", _P2_PAPER["intersect"],
                f"(56) decided by {c['shared_voxels']} shared voxel(s); on {n} tripod lattices "
                f"(shifted by random fractions of δ): {cnt}; certified: {c['certified']}",
                [], "agrees" if c["counts"]["intersect"] == n else "partly agrees",
                "Condition (56) on voxel sets depends on where the lattice falls (the tripod "
                "area recomputed on each shifted frame-1 lattice, the serial area kept); the "
                "certified verdict (placement --criterion certified) does not. All three "
                "placements: " + "; ".join(
                    f"{e}: {'/'.join(v['verdicts'])} (certified {v['certified']})"
                    for e, v in lat.items()) + ".",
                {"cases": lat, "offsets_mm": p2["lattice"]["offsets_mm"]},
            ))  # fmt: skip
        sw = p2["swept"]
        if sw:
            n_ok = sum(c["verdict"] == c["expect"] for c in sw)
            rows.append(Row(
                "9s", "Problem 2 with the φ-swept tripod area instead (extra)",
                "safe / possible / intersect",
                " / ".join(f"{c['verdict']} (Δ = {c['distance_mm']:.1f} mm)" for c in sw),
                [], "agrees" if n_ok == len(sw) else ("partly agrees" if n_ok else "differs"),
                "Why rows 9a-c use the area at φ = 78°: the swept area reaches further.",
                {"cases": sw},
            ))  # fmt: skip
        return rows

    def _rows_problem2_time(self) -> list[Row]:
        """Row 11: the time of one placement check."""
        r = self.r
        rows: list[Row] = []
        p2 = r["problem2"]
        allc = [c for c in p2["cases"] if c.get("name")]
        # the paper's 14 s is its case without intersections (Fig. 13a, expect "safe")
        free = [c for c in allc if c["expect"] == "safe"] or allc
        ours_s = max((c["seconds_median"] for c in free), default=float("nan"))
        mx = max((c["seconds_max"] for c in allc), default=float("nan"))
        rat = [ours_s / PAPER["p2_seconds"]] if allc else []
        rows.append(Row(
            "11", "Problem-2 time, placement without intersections (Sec. 8)", "14 s",
            f"{ours_s * 1e3:.3g} ms for the Fig. 13a placement (median of {p2['reps']}; "
            f"slowest check of all cases {mx * 1e3:.3g} ms) after indexing once in "
            f"{p2['index_s']:.3g} s",
            rat, "differs (ours faster)" if rat and rat[0] < 0.8 else ratio_verdict(rat),
            "The tripod area is indexed once by an exact distance transform; each placement "
            "is then one table look-up per serial-area point (coverings.placement). The "
            "paper iterates over pairs of boxes; a placement with intersections may stop "
            "early there, ours takes about the same time either way.",
            {"seconds": ours_s, "index_s": p2["index_s"], "paper": PAPER["p2_seconds"]},
        ))  # fmt: skip
        return rows

    def _rows_shipped(self) -> list[Row]:
        """Row 12: this run's areas against the shipped layers."""
        r = self.r
        d_mm = self.settings.delta / MM
        rows: list[Row] = []
        sh = r["shipped"]
        if sh.get("compared"):
            eq = all(sh["equal"].values())
            rel = max(d["relative"] for d in sh["diff"].values())
            parts = []
            for k, v in sh["equal"].items():
                d = sh["diff"][k]
                parts.append(f"{k}: identical" if v else (
                    f"{k}: shipped {d['shipped_voxels'][0]} + {d['shipped_voxels'][1]}, ours "
                    f"{d['ours_voxels'][0]} + {d['ours_voxels'][1]} inner + boundary voxels "
                    f"({100 * d['relative']:.2f} % of possible voxels differ)"))  # fmt: skip
            stale = [f"{k} was computed from {d['shipped_nodes']} lattice nodes, this run "
                     f"from {sh['ours_nodes']}" for k, d in sh["diff"].items()
                     if not sh["equal"][k] and k.startswith("tripod") and d["shipped_nodes"]
                     and d["shipped_nodes"] != sh["ours_nodes"]]  # fmt: skip
            ship = Row(
                "12", "Recomputed areas = shipped layers (extra)", "—", "; ".join(parts), [],
                "agrees" if eq else ("differs (slightly)" if rel < 0.01 else "differs"),
                "assets/coverings/<scene>/ against this run (scene constraints, same δ). "
                + ("; ".join(stale) + " — the shipped file predates a change of the lattice "
                   "step (its hash covers parameters, not code): recompute it with "
                   "`multirobot covering`. Rows 9a-c use this run's areas." if stale else ""),
                {"equal": sh["equal"], "diff": sh["diff"]},
            )  # fmt: skip
        else:
            why = "; ".join(sh.get("problems", {}).values()) or (
                f"δ = {d_mm:g} mm differs from the shipped layers' δ"
            )
            ship = Row("12", "Recomputed areas = shipped layers (extra)", "—",
                       "not compared", [], "n/a", why)  # fmt: skip
        rows.append(ship)
        return rows

    def _fig_problem2(self, path: Path) -> None:
        import matplotlib.pyplot as plt

        checker, tri = self.v["problem2"]
        cases = [c for c in self.r["problem2"]["cases"] if c.get("name")]
        n = max(len(cases), 1)
        fig = plt.figure(figsize=(6 * n, 11))
        from matplotlib.lines import Line2D
        from matplotlib.patches import Patch

        tpts = _subsample(tri.to_points() / MM, self.settings.scatter_points // 2, 1)
        legend = [Patch(color="tab:blue", label="tripod area", alpha=0.5),
                  Patch(color="tab:orange", label="serial area"),
                  Line2D([], [], color="k", marker="o", label="closest voxels")]  # fmt: skip
        for k, c in enumerate(cases):
            sv = checker.serial_voxels(c["x_mm"] * MM, c["y_mm"] * MM, c["lambda_deg"] * DEG)
            spts = _subsample(sv.to_points() / MM, self.settings.scatter_points // 2, 2)
            cl = np.array(c["closest_mm"])
            ax = fig.add_subplot(2, n, k + 1, projection="3d")
            ax.scatter(*tpts.T, s=_dot(len(tpts)), c="tab:blue", alpha=0.3, linewidths=0)
            ax.scatter(*spts.T, s=_dot(len(spts)), c="tab:orange", alpha=0.5, linewidths=0)
            ax.plot(*cl.T, "k-o", ms=4, lw=2)
            _equal3d(ax, np.concatenate([tpts, spts]))
            _labels3d(ax, "frame 0")
            ax.set_title(f"{c['name']}\nΔ = {c['distance_mm']:.1f} mm → {c['verdict']}",
                         fontsize=9)  # fmt: skip
            ax.legend(handles=legend, loc="upper left", fontsize=7)
            ax2 = fig.add_subplot(2, n, n + k + 1)
            ax2.scatter(tpts[:, 0], tpts[:, 1], s=3, c="tab:blue", alpha=0.3, linewidths=0)
            ax2.scatter(spts[:, 0], spts[:, 1], s=3, c="tab:orange", alpha=0.6, linewidths=0)
            ax2.plot(cl[:, 0], cl[:, 1], "k-o", ms=4, lw=2)
            ax2.plot([c["x_mm"]], [c["y_mm"]], "k^", ms=8)
            ax2.set_aspect("equal")
            ax2.set_xlabel("x0 [mm]")
            ax2.set_ylabel("y0 [mm]")
            ax2.set_title("top view (▲ = serial base A')", fontsize=9)
            ax2.grid(alpha=0.3)
        fig.suptitle(f"Fig. 13-like: technological areas, tripod at φ = "
                     f"{self.r['problem2']['phi_deg']:g}° (possible voxels); δ = "
                     f"{self.settings.delta / MM:g} mm")  # fmt: skip
        fig.tight_layout(rect=(0, 0, 1, 0.95))
        fig.savefig(path, dpi=100)
        plt.close(fig)
