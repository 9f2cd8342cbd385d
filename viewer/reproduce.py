"""``multirobot reproduce``: recompute every result of the paper's Sections 6-8 from a scene
and compare it with the paper's figure.

Writes into one directory:

* ``REPORT.md`` — a table (the paper's figure, ours, the ratio ours/paper, a verdict and a
  note on why they differ), the pictures, and the details behind each row;
* ``results.json`` — the same rows, machine-readable (numbers in the units of the table);
* ``fig06_workspace.png``, ``fig08_det_sign.png``, ``fig09_swept.png``, ``fig11_serial.png``,
  ``fig12_problem1.png``, ``fig13_problem2.png`` — pictures like the paper's figures (axes
  in mm).

Everything is computed by the packages (:mod:`coverings`, :mod:`kinematics`); this module
only chooses the parameters of each experiment, times them and writes the report.
``--quick`` runs at δ = 20 mm with fewer timing repetitions (for tests and a first look).
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import logging
import math
import platform
import re
import statistics
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from kinematics.params import DEG, MM, Scene

log = logging.getLogger(__name__)

Progress = Callable[[float, str], None]

#: The verdict column starts with one of these words.
VERDICTS = ("agrees", "partly agrees", "same order", "differs", "no paper number", "n/a")

#: The paper's figures (Sections 6-8), in the units of the report (volumes ×10⁶ mm³).
PAPER = {
    "ws90": 6.48,
    "ws95": 6.59,
    "det_neg": 5.71,
    "swept": 62.04,
    "p1_rate": 1e6,  # positions / s
    "p2_seconds": 14.0,  # s, the placement without intersections
}

FIGURES = {
    "fig06": "fig06_workspace.png",
    "fig08": "fig08_det_sign.png",
    "fig09": "fig09_swept.png",
    "fig11": "fig11_serial.png",
    "fig12": "fig12_problem1.png",
    "fig13": "fig13_problem2.png",
}

_P1_EXPECT = ("links", "free", "turntable")
_P2_EXPECT = ("safe", "possible", "intersect")
_P1_PAPER = {
    "links": "links of the two manipulators intersect (Fig. 12a)",
    "free": "no intersection (Fig. 12b)",
    "turntable": "serial link hits the turntable (Fig. 12c)",
}
_P2_PAPER = {
    "safe": "no intersection (Fig. 13a)",
    "possible": "areas apart, (56) not met: collision possible (Fig. 13b)",
    "intersect": "technological areas intersect (Fig. 13c)",
}


# ------------------------------------------------------------------------------ settings


@dataclass(frozen=True)
class Settings:
    """What a run computes: δ of the coverings and the sizes of the timing experiments."""

    quick: bool
    delta: float  # [m]
    speed_configs: int = 1_000_000
    speed_reps: int = 5
    placement_reps: int = 20
    diag_delta: float = 20 * MM  # δ of the diagnostic scans (onset angle, link diameter)
    onset_angles_deg: tuple[float, ...] = tuple(range(95, 155, 5))
    diameters_mm: tuple[float, ...] = (30, 40, 50, 60, 70, 80, 90)
    z_ranges_mm: tuple[tuple[float, float], ...] = ((200, 700), (300, 600))
    scatter_points: int = 20000

    @classmethod
    def for_mode(cls, quick: bool) -> Settings:
        if quick:
            return cls(quick=True, delta=20 * MM, speed_reps=2, placement_reps=3,
                       onset_angles_deg=(95, 110, 130, 150), diameters_mm=(30, 50, 70),
                       scatter_points=8000)  # fmt: skip
        return cls(quick=False, delta=5 * MM)


# ------------------------------------------------------------------------------ rows


@dataclass
class Row:
    """One line of the report's table."""

    id: str
    result: str
    paper: str
    ours: str
    ratio: list[float]  # ours / paper (empty when the paper gives no number)
    verdict: str
    note: str
    values: dict[str, Any] = field(default_factory=dict)


def ratio_verdict(ratios: list[float]) -> str:
    """agrees (all within ×0.8..1.25), partly agrees (some), same order (all within ×0.5..2),
    else differs."""
    if not ratios:
        return "no paper number"
    ok = [0.8 <= r <= 1.25 for r in ratios]
    if all(ok):
        return "agrees"
    if any(ok):
        return "partly agrees"
    if all(0.5 <= r <= 2.0 for r in ratios):
        return "same order"
    return "differs"


#: δ of the paper's coverings (Section 6) and of a full run
PAPER_DELTA = 5 * MM
#: rows whose numbers (and so verdicts) depend on the coverings' δ: volumes, areas, link
#: checks at the lattice nodes, problem 2 (its threshold D_link + √2·δ and the areas)
DELTA_ROWS = ("1", "1z", "2", "2i", "3", "3r", "3p", "4", "4g", "5", "6",
              "7a", "7at", "7b", "7bt", "9a", "9b", "9c", "9s")  # fmt: skip


def mark_coarse_delta(rows: list[Row], delta: float, link_diameter: float) -> list[Row]:
    """Say, in every δ-dependent row, that a δ coarser than the paper's 5 mm (``--quick``)
    moves its numbers: the note starts with why, and a verdict other than "agrees" / "no
    paper number" / "n/a" gets "(coarse δ)" — a difference there is not a finding."""
    if delta <= PAPER_DELTA * (1 + 1e-12):
        return rows
    d, d0 = delta / MM, PAPER_DELTA / MM
    thr, thr0 = (link_diameter + math.sqrt(2) * delta) / MM, (link_diameter / MM
                                                              + math.sqrt(2) * d0)  # fmt: skip
    out = []
    for r in rows:
        if r.id in DELTA_ROWS:
            if r.id.startswith("9"):
                why = (f"Coarse δ = {d:g} mm (--quick; the paper uses {d0:g} mm): the "
                       f"threshold D_link + √2δ is {thr:.1f} mm instead of {thr0:.1f} mm and "
                       "the areas are a voxel layer thicker, so the verdict can differ from "
                       "the paper's because of δ alone; run without --quick. ")  # fmt: skip
            else:
                why = (f"Coarse δ = {d:g} mm (--quick; the paper uses {d0:g} mm): certain "
                       "volumes shrink and possible ones grow by about a δ-thick boundary "
                       "layer, and the lattice is coarser, so these figures and the verdict "
                       "differ from the paper's because of δ; run without --quick. ")  # fmt: skip
            verdict = r.verdict
            if not verdict.startswith(("agrees", "no paper number", "n/a")):
                verdict += " (coarse δ)"
            r = dataclasses.replace(r, verdict=verdict, note=why + r.note)
        out.append(r)
    return out


def fmt_ratio(r: float) -> str:
    r = r + 0.0  # no "-0.00"
    return f"{r:.2f}" if abs(r) >= 0.1 or r == 0 else f"{r:.2e}"


# ------------------------------------------------------------------------------ names


_SERIAL_PAPER = {"serial1": "A'B'", "serial2": "B'C'", "serial3": "C'G"}


def paper_link(name: str) -> str:
    """Our link name -> the paper's: leg_i = D_iE_i, platform_ij = E_iE_j, base_ij = D_iD_j,
    tool = OO', serial_k = A'B' / B'C' / C'G."""
    m = re.fullmatch(r"leg(\d)", name)
    if m:
        return f"D{m[1]}E{m[1]}"
    m = re.fullmatch(r"(platform|base)(\d)(\d)", name)
    if m:
        p = "E" if m[1] == "platform" else "D"
        return f"{p}{m[2]}{p}{m[3]}"
    if name == "tool":
        return "OO'"
    return _SERIAL_PAPER.get(name, name)


def paper_pair(pair: str) -> str:
    """'base23–tool' -> "D2D3–OO'"."""
    return "–".join(paper_link(p) for p in pair.split("–"))


def _pairs_text(counts: dict[str, int], limit: int = 6) -> str:
    if not counts:
        return "none"
    items = sorted(counts.items(), key=lambda kv: -kv[1])
    txt = ", ".join(f"{paper_pair(k)} {v}" for k, v in items[:limit])
    return txt + (f", +{len(items) - limit} more" if len(items) > limit else "")


# ------------------------------------------------------------------------------ scenes


def variant(scene: Scene, *, delta: float | None = None, limit_deg: float | None = None,
            z_mm: tuple[float, float] | None = None,
            diameter_mm: float | None = None) -> Scene:  # fmt: skip
    """The scene with δ, the ψ/θ range ±limit, the z range or the tripod's link diameter
    changed."""
    tp, cov = scene.tripod, scene.covering
    if delta is not None:
        cov = dataclasses.replace(cov, delta=delta)
    if limit_deg is not None:
        a = limit_deg * DEG
        tp = dataclasses.replace(tp, psi_range=(-a, a), theta_range=(-a, a))
    if z_mm is not None:
        tp = dataclasses.replace(tp, z_range=(z_mm[0] * MM, z_mm[1] * MM))
    if diameter_mm is not None:
        tp = dataclasses.replace(tp, link_diameter=diameter_mm * MM)
    return dataclasses.replace(scene, tripod=tp, covering=cov)


def _vol(ws) -> tuple[float, float]:
    """(certain, possible) workspace volume [×10⁶ mm³]."""
    f = ws.figures()
    return f["workspace_certain_m3"] * 1e3, f["workspace_possible_m3"] * 1e3


def _area_vol(ws) -> tuple[float, float]:
    f = ws.figures()
    return f["area_certain_m3"] * 1e3, f["area_possible_m3"] * 1e3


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


def _vox_vol(v) -> float:
    """Volume of a voxel set [×10⁶ mm³]."""
    return v.count * v.delta**3 * 1e3


# ------------------------------------------------------------------------------ the run


class Reproduction:
    """Runs every experiment (:meth:`run`), then writes the report (:meth:`write`)."""

    def __init__(self, scene: Scene, settings: Settings, *, progress: Progress | None = None):
        self.base_scene = scene
        self.settings = settings
        self.scene = variant(scene, delta=settings.delta)
        self.progress = progress
        self.r: dict[str, Any] = {}  # results (plain numbers, strings)
        self.v: dict[str, Any] = {}  # voxel sets and other objects for the pictures
        self.timings: dict[str, float] = {}
        self.rows: list[Row] = []
        self.files: list[str] = []
        self.out_dir = Path("out/reproduce")  # where the pictures go (set by reproduce())

    # -------------------------------------------------------------- steps

    def steps(self) -> list[tuple[float, str, Callable[[Progress], None]]]:
        """(weight, name, function) of every step, in order (weights ~ seconds at δ = 5 mm)."""
        return [
            (50, "workspace ±90° / ±95°", self.step_workspace),
            (20, "z range of the covering box", self.step_z_ranges),
            (55, "det J sign, φ sweep, technological area", self.step_det_sweep),
            (2, "serial arm", self.step_serial),
            (15, "link-intersection scans", self.step_link_scans),
            (2, "problem 1", self.step_problem1),
            (35, "problem 2", self.step_problem2),
            (8, "interference speed", self.step_speed),
            (15, "pictures", self.step_pictures),
        ]

    def run(self) -> list[Row]:
        steps = self.steps()
        total = sum(w for w, _, _ in steps)
        done = 0.0
        t_all = time.perf_counter()
        for w, name, fn in steps:
            lo = done / total
            span = w / total

            def sub(frac: float, msg: str, lo=lo, span=span, name=name) -> None:
                if self.progress is not None:
                    self.progress(lo + span * min(max(frac, 0.0), 1.0), f"{name}: {msg}")

            sub(0.0, "start")
            t0 = time.perf_counter()
            fn(sub)
            self.timings[name] = time.perf_counter() - t0
            log.info("%s: %.1f s", name, self.timings[name])
            done += w
        self.timings["total"] = time.perf_counter() - t_all
        self.rows = mark_coarse_delta(self.build_rows(), self.settings.delta,
                                      self.scene.tripod.link_diameter)  # fmt: skip
        if self.progress is not None:
            self.progress(1.0, "done")
        return self.rows

    # -------------------------------------------------------------- Section 6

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
        progress(0.9, "φ sweep of the technological area")
        a_in = sweep_certain(sc, neg.area_points)
        a_poss = sweep_possible(sc, neg.area_inner | neg.area_boundary) | a_in
        phis = phi_values(sc)
        self.r["swept"] = {
            "certain": _vox_vol(w_in), "possible": _vox_vol(w_poss),
            "phi_deg": [float(phis[0] / DEG), float(phis[-1] / DEG), len(phis)],
        }  # fmt: skip
        ac, ap = _area_vol(neg)
        self.r["area"] = {"certain": ac, "possible": ap, "swept_certain": _vox_vol(a_in),
                          "swept_possible": _vox_vol(a_poss)}  # fmt: skip
        self.v["swept"] = (w_in, w_poss - w_in)
        self.v["area_swept"] = (a_in, a_poss - a_in)

    # -------------------------------------------------------------- Section 7

    def step_serial(self, progress: Progress) -> None:
        from coverings.serial_workspace import serial_workspace

        sw = serial_workspace(self.scene)
        f = sw.figures()
        self.r["serial"] = {k: f[k] * 1e6 for k in (
            "workspace_certain_m2", "workspace_possible_m2", "area_certain_m2",
            "area_possible_m2")}  # fmt: skip
        self.v["serial"] = sw

    # -------------------------------------------------------------- Section 6, Fig. 7 scans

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

    # -------------------------------------------------------------- Section 8

    def _named(self, expects: tuple[str, ...]):
        out = []
        for e in expects:
            p = next((p for p in self.scene.poses if p.expect == e), None)
            out.append((e, p))
        return out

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
        self.r["problem2"] = {
            "cases": cases, "index_s": index_s, "threshold_mm": checker.threshold / MM,
            "phi_deg": sc.pose.phi / DEG, "reps": reps, "swept": swept_cases,
            "tripod_voxels": tri.count, "serial_voxels": ser.count,
        }  # fmt: skip
        self.v["problem2"] = (checker, tri)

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

    # -------------------------------------------------------------- the rows

    def build_rows(self) -> list[Row]:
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
        rat = [sw["certain"] / PAPER["swept"], sw["possible"] / PAPER["swept"]]
        rows.append(Row(
            "4", "Workspace swept over φ = 0°-90°, step 2°, det J < 0 (Fig. 9a)",
            "62.04 ×10⁶ mm³",
            f"certain {sw['certain']:.2f}, possible {sw['possible']:.2f} ×10⁶ mm³",
            rat, ratio_verdict(rat),
            f"Union of the {sw['phi_deg'][2]} tilted copies of row 3's sets (frame 0; tilt "
            f"axis offset x0 = {self.scene.tripod.base_offset_x / MM:g} mm, our choice: the "
            "paper gives none).",
            {"certain": sw["certain"], "possible": sw["possible"], "paper": PAPER["swept"]},
        ))  # fmt: skip
        g_c = sw["certain"] / dn["certain"]
        g_p = sw["possible"] / dn["possible"]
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
            "Every point of the legs, platform edges, base edges and tool axis (sampled at "
            "δ/2) for the intersection-free nodes; the turntable is a box, not a link, and "
            f"is not part of it. Picture: {FIGURES['fig09']}.",
            dict(ar),
        ))  # fmt: skip
        se = r["serial"]
        rows.append(Row(
            "6", "Serial arm workspace and technological area (Sec. 7, Fig. 11)",
            "picture only",
            f"workspace certain {se['workspace_certain_m2']:.0f}, possible "
            f"{se['workspace_possible_m2']:.0f} mm²; area certain "
            f"{se['area_certain_m2']:.0f}, possible {se['area_possible_m2']:.0f} mm²",
            [], "no paper number",
            "s = (400, 265, 35) mm, θ1, θ2 ∈ [30°, 60°], θ3 ∈ [-180°, 180°], in the arm's "
            f"plane. Picture: {FIGURES['fig11']}.", dict(se),
        ))  # fmt: skip
        rows.extend(self._rows_links())
        rows.extend(self._rows_problem1())
        rows.extend(self._rows_problem2())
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

    def _zbox(self) -> str:
        z = self.scene.tripod.z_range
        return f"[{z[0] / MM:g}, {z[1] / MM:g}]"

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

    # -------------------------------------------------------------- pictures

    def step_pictures(self, progress: Progress) -> None:
        out = self.out_dir
        import matplotlib

        matplotlib.use("Agg")
        jobs = [
            ("fig06", self._fig_workspace),
            ("fig08", self._fig_det),
            ("fig09", self._fig_swept),
            ("fig11", self._fig_serial),
            ("fig12", self._fig_problem1),
            ("fig13", self._fig_problem2),
        ]
        for k, (key, fn) in enumerate(jobs):
            progress(k / len(jobs), FIGURES[key])
            path = out / FIGURES[key]
            fn(path)
            self.files.append(path.name)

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

    def _fig_serial(self, path: Path) -> None:
        import matplotlib.pyplot as plt

        sw = self.v["serial"]
        fig, axes = plt.subplots(1, 2, figsize=(12, 5.5))
        _section(axes[0], sw.inner, sw.boundary, "(a) workspace of the gripper G", y_index=0,
                 labels=("x along the arm [mm]", "z [mm]"))  # fmt: skip
        _section(axes[1], sw.area_inner, sw.area_boundary, "(b) technological area",
                 y_index=0, labels=("x along the arm [mm]", "z [mm]"))  # fmt: skip
        from matplotlib.lines import Line2D

        for ax in axes:
            ax.plot([0], [0], "k^", ms=8)
        base = Line2D([], [], color="k", marker="^", ls="", label="A' (base joint)")
        fig.legend(handles=[*_section_legend(), base], loc="lower center", ncol=3, fontsize=9)
        fig.suptitle(f"Fig. 11-like: serial arm in its plane (origin A'); δ = "
                     f"{self.settings.delta / MM:g} mm")  # fmt: skip
        fig.tight_layout(rect=(0, 0.06, 1, 0.95))
        fig.savefig(path, dpi=100)
        plt.close(fig)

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

    # -------------------------------------------------------------- the report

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


# ------------------------------------------------------------------------------ plotting


def _subsample(pts: np.ndarray, n: int, seed: int) -> np.ndarray:
    if pts.shape[0] <= n:
        return pts
    rng = np.random.default_rng(seed)
    return pts[rng.choice(pts.shape[0], n, replace=False)]


def _dot(n: int) -> float:
    """Marker size [pt²] for a scatter of n points: big enough to see, small enough to
    show shape."""
    return float(np.clip(6e4 / max(n, 1), 2.0, 25.0))


def _labels3d(ax, frame: str) -> None:
    from matplotlib.ticker import MaxNLocator

    for axis in (ax.xaxis, ax.yaxis, ax.zaxis):
        axis.set_major_locator(MaxNLocator(5))
    ax.set_xlabel(f"x [mm] ({frame})", fontsize=8)
    ax.set_ylabel("y [mm]", fontsize=8)
    ax.set_zlabel("z [mm]", fontsize=8)
    ax.tick_params(labelsize=7)


def _equal3d(ax, pts: np.ndarray) -> None:
    """Equal scale on the three axes around the points."""
    lo, hi = pts.min(axis=0), pts.max(axis=0)
    span = np.maximum(hi - lo, 1.0)
    ax.set_xlim(lo[0], lo[0] + span[0])
    ax.set_ylim(lo[1], lo[1] + span[1])
    ax.set_zlim(lo[2], lo[2] + span[2])
    ax.set_box_aspect(tuple(span))


def _scatter3d(ax, pts: np.ndarray, title: str, frame: str) -> None:
    if pts.shape[0]:
        ax.scatter(*pts.T, s=_dot(len(pts)), c=pts[:, 2], cmap="viridis", alpha=0.6,
                   linewidths=0)  # fmt: skip
        _equal3d(ax, pts)
    ax.set_title(title, fontsize=9)
    _labels3d(ax, frame)


def _section(ax, inner, boundary, title: str, *, y_index: int | None = None,
             labels=("x [mm]", "z [mm]")) -> None:  # fmt: skip
    """The voxels of the plane y = 0 (index j = 0) as an image: certain dark, boundary light."""
    from matplotlib.colors import ListedColormap

    j = 0 if y_index is None else y_index
    sets = [(boundary, 1), (inner, 2)]
    idx = [(v.to_indices(), code) for v, code in sets if v.count]
    idx = [(a[a[:, 1] == j], code) for a, code in idx]
    idx = [(a, code) for a, code in idx if a.shape[0]]
    d = inner.delta / MM
    if not idx:
        ax.set_title(title + " (empty)", fontsize=9)
        return
    allp = np.concatenate([a for a, _ in idx])
    lo = allp.min(axis=0)
    hi = allp.max(axis=0)
    img = np.zeros((hi[2] - lo[2] + 1, hi[0] - lo[0] + 1), dtype=np.int8)
    for a, code in idx:
        img[a[:, 2] - lo[2], a[:, 0] - lo[0]] = code
    ext = ((lo[0] - 0.5) * d, (hi[0] + 0.5) * d, (lo[2] - 0.5) * d, (hi[2] + 0.5) * d)
    cmap = ListedColormap(["white", "#f4a582", "#2166ac"])
    ax.imshow(img, origin="lower", extent=ext, cmap=cmap, vmin=0, vmax=2,
              interpolation="nearest")  # fmt: skip
    ax.set_aspect("equal")
    ax.set_xlabel(labels[0])
    ax.set_ylabel(labels[1])
    ax.set_title(title, fontsize=9)
    ax.grid(alpha=0.3)


def _section_legend() -> list:
    from matplotlib.patches import Patch

    return [Patch(color="#2166ac", label="certain voxels"),
            Patch(color="#f4a582", label="boundary voxels (possible − certain)")]  # fmt: skip


# ------------------------------------------------------------------------------ helpers


def _cell(v: Any) -> str:
    return str(v).replace("|", "/").replace("\n", " ")


def _plain(obj: Any) -> Any:
    """JSON-able copy: numpy scalars/arrays to Python, NaN/inf to None."""
    if isinstance(obj, dict):
        return {str(k): _plain(v) for k, v in obj.items()}
    if isinstance(obj, list | tuple):
        return [_plain(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return _plain(obj.tolist())
    if isinstance(obj, np.bool_ | bool):
        return bool(obj)
    if isinstance(obj, np.integer):
        return int(obj)
    if isinstance(obj, np.floating | float):
        f = float(obj)
        return f if math.isfinite(f) else None
    return obj


def reproduce(scene: Scene, out: str | Path, *, quick: bool = False,
              progress: Progress | None = None) -> Reproduction:  # fmt: skip
    """Run every experiment and write the report into ``out``; returns the run."""
    rep = Reproduction(scene, Settings.for_mode(quick), progress=progress)
    rep.out_dir = Path(out)
    rep.out_dir.mkdir(parents=True, exist_ok=True)
    rep.run()
    rep.write(rep.out_dir)
    return rep


# ------------------------------------------------------------------------------ CLI


def _reproduce(sub: argparse._SubParsersAction) -> None:
    """Registrar of ``multirobot reproduce`` (see :data:`commands.subcommands.REGISTRARS`)."""
    p = sub.add_parser(
        "reproduce",
        help="recompute the paper's Section 6-8 results and write REPORT.md with pictures",
    )
    p.add_argument("--scene", default=None, help="scene TOML file (default: the paper's scene)")
    p.add_argument("--out", default="out/reproduce", help="directory (default ./out/reproduce)")
    p.add_argument("--quick", action="store_true",
                   help="δ = 20 mm and fewer timing repetitions (under a minute)")  # fmt: skip
    p.add_argument("--quiet", action="store_true", help="no progress bar")

    def run(args) -> int:
        from commands.cli import _load
        from commands.subcommands import TqdmProgress

        scene = _load(args)
        bar = TqdmProgress("reproduce", disable=args.quiet)
        try:
            rep = reproduce(scene, args.out, quick=args.quick, progress=bar)
        finally:
            bar.close()
        counts: dict[str, int] = {}
        for r in rep.rows:
            key = next(v for v in sorted(VERDICTS, key=len, reverse=True)
                       if r.verdict.startswith(v))  # fmt: skip
            counts[key] = counts.get(key, 0) + 1
        summary = ", ".join(f"{k} {v}" for k, v in counts.items())
        print(f"wrote {Path(args.out) / 'REPORT.md'} ({len(rep.rows)} rows: {summary}; "  # noqa: T201
              f"{rep.timings['total']:.0f} s)")  # fmt: skip
        return 0

    p.set_defaults(func=run)
