"""Benchmark of the covering engine: the tripod's (z, ψ, θ) covering at δ against codac's
``sivia`` on the same constraints, run in a separate process (importing codac changes the
process's floating-point rounding mode).

The shared constraint set is the leg lengths (eq. 8 with eqs 1-3, 14-16): codac has no
access to our generic formulas, so they are transcribed below in codac's expression
language, and checked against ours at sample points before timing. Angles are scaled by the
scene's angle scale (metres per radian) in both engines so that "diameter < δ" means the same.
Also timed: our engine with every constraint (legs, joint angles, det J sign) and the whole
workspace pipeline (covering + end-effector voxels, certain and possible), as ratios.
"""

from __future__ import annotations

import argparse
import json
import math
import subprocess
import sys
import time

import _offpath  # noqa: F401  (first: bench/ must not shadow the packages)
import numpy as np

ANGLE = "psi_s", "theta_s"


def codac_worker(params: dict) -> dict:
    """Run codac's sivia on the leg-length constraints (in this separate process)."""
    import codac as C

    r, R, lmin, lmax, s = (params[k] for k in ("r", "R", "lmin", "lmax", "scale"))
    X = C.VectorVar(3)
    z, psi, th = X[0], X[1] / s, X[2] / s
    sp, cp, st, ct = C.sin(psi), C.cos(psi), C.sin(th), C.cos(th)
    rho = 1.0 + cp * ct  # eq. (1) as (sin α, cos α) = (sinψ sinθ, cosψ + cosθ)/(1 + cosψ cosθ)
    sa, ca = sp * st / rho, (cp + ct) / rho
    m11 = ct * ca + sp * st * sa
    m12 = sp * st * ca - ct * sa
    m21, m22 = cp * sa, cp * ca
    m31 = sp * ct * sa - st * ca
    m32 = st * sa + sp * ct * ca
    x1, y1 = 0.5 * r * (m11 - m22), -r * m21  # eqs (2)-(3)
    legs = []
    for i in range(3):
        a = 2 * math.pi * i / 3
        ux, uy = math.cos(a), math.sin(a)
        ex = x1 + r * (ux * m11 + uy * m12)
        ey = y1 + r * (ux * m21 + uy * m22)
        ez = z + r * (ux * m31 + uy * m32)
        legs.append(C.sqrt(C.sqr(ex - R * ux) + C.sqr(ey - R * uy) + C.sqr(ez)))
    f = C.AnalyticFunction([X], C.vec(*legs))
    lo, hi = params["lo"], params["hi"]
    x0 = C.IntervalVector([[lo[k], hi[k]] for k in range(3)])
    y = C.IntervalVector([[lmin, lmax]] * 3)
    # agreement check at sample points (degenerate boxes)
    agree = []
    for p in params["samples"]:
        v = f.eval(C.IntervalVector([[p[0], p[0]], [p[1], p[1]], [p[2], p[2]]]))
        agree.append([0.5 * (v[k].lb() + v[k].ub()) for k in range(3)])
    t = time.perf_counter()
    pav = C.sivia(x0, f, y, params["delta"])
    dt = time.perf_counter() - t
    inner = pav.boxes(C.PavingInOut.inner)
    bound = pav.boxes(C.PavingInOut.bound)
    return {
        "seconds": dt,
        "inner": len(inner),
        "boundary": len(bound),
        "inner_volume": float(sum(b.volume() for b in inner)),
        "boundary_volume": float(sum(b.volume() for b in bound)),
        "samples": agree,
    }


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--delta-mm", type=float, default=None, help="accuracy (scene: 5 mm)")
    ap.add_argument("--quick", action="store_true", help="δ = 20 mm")
    ap.add_argument("--no-codac", action="store_true")
    ap.add_argument("--codac-worker", action="store_true", help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.codac_worker:
        print(json.dumps(codac_worker(json.loads(sys.stdin.read()))))
        return

    import dataclasses

    from coverings.tripod_constraints import TripodConstraints
    from coverings.workspace import cover_tripod, covering_box, tripod_workspace
    from kinematics.config import load_scene
    from kinematics.params import MM
    from kinematics.tripod import legs_and_jacobian

    scene = load_scene()
    dmm = args.delta_mm or (20.0 if args.quick else scene.covering.delta / MM)
    scene = dataclasses.replace(scene, covering=dataclasses.replace(scene.covering, delta=dmm * MM))
    tp = scene.tripod
    lo, hi, scale = covering_box(scene)
    s = scene.covering.angle_scale
    delta = scene.covering.delta
    variants = {
        "legs only, natural": TripodConstraints(tp, det_sign=0, joint_angles=False, centred=()),
        "legs only, centred": TripodConstraints(tp, det_sign=0, joint_angles=False),
        "all, natural": TripodConstraints(tp, det_sign=tp.det_sign, centred=()),
        "all, centred (default)": TripodConstraints(tp, det_sign=tp.det_sign),
    }
    coarse = dataclasses.replace(scene, covering=dataclasses.replace(scene.covering, delta=0.1))
    for cons in variants.values():  # compile
        cover_tripod(coarse, cons)
    results = {}
    for name, cons in variants.items():
        best = math.inf
        for _ in range(2 if args.quick else 3):
            t = time.perf_counter()
            p = cover_tripod(scene, cons)
            best = min(best, time.perf_counter() - t)
        results[name] = (p, best)
    tripod_workspace(coarse, area=False, check_links=False)
    t = time.perf_counter()
    ws = tripod_workspace(scene, area=False, check_links=False)
    t_ws = time.perf_counter() - t
    t = time.perf_counter()
    ws_full = tripod_workspace(scene)
    t_full = time.perf_counter() - t
    print(f"tripod covering at δ = {dmm:g} mm, angles scaled by {s / MM:g} mm/rad, box "
          f"z∈[{lo[0] / MM:g},{hi[0] / MM:g}] mm, ψ,θ∈[{math.degrees(lo[1]):g},"
          f"{math.degrees(hi[1]):g}]° (best of repeats)")  # fmt: skip
    for name, (p, dt) in results.items():
        print(
            f"  ours, {name:<24} {dt:8.3f} s {p.n_inner:8d} inner {p.n_boundary:8d} "
            f"boundary {p.evaluations:9d} box evaluations"
        )
    print(
        f"  ours, workspace (covering + O' voxels certain/possible, no links): {t_ws:.3f} s "
        f"({ws.inner.count} / {ws.inner.count + ws.boundary.count} voxels)"
    )
    print(
        f"  ours, everything (+ link checks at nodes + technological area): {t_full:.3f} s "
        f"({ws_full.stats['nodes']} nodes)"
    )
    p_legs, t_legs = results["legs only, natural"]
    p_cent, t_cent = results["legs only, centred"]
    if args.no_codac:
        return
    rng = np.random.default_rng(0)
    samples = lo + (hi - lo) * rng.random((20, 3))
    params = {
        "r": tp.platform_radius, "R": tp.base_radius, "lmin": tp.leg_min, "lmax": tp.leg_max,
        "scale": s, "delta": delta, "lo": [lo[0], lo[1] * s, lo[2] * s],
        "hi": [hi[0], hi[1] * s, hi[2] * s],
        "samples": [[x[0], x[1] * s, x[2] * s] for x in samples],
    }  # fmt: skip
    proc = subprocess.run(
        [sys.executable, __file__, "--codac-worker"], input=json.dumps(params),
        capture_output=True, text=True, check=True,
    )  # fmt: skip
    res = json.loads(proc.stdout)
    ours_legs = legs_and_jacobian(samples, tp.platform_radius, tp.base_radius)[0]
    err = float(np.abs(np.array(res["samples"]) - ours_legs).max())
    print(
        f"  codac sivia, legs only:        {res['seconds']:8.3f} s {res['inner']:8d} inner "
        f"{res['boundary']:8d} boundary   (formula agreement at 20 points: {err:.1e} m)"
    )
    print(
        f"  ratio codac / ours, legs only, equal δ: natural {res['seconds'] / t_legs:.0f}x, "
        f"centred {res['seconds'] / t_cent:.0f}x"
    )
    vol_scale = s * s
    for name, p in (("natural", p_legs), ("centred", p_cent)):
        print(
            f"  volumes (z·ψ·θ scaled to m³), {name}: inner {p.volume('inner') * vol_scale:.5f}"
            f" boundary {p.volume('boundary') * vol_scale:.5f}; codac inner "
            f"{res['inner_volume']:.5f} boundary {res['boundary_volume']:.5f}"
        )


if __name__ == "__main__":
    main()
