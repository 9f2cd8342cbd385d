"""The report of a run: ``REPORT.md`` (table, pictures, details) and ``results.json``."""

from __future__ import annotations

import dataclasses
import json
import platform
import time
from pathlib import Path

from kinematics.params import MM

from .settings import FIGURES, _cell, _pairs_text, _plain, fmt_ratio, paper_pair
from .state import RunState


class ReportWriter(RunState):
    """Writes the rows and results of a finished run."""

    def write(self, out: Path) -> Path:
        """REPORT.md and results.json into ``out`` (pictures are written by the run)."""
        out.mkdir(parents=True, exist_ok=True)
        rows = self.rows
        s = self.settings
        sc = self.scene
        lines = [
            "# Reproduction of Behera et al., Appl. Sci. 2021, 11, 4961 (Sections 6-8)",
            "",
            f"Scene `{sc.name}`, δ = {s.delta / MM:g} mm"
            f"{' (--quick)' if s.quick else ''}, computed by `multirobot reproduce` on "
            f"{time.strftime('%Y-%m-%d %H:%M')} in {self.timings.get('total', 0):.0f} s "
            f"({platform.machine()}, {self.r['speed']['threads']} numba threads). "
            "Volumes in ×10⁶ mm³ (see row 1 on the paper's unit), areas in mm². "
            "*Certain* = voxels that contain a proven reachable point; *possible* = a "
            "guaranteed outer approximation. Ratio = ours / paper (certain, possible).",
            "",
            "| # | Result | Paper | Ours | Ratio ours/paper | Verdict | Note |",
            "|---|---|---|---|---|---|---|",
        ]
        for r in rows:
            ratio = " / ".join(fmt_ratio(x) for x in r.ratio) if r.ratio else "—"
            cells = [r.id, r.result, r.paper, r.ours, ratio, r.verdict, r.note.strip()]
            lines.append("| " + " | ".join(_cell(c) for c in cells) + " |")
        lines += ["", "## Pictures", ""]
        captions = {
            "fig06": "Fig. 6: workspace at ±90° and ±95° (rows 1, 2)",
            "fig08": "Fig. 8: det J < 0 and det J > 0 (rows 3, 3p)",
            "fig09": "Fig. 9: φ-swept workspace and technological area (rows 4, 5)",
            "fig11": "Fig. 11: serial arm workspace and technological area (row 6)",
            "fig12": "Fig. 12: problem 1, colliding links red (rows 8a-c)",
            "fig13": "Fig. 13: problem 2 placements and the closest voxels (rows 9a-c)",
        }
        for key, name in FIGURES.items():
            if name in self.files:
                lines += [f"### {captions[key]}", "", f"![{captions[key]}]({name})", ""]
        lines += self._details()
        report = out / "REPORT.md"
        report.write_text("\n".join(lines) + "\n", encoding="utf-8")
        data = {
            "scene": sc.name, "delta_mm": s.delta / MM, "quick": s.quick,
            "timings_s": self.timings, "files": ["REPORT.md", "results.json", *self.files],
            "rows": [dataclasses.asdict(r) for r in rows], "results": self.r,
        }  # fmt: skip
        (out / "results.json").write_text(
            json.dumps(_plain(data), indent=1, ensure_ascii=False, allow_nan=False) + "\n",
            encoding="utf-8",
        )
        return report

    def _details(self) -> list[str]:
        r = self.r
        out = ["## Details", ""]
        out += ["### Link intersections per pair (rows 7a-7bt)", "",
                "| ψ, θ | link set | nodes | colliding nodes | pairs (ours = paper) |",
                "|---|---|---|---|---|"]  # fmt: skip
        for lim in (90, 95):
            for key, label in (("links", "paper's (tripod-links)"),
                               ("links_turntable", "with turntable (tripod)")):  # fmt: skip
                st = r[f"ws{lim}"][key]
                pairs = ", ".join(f"{k} = {paper_pair(k)}: {v}" for k, v in st["pairs"].items())
                out.append(f"| ±{lim}° | {label} | {st['nodes']} | {st['colliding_nodes']} | "
                           f"{pairs or 'none'} |")  # fmt: skip
        out += ["", f"### Link diameter scan (row 7d, δ = {self.settings.diag_delta / MM:g} mm)",
                "", "| D_link [mm] | colliding nodes ±90° | ±95° | pairs at ±95° |",
                "|---|---|---|---|"]  # fmt: skip
        for d in r["diameters"]:
            out.append(
                f"| {d['diameter_mm']:g} | {d['lim90']['colliding_nodes']} | "
                f"{d['lim95']['colliding_nodes']} | {_pairs_text(d['lim95']['pairs'])} |"
            )
        out += ["", "### Onset scan (row 7o)", "", "| ψ, θ | nodes | colliding nodes | pairs |",
                "|---|---|---|---|"]  # fmt: skip
        for o in r["onset"]:
            out.append(f"| ±{o['limit_deg']:g}° | {o['nodes']} | {o['colliding_nodes']} | "
                       f"{_pairs_text(o['pairs'])} |")  # fmt: skip
        out += ["", "### z range of the covering box (row 1z)", "",
                "| z range [mm] | certain | possible [×10⁶ mm³] |", "|---|---|---|",
                f"| {self._zbox()} (scene) | {r['ws90']['certain']:.3f} | "
                f"{r['ws90']['possible']:.3f} |"]  # fmt: skip
        for z in r["z_ranges"]:
            out.append(f"| [{z['z_mm'][0]:g}, {z['z_mm'][1]:g}] | {z['certain']:.3f} | "
                       f"{z['possible']:.3f} |")  # fmt: skip
        p2 = r["problem2"]
        out += ["", "### Problem 2 (rows 9a-c)", "",
                f"Tripod area: {p2['tripod_voxels']} voxels (frame 0, φ = {p2['phi_deg']:g}°), "
                f"serial area {p2['serial_voxels']} voxels; index built in "
                f"{p2['index_s']:.3f} s; threshold {p2['threshold_mm']:.2f} mm.", "",
                "| case | Δ [mm] | verdict | paper | closest tripod voxel [mm] | closest serial "
                "voxel [mm] | median time [ms] |", "|---|---|---|---|---|---|---|"]  # fmt: skip
        for c in p2["cases"]:
            if c.get("name"):
                out.append(f"| {c['name']} | {c['distance_mm']:.1f} | {c['verdict']} | "
                           f"{c['expect']} | {c['closest_mm'][0]} | {c['closest_mm'][1]} | "
                           f"{c['seconds_median'] * 1e3:.3f} |")  # fmt: skip
        sp = r["speed"]
        out += ["", "### Interference speed (row 10)", "",
                f"{sp['configs']} configurations uniform in the scene's ranges "
                f"({sp['colliding']} collide), {sp['pairs']} pairs, {sp['threads']} threads: "
                f"best {sp['best_s']:.3f} s, median {sp['median_s']:.3f} s over {sp['reps']} "
                f"runs → {sp['rate']:.3g} (best) / {sp['rate_median']:.3g} (median) "
                "positions/s.", ""]  # fmt: skip
        out += ["### Covering statistics", "", "| run | boxes inner / boundary | nodes | "
                "covering [s] | total [s] |", "|---|---|---|---|---|"]  # fmt: skip
        for key, label in (("ws90", "±90°, legs only"), ("ws95", "±95°, legs only"),
                           ("det_neg", "det J < 0"), ("det_pos", "det J > 0")):  # fmt: skip
            st = r[key]["stats"]
            out.append(
                f"| {label} | {st['inner_boxes']} / {st['boundary_boxes']} | "
                f"{st['nodes']} | {st['covering_s']:.1f} | {st['total_s']:.1f} |"
            )
        out += ["", "### Run time per step", "", "| step | s |", "|---|---|"]
        out += [f"| {k} | {v:.1f} |" for k, v in self.timings.items()]
        out += ["", "Not reproduced: the paper's Fig. 7 pictures of single intersecting poses "
                "(none occur with our link set at ±95°), and any figure of the paper's C++ "
                "timing hardware.", ""]  # fmt: skip
        return out
