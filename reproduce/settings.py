"""What a run of ``multirobot reproduce`` computes (:class:`Settings`), the paper's figures,
a row of the report's table (:class:`Row`) with its ratio verdict, our names -> the paper's,
scene variants and the small number / JSON helpers the sections share."""

from __future__ import annotations

import dataclasses
import math
import re
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from kinematics.params import DEG, MM, Scene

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


# ------------------------------------------------------------------------------ settings


@dataclass(frozen=True)
class Settings:
    """What a run computes: δ of the coverings and the sizes of the timing experiments."""

    quick: bool
    delta: float  # [m]
    speed_configs: int = 1_000_000
    speed_reps: int = 5
    placement_reps: int = 20
    lattice_shifts: int = 8  # tripod lattices of the Fig. 13 lattice check (the first unshifted)
    diag_delta: float = 20 * MM  # δ of the diagnostic scans (onset angle, link diameter)
    onset_angles_deg: tuple[float, ...] = tuple(range(95, 155, 5))
    diameters_mm: tuple[float, ...] = (30, 40, 50, 60, 70, 80, 90)
    z_ranges_mm: tuple[tuple[float, float], ...] = ((200, 700), (300, 600))
    scatter_points: int = 20000

    @classmethod
    def for_mode(cls, quick: bool) -> Settings:
        if quick:
            return cls(quick=True, delta=20 * MM, speed_reps=2, placement_reps=3, lattice_shifts=3,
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


def _vox_vol(v) -> float:
    """Volume of a voxel set [×10⁶ mm³]."""
    return v.count * v.delta**3 * 1e3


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
