"""Section 6 of the paper: the tripod's workspace (±90°, ±95°, other z boxes), the sign of
det J, the φ sweep and the technological area (rows 1-5), the link-intersection checks and
scans (rows 7*), and the Fig. 6, 8 and 9 pictures."""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np

from kinematics.params import DEG, MM, Scene

from .figures import _scatter3d, _section, _section_legend, _subsample
from .settings import (
    FIGURES,
    PAPER,
    Progress,
    Row,
    _area_vol,
    _pairs_text,
    _plain,
    _vol,
    _vox_vol,
    ratio_verdict,
    variant,
)
from .state import RunState


def det_sign_by_tilt(scene: Scene, n: int = 400_000, seed: int = 0) -> list[dict]:
    """Share of det J < 0 among random poses (uniform in the scene's z, ψ, θ box) that meet
    the leg limits, by platform tilt arccos(cos ψ cos θ) (supports the note on row 3)."""
    from kinematics.tripod import legs_and_jacobian

    tp = scene.tripod
    rng = np.random.default_rng(seed)
    q = np.zeros((n, 3))
    for k, (lo, hi) in enumerate((tp.z_range, tp.psi_range, tp.theta_range)):
        q[:, k] = rng.uniform(lo, hi, n)
    legs, det, _ = legs_and_jacobian(q, tp.platform_radius, tp.base_radius)
    ok = ((legs >= tp.leg_min) & (legs <= tp.leg_max)).all(axis=1)
    tilt = np.degrees(np.arccos(np.clip(np.cos(q[:, 1]) * np.cos(q[:, 2]), -1, 1)))
    out = []
    for a, b in ((0, 20), (20, 40), (40, 60), (60, 90)):
        m = ok & (tilt >= a) & (tilt < b)
        if m.any():
            out.append({"tilt_deg": [a, b], "poses": int(m.sum()),
                        "negative": float((det[m] < 0).mean())})  # fmt: skip
    return out


class WorkspaceSection(RunState):
    """Steps, rows and pictures of Section 6."""

    def _workspace(self, scene: Scene, det_sign: int, *, pairs: str = "tripod-links",
                   area: bool = False, paving=None, progress: Progress | None = None,
                   joint_angles: bool = False):  # fmt: skip
        from coverings.tripod_constraints import TripodConstraints
        from coverings.workspace import tripod_workspace
        from kinematics.model import CellModel

        cons = TripodConstraints(scene.tripod, det_sign=det_sign, joint_angles=joint_angles)
        return tripod_workspace(
            scene, cons, area=area, paving=paving, progress=progress,
            link_model=CellModel.from_scene(scene, pairs=pairs),
        )  # fmt: skip

    def _link_stats(self, ws) -> dict[str, Any]:
        st = ws.stats
        return {
            "nodes": int(st["nodes"]),
            "colliding_nodes": int(st.get("nodes_with_link_intersections", 0)),
            "pairs": dict(st.get("colliding_pairs", {})),
        }

    def step_workspace(self, progress: Progress) -> None:
        """Rows 1, 2, 7: ψ, θ ∈ ±90° and ±95°, legs only (det_sign 0, no joint angles), with
        the paper's link set and with the turntable."""
        for k, lim in enumerate((90, 95)):
            sc = variant(self.scene, limit_deg=lim)

            def p(f, m, k=k, lim=lim):
                progress((2 * k + 0.8 * f) / 4, f"±{lim}°: {m}")

            ws = self._workspace(sc, 0, progress=p)
            cert, poss = _vol(ws)
            lo, hi = ws.inner.bounds()
            self.r[f"ws{lim}"] = {
                "certain": cert, "possible": poss,
                "extent_mm": ((hi - lo) / MM).round(0).tolist(),
                "links": self._link_stats(ws), "stats": _plain(ws.stats),
            }  # fmt: skip
            self.v[f"ws{lim}"] = (ws.inner, ws.boundary)
            progress((2 * k + 1) / 4, f"±{lim}° with the turntable")
            wt = self._workspace(sc, 0, pairs="tripod", paving=ws.paving)
            self.r[f"ws{lim}"]["links_turntable"] = self._link_stats(wt)
            self.r[f"ws{lim}"]["certain_turntable"] = _vol(wt)[0]

    def step_z_ranges(self, progress: Progress) -> None:
        """Extra row: how the ±90° volume depends on the z range of the covering box."""
        out = []
        n = len(self.settings.z_ranges_mm)
        for k, z in enumerate(self.settings.z_ranges_mm):
            progress(k / n, f"z ∈ [{z[0]:g}, {z[1]:g}] mm")
            sc = variant(self.scene, limit_deg=90, z_mm=z)
            cert, poss = _vol(self._workspace(sc, 0))
            out.append({"z_mm": list(z), "certain": cert, "possible": poss})
        self.r["z_ranges"] = out

    def step_det_sweep(self, progress: Progress) -> None:
        """Rows 3-5: det J < 0 (with the technological area), det J > 0, the φ sweep."""
        from coverings.layers import phi_values, sweep_certain, sweep_possible

        sc = self.scene
        neg = self._workspace(sc, -1, area=True, progress=lambda f, m: progress(0.5 * f, m))
        progress(0.5, "det J > 0")
        pos = self._workspace(sc, +1, progress=lambda f, m: progress(0.5 + 0.3 * f, m))
        self.r["det_neg"] = dict(zip(("certain", "possible"), _vol(neg), strict=True))
        self.r["det_neg"]["stats"] = _plain(neg.stats)
        self.r["det_pos"] = dict(zip(("certain", "possible"), _vol(pos), strict=True))
        self.r["det_pos"]["stats"] = _plain(pos.stats)
        self.v["det_neg"] = (neg.inner, neg.boundary)
        self.v["det_pos"] = (pos.inner, pos.boundary)
        self.r["det_union_certain"] = _vox_vol(neg.inner | pos.inner)
        self.r["det_by_tilt"] = det_sign_by_tilt(sc)
        progress(0.8, "φ sweep of the workspace")
        w_in = sweep_certain(sc, neg.inner_points)
        w_poss = sweep_possible(sc, neg.inner | neg.boundary) | w_in
        w_samp = sweep_possible(sc, neg.inner | neg.boundary, mode="sampled") | w_in
        progress(0.9, "φ sweep of the technological area")
        a_in = sweep_certain(sc, neg.area_points)
        a_poss = sweep_possible(sc, neg.area_inner | neg.area_boundary) | a_in
        phis = phi_values(sc)
        self.r["swept"] = {
            "certain": _vox_vol(w_in), "possible": _vox_vol(w_poss),
            "possible_sampled": _vox_vol(w_samp),
            "phi_deg": [float(phis[0] / DEG), float(phis[-1] / DEG), len(phis)],
        }  # fmt: skip
        ac, ap = _area_vol(neg)
        self.r["area"] = {"certain": ac, "possible": ap, "swept_certain": _vox_vol(a_in),
                          "swept_possible": _vox_vol(a_poss)}  # fmt: skip
        self.v["swept"] = (w_in, w_poss - w_in)
        self.v["area_swept"] = (a_in, a_poss - a_in)

    def step_link_scans(self, progress: Progress) -> None:
        """Diagnostics at δ = 20 mm: the ψ/θ range at which the paper's link set first
        intersects, and the link diameter for which ±90° is free but ±95° is not."""
        s = self.settings
        base = variant(self.base_scene, delta=s.diag_delta)
        n_all = len(s.onset_angles_deg) + 2 * len(s.diameters_mm)
        k = 0
        onset = []
        for lim in s.onset_angles_deg:
            progress(k / n_all, f"±{lim:g}°")
            k += 1
            ws = self._workspace(variant(base, limit_deg=lim), 0)
            st = self._link_stats(ws)
            onset.append({"limit_deg": lim, **st})
            if st["colliding_nodes"]:
                break
        self.r["onset"] = onset
        pavings: dict[int, Any] = {}
        diam = []
        for d in s.diameters_mm:
            row: dict[str, Any] = {"diameter_mm": d}
            for lim in (90, 95):
                progress(k / n_all, f"D = {d:g} mm, ±{lim}°")
                k += 1
                sc = variant(base, limit_deg=lim, diameter_mm=d)
                ws = self._workspace(sc, 0, paving=pavings.get(lim))
                pavings[lim] = ws.paving
                row[f"lim{lim}"] = self._link_stats(ws)
            diam.append(row)
        self.r["diameters"] = diam

    def _rows_workspace(self) -> list[Row]:
        """Rows 1-5: the workspace volumes, det J, the φ sweep, the technological area."""
        r = self.r
        d_mm = self.settings.delta / MM
        rows: list[Row] = []
        w90, w95 = r["ws90"], r["ws95"]
        ext = " × ".join(f"{v:.0f}" for v in w90["extent_mm"])
        unit = (
            f"Unit: the paper prints ×10⁻⁶ m³ = cm³ (6.48 cm³ is a 19 mm cube), impossible "
            f"for a workspace of {ext} mm (ours); its numbers fit ×10⁶ mm³ (= ×10⁻³ m³), "
            f"the reading used for every ratio. "
        )
        common = (
            f"Certain = voxels holding a proven reachable O', possible = guaranteed outer "
            f"enclosure, δ = {d_mm:g} mm; the paper maps lattice nodes of its boxes, which "
            f"lies between the two. z box {self._zbox()} mm (the paper never gives it). "
        )
        rat = [w90["certain"] / PAPER["ws90"], w90["possible"] / PAPER["ws90"]]
        rows.append(Row(
            "1", "Workspace volume, ψ, θ ∈ ±90°, legs only (Sec. 6, Fig. 6a)",
            "6.48 ×10⁻⁶ m³ as printed; read 6.48 ×10⁶ mm³",
            f"certain {w90['certain']:.2f}, possible {w90['possible']:.2f} ×10⁶ mm³",
            rat, ratio_verdict(rat),
            unit + common + "Constraints: leg lengths only (det_sign 0, no joint-angle "
            "limits: the paper adds det J later and never gives joint-angle limits); "
            "paper's link set checked at the nodes (no intersections).",
            {"certain": w90["certain"], "possible": w90["possible"], "paper": PAPER["ws90"]},
        ))  # fmt: skip
        zr = r["z_ranges"]
        ztxt = "; ".join(f"z ∈ [{z['z_mm'][0]:g}, {z['z_mm'][1]:g}]: {z['certain']:.2f} / "
                         f"{z['possible']:.2f}" for z in zr)  # fmt: skip
        zrat = [v / PAPER["ws90"] for z in zr for v in (z["certain"], z["possible"])]
        zbest = min(zr, key=lambda z: abs(math.log(z["certain"] / PAPER["ws90"])))
        rows.append(Row(
            "1z", "Row 1 with other z ranges of the covering box (extra)",
            "6.48 ×10⁶ mm³ (z range not given)",
            ztxt + " ×10⁶ mm³ (certain / possible)", zrat, ratio_verdict(zrat),
            "The box B of Sec. 5 must include every pose; ours, z ∈ "
            f"{self._zbox()} mm, does. A smaller box cuts the volume: closest to the paper is "
            f"z ∈ [{zbest['z_mm'][0]:g}, {zbest['z_mm'][1]:g}] mm (certain ×"
            f"{zbest['certain'] / PAPER['ws90']:.2f}), so the paper's figure is consistent "
            "with a z box narrower than the feasible range.",
            {"ranges": zr},
        ))  # fmt: skip
        rat = [w95["certain"] / PAPER["ws95"], w95["possible"] / PAPER["ws95"]]
        rows.append(Row(
            "2", "Workspace volume, ψ, θ ∈ ±95° (Fig. 6b)", "6.59 ×10⁶ mm³ (read as row 1)",
            f"certain {w95['certain']:.2f}, possible {w95['possible']:.2f} ×10⁶ mm³",
            rat, ratio_verdict(rat), "As row 1.",
            {"certain": w95["certain"], "possible": w95["possible"], "paper": PAPER["ws95"]},
        ))  # fmt: skip
        inc_c = 100 * (w95["certain"] / w90["certain"] - 1)
        inc_p = 100 * (w95["possible"] / w90["possible"] - 1)
        inc_paper = 100 * (PAPER["ws95"] / PAPER["ws90"] - 1)
        rat = [inc_c / inc_paper, inc_p / inc_paper]
        small = "agrees" if abs(inc_c) < 5 and abs(inc_p) < 5 else "differs"
        rows.append(Row(
            "2i", "Relative increase ±90° → ±95°", f"+{inc_paper:.1f} %",
            f"certain {inc_c:+.1f} %, possible {inc_p:+.1f} %", rat,
            small,
            ("Both small, as the paper says ('increased insignificantly'). "
             if small == "agrees" else "Not both within ±5 %. ")
            + "The possible (outer) volume can shrink: the lattice step of the enclosures "
            "comes from a bound on ∂α/∂(ψ, θ) over the angle range, which is smaller for "
            "±95°, so that enclosure is finer.",
            {"certain_pct": inc_c, "possible_pct": inc_p, "paper_pct": inc_paper},
        ))  # fmt: skip
        dn, dp = r["det_neg"], r["det_pos"]
        tilt_txt = "share of random leg-feasible poses with det J < 0 by tilt " + ", ".join(
            f"{b['tilt_deg'][0]:g}-{b['tilt_deg'][1]:g}°: {100 * b['negative']:.0f} %"
            for b in r["det_by_tilt"]
        )
        rat = [dn["certain"] / PAPER["det_neg"], dn["possible"] / PAPER["det_neg"]]
        rows.append(Row(
            "3", "Workspace with det J < 0, ±90° (Sec. 6, Fig. 8)", "5.71 ×10⁶ mm³",
            f"certain {dn['certain']:.2f}, possible {dn['possible']:.2f} ×10⁶ mm³",
            rat, ratio_verdict(rat),
            "det J is the analytic determinant of ∂(l1,l2,l3)/∂(z,θ,ψ) (columns (z, θ, ψ) "
            "so that the home pose has det J < 0 as the paper's Fig. 8 says; see "
            "kinematics/tripod.py::jacobian_rows, and det_k for its closed form, which the "
            "covering evaluates). det J < 0 holds only at small platform "
            f"tilts ({tilt_txt}), so our reduction from row 1 is much larger than the "
            f"paper's (row 3r). The gap between certain and possible comes from the boxes "
            f"left undecided along det J = 0 and the other bounds: "
            f"{dn['stats']['boundary_boxes']} boundary vs {dn['stats']['inner_boxes']} inner.",
            {"certain": dn["certain"], "possible": dn["possible"], "paper": PAPER["det_neg"]},
        ))  # fmt: skip
        red_c = 100 * (dn["certain"] / w90["certain"] - 1)
        red_p = 100 * (dn["possible"] / w90["possible"] - 1)
        red_paper = 100 * (PAPER["det_neg"] / PAPER["ws90"] - 1)
        rat = [red_c / red_paper, red_p / red_paper]
        rows.append(Row(
            "3r", "Change from adding det J < 0 (row 1 → row 3)", f"{red_paper:.1f} %",
            f"certain {red_c:+.1f} %, possible {red_p:+.1f} %", rat, ratio_verdict(rat),
            "Our det J < 0 branch is the small-tilt one around the home pose; the paper's "
            "'inner part' seems to cover almost all of its workspace. Its det convention "
            "(printed entry of eq. 27) cannot be checked further.",
            {"certain_pct": red_c, "possible_pct": red_p, "paper_pct": red_paper},
        ))  # fmt: skip
        rows.append(Row(
            "3p", "Workspace with det J > 0 (Fig. 8a)", "picture only",
            f"certain {dp['certain']:.2f}, possible {dp['possible']:.2f} ×10⁶ mm³", [],
            "no paper number",
            f"Certain sets of rows 3 and 3p together: {r['det_union_certain']:.2f} vs row 1 "
            f"{w90['certain']:.2f} (they differ only near det J = 0). Pictures: "
            f"{FIGURES['fig08']} (det < 0 is the central, upper part; det > 0 the tilted rim).",
            {"certain": dp["certain"], "possible": dp["possible"]},
        ))  # fmt: skip
        sw = r["swept"]
        rat = [sw["certain"] / PAPER["swept"], sw["possible_sampled"] / PAPER["swept"]]
        rows.append(Row(
            "4", "Workspace swept over φ = 0°-90°, step 2°, det J < 0 (Fig. 9a)",
            "62.04 ×10⁶ mm³",
            f"certain {sw['certain']:.2f}, possible {sw['possible_sampled']:.2f} ×10⁶ mm³ "
            f"(2° steps; continuous φ: possible {sw['possible']:.2f})",
            rat, ratio_verdict(rat),
            f"Union of the {sw['phi_deg'][2]} tilted copies of row 3's sets (frame 0; tilt "
            f"axis offset x0 = {self.scene.tripod.base_offset_x / MM:g} mm, our choice: the "
            "paper gives none); the ratio uses the sampled sweep, as the paper's. The "
            "certified possible set encloses every φ of the range (README note 14).",
            {"certain": sw["certain"], "possible": sw["possible"],
             "possible_sampled": sw["possible_sampled"], "paper": PAPER["swept"]},
        ))  # fmt: skip
        g_c = sw["certain"] / dn["certain"]
        g_p = sw["possible_sampled"] / dn["possible"]
        g_paper = PAPER["swept"] / PAPER["det_neg"]
        rat = [g_c / g_paper, g_p / g_paper]
        rows.append(Row(
            "4g", "Gain of the φ sweep (row 4 / row 3)", f"{g_paper:.2f}",
            f"certain {g_c:.2f}, possible {g_p:.2f}", rat, ratio_verdict(rat),
            "Depends on the shape of the unswept set and on where the tilt axis is.",
            {"certain": g_c, "possible": g_p, "paper": g_paper},
        ))  # fmt: skip
        ar = r["area"]
        rows.append(Row(
            "5", "Technological area of the tripod, det J < 0 (Fig. 9b)", "picture only",
            f"at fixed φ: certain {ar['certain']:.2f}, possible {ar['possible']:.2f}; "
            f"swept over φ: certain {ar['swept_certain']:.2f}, possible "
            f"{ar['swept_possible']:.2f} ×10⁶ mm³", [], "no paper number",
            "Certain: points of the legs, platform edges, base edges and tool axis (at "
            "δ/2) of proven intersection-free nodes; possible: interval enclosures of every "
            "link over every inner and boundary box, swept over the continuous φ range (a "
            "guaranteed outer set, README). The turntable is a box, not a link, and is not "
            f"part of it. Picture: {FIGURES['fig09']}.",
            dict(ar),
        ))  # fmt: skip
        return rows

    def _rows_links(self) -> list[Row]:
        r = self.r
        rows = []
        paper_txt = {90: "none", 95: "some: OO'–D3E3, D1D2–E2E3, OO'–D2E2 (Fig. 7)"}
        cap = 100000
        for lim in (90, 95):
            w = r[f"ws{lim}"]
            for key, label in (
                ("links", "paper's link set"),
                ("links_turntable", "with the turntable"),
            ):
                st = w[key]
                n = st["colliding_nodes"]
                expect_any = lim == 95
                agree = (n > 0) == expect_any
                if key == "links_turntable":
                    verdict = "n/a"
                else:
                    verdict = "agrees" if agree else "differs"
                note = ""
                if key == "links":
                    note = (
                        "Legs, platform edges, base edges, tool (CellModel pairs "
                        "'tripod-links'), D_link = "
                        f"{self.scene.tripod.link_diameter / MM:g} mm (our choice, not in "
                        "the paper); adjacent pairs excluded (covered by eq. 29). "
                    )
                    if lim == 95 and not n:
                        note += ("With 30 mm links the paper's link set is free up to the "
                                 "onset range (row 7o); with thicker links ±90° stays free and "
                                 "±95° is not (row 7d).")  # fmt: skip
                else:
                    note = (
                        "The paper's Fig. 7 has no turntable; ours is a "
                        f"{self.scene.turntable.thickness / MM:g} mm plate under z1 = 0 (our "
                        f"choice), and our z box {self._zbox()} mm starts at the base plane, "
                        "so platforms and tools near the base plane hit it. "
                    )
                if n > cap:
                    note += f"Per-pair counts cover the first {cap} colliding nodes."
                rows.append(Row(
                    f"7{'ab'[lim == 95]}{'' if key == 'links' else 't'}",
                    f"Link intersections, ±{lim}°, {label} (Sec. 6)",
                    paper_txt[lim] if key == "links" else "— (no turntable in Fig. 7)",
                    f"{n} of {st['nodes']} nodes; pairs: {_pairs_text(st['pairs'])}",
                    [], verdict, note, dict(st),
                ))  # fmt: skip
        on = r["onset"]
        last = on[-1]
        s = self.settings
        if last["colliding_nodes"]:
            txt = (f"first at ±{last['limit_deg']:g}° ({last['colliding_nodes']} nodes: "
                   f"{_pairs_text(last['pairs'])}); free at ±"
                   + ", ±".join(f"{o['limit_deg']:g}" for o in on[:-1]) + "°")  # fmt: skip
        else:
            txt = f"none up to ±{last['limit_deg']:g}°"
        rows.append(Row(
            "7o", "Onset of link intersections, paper's link set, 30 mm links (extra)",
            "just above ±90°", txt, [], "differs" if not on[0]["colliding_nodes"] else "agrees",
            f"Scan at δ = {s.diag_delta / MM:g} mm (lattice nodes of that covering).",
            {"scan": on},
        ))  # fmt: skip
        good = [d for d in r["diameters"] if not d["lim90"]["colliding_nodes"]
                and d["lim95"]["colliding_nodes"]]  # fmt: skip
        scan = "; ".join(f"{d['diameter_mm']:g} mm: {d['lim90']['colliding_nodes']} / "
                         f"{d['lim95']['colliding_nodes']}" for d in r["diameters"])  # fmt: skip
        if good:
            g = good[0]
            txt = (
                "±90° free and ±95° not for D_link = "
                + ", ".join(f"{d['diameter_mm']:g}" for d in good)
                + f" mm (at {g['diameter_mm']:g} mm: {_pairs_text(g['lim95']['pairs'])})"
            )
            verdict = "partly agrees"
        else:
            txt = "no scanned diameter gives 'free at ±90°, not at ±95°'"
            verdict = "differs"
        rows.append(Row(
            "7d", "Link diameter making ±90° free and ±95° not (extra)",
            "none at ±90°, some at ±95°", txt, [], verdict,
            f"Colliding nodes ±90° / ±95° per D_link: {scan} (δ = {s.diag_delta / MM:g} mm). "
            "Our pairs at the onset involve the tool OO' (as the paper's OO'–D3E3), but "
            "D1D2–E2E3 does not appear.",
            {"scan": r["diameters"]},
        ))  # fmt: skip
        return rows

    def _fig_workspace(self, path: Path) -> None:
        self._pair_figure(
            path, [("ws90", "ψ, θ ∈ ±90°"), ("ws95", "ψ, θ ∈ ±95°")], "frame 1",
            "Fig. 6-like: tripod workspace (O'), legs only",
        )  # fmt: skip

    def _fig_det(self, path: Path) -> None:
        self._pair_figure(
            path, [("det_neg", "det J < 0"), ("det_pos", "det J > 0")], "frame 1",
            "Fig. 8-like: workspace split by the sign of det J (±90°)",
        )  # fmt: skip

    def _fig_swept(self, path: Path) -> None:
        self._pair_figure(
            path, [("swept", "workspace swept over φ"),
                   ("area_swept", "technological area swept over φ")], "frame 0",
            "Fig. 9-like: φ = 0°-90° sweep, det J < 0",
        )  # fmt: skip

    def _pair_figure(self, path: Path, items, frame: str, title: str) -> None:
        import matplotlib.pyplot as plt

        fig = plt.figure(figsize=(16, 7))
        for k, (key, label) in enumerate(items):
            inner, boundary = self.v[key]
            ax = fig.add_subplot(1, 4, 2 * k + 1, projection="3d")
            pts = _subsample(inner.to_points() / MM, self.settings.scatter_points, k)
            _scatter3d(ax, pts, f"{label}:\ncertain voxels ({inner.count})", frame)
            ax2 = fig.add_subplot(1, 4, 2 * k + 2)
            _section(ax2, inner, boundary, f"{label}:\nsection y = 0 ({frame})")
        fig.legend(handles=_section_legend(), loc="lower center", ncol=2, fontsize=9)
        fig.suptitle(f"{title}; δ = {self.settings.delta / MM:g} mm; axes in mm")
        fig.tight_layout(rect=(0, 0.05, 1, 0.95))
        fig.savefig(path, dpi=100)
        plt.close(fig)
