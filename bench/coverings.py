"""Benchmark of the covering engine: the tripod's (z, ψ, θ) covering at δ against codac's
``sivia`` on the same constraints, run in a separate process (importing codac changes the
process's floating-point rounding mode).

Two constraint sets are shared: the leg lengths (eq. 8 with eqs 1-3, 14-16) and all of them
(legs, joint angles eq. 29, sign of det J): codac has no access to our generic formulas, so
the closed forms we evaluate (``kinematics.tripod.leg_plane``, ``leg_length``,
``joint_angle_cosines``, ``det_k``) are transcribed below in codac's expression language,
and checked against ours at sample points before timing (``--codac-matrix-form`` also times
the leg lengths written through the rotation matrix, the paper's way). Angles are scaled by the
scene's angle scale (metres per radian) in both engines so that "diameter < δ" means the same.
Also timed: our engine with every constraint (legs, joint angles, det J sign) and the whole
workspace pipeline (covering + end-effector voxels, certain and possible), as ratios.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import subprocess
import sys
import time

import _offpath  # noqa: F401  (first: bench/ must not shadow the packages)
import numpy as np

ANGLE = "psi_s", "theta_s"


def _codac_constraints(C, X, p: dict, which: str):
    """codac expressions of our constraint functions: the leg lengths (``which`` = "legs"),
    + the joint-angle cosines and sign·det K ("all"), transcribed from the closed forms of
    kinematics.tripod (leg_plane, leg_length, joint_angle_cosines, det_k); "legs-matrix":
    the leg lengths through the rotation matrix M and O of eqs (1)-(6), (10)-(12) instead."""
    r, R, s = p["r"], p["R"], p["scale"]
    q3 = math.sqrt(3.0)
    z, psi, th = X[0], X[1] / s, X[2] / s
    sp, cp, st, ct = C.sin(psi), C.cos(psi), C.sin(th), C.cos(th)
    u = cp * ct
    v = 1.0 + u
    cs, s3 = cp * st, q3 * (sp * st)
    if which == "legs-matrix":
        sa, ca = sp * st / v, (cp + ct) / v  # eq. (1) through (sin α, cos α)
        m11, m12 = ct * ca + sp * st * sa, sp * st * ca - ct * sa
        m21, m22 = cp * sa, cp * ca
        m31, m32 = sp * ct * sa - st * ca, st * sa + sp * ct * ca
        x1, y1 = 0.5 * r * (m11 - m22), -r * m21  # eqs (2)-(3)
        out = []
        for i in range(3):
            a = 2 * math.pi * i / 3
            ux, uy = math.cos(a), math.sin(a)
            ex = x1 + r * (ux * m11 + uy * m12)
            ey = y1 + r * (ux * m21 + uy * m22)
            ez = z + r * (ux * m31 + uy * m32)
            out.append(C.sqrt(C.sqr(ex - R * ux) + C.sqr(ey - R * uy) + C.sqr(ez)))
        return out
    planes = [
        (r * (3.0 * C.sqr(u) - 4.0 * C.sqr(cp) + 2.0 * u + 3.0) / (2.0 * v), z - r * cs),
        (r * cp * (cp + ct - s3) / v, z + 0.5 * r * (cs + q3 * sp)),
        (r * cp * (cp + ct + s3) / v, z + 0.5 * r * (cs - q3 * sp)),
    ]
    legs = [C.sqrt(C.sqr(rho - R) + C.sqr(ze)) for rho, ze in planes]  # eq. (9)
    if which == "legs":
        return legs
    cosines = []
    for i, (rho, ze) in enumerate(planes):
        dr = R - rho
        if i == 0:
            k = 3.0 * C.sqr(cp) - 3.0 * C.sqr(u) - 3.0 * u - 3.0
            hg = [((k + cp * s3) / (2.0 * v), 0.5 * (3.0 * cs + q3 * sp)),
                  ((C.sqr(cp) - C.sqr(u) - u - 1.0) / v, cs),
                  ((k - cp * s3) / (2.0 * v), 0.5 * (3.0 * cs - q3 * sp))]  # fmt: skip
        else:
            sg = -1.0 if i == 1 else 1.0
            x = (-cp * (3.0 * cp + 3.0 * ct + sg * s3) / (2.0 * v), (sg * q3) * sp)
            y = (-(3.0 * C.sqr(v) + (4.0 * sg) * cp * s3) / (4.0 * v),
                 -0.5 * (3.0 * cs - (sg * q3) * sp))  # fmt: skip
            b = (-(C.sqr(u) + 2.0 * C.sqr(cp) + 4.0 * u + 1.0 + (2.0 * sg) * cp * s3) / (4.0 * v),
                 -0.5 * (cs - (sg * q3) * sp))  # fmt: skip
            hg = [x, b, y] if i == 1 else [y, b, x]
        for j, (h, g) in enumerate(hg):
            cosines.append((dr * h - ze * g) / (legs[i] * (1.0 if j == 1 else q3)))
    w = C.sqr(u) - 4.0 * C.sqr(cp) + 3.0
    v3 = C.pow(v, 3)
    pp = 4.0 * R * v3 * (1.0 - u) * (2.0 * R - r * u) + (0.5 * r * r) * (
        C.pow(w, 3) + 3.0 * C.sqr(w) * (C.sqr(u) - 1.0) + 2.0 * u * (u - 3.0) * (u - 1.0) * v3
    )
    qq = (
        -8.0 * u * v3 * C.pow(z, 3)
        - 4.0 * cs * v * (2.0 * R + r + 3.0 * r * u) * w * C.sqr(z)
        + 2.0 * pp * z
        + r * cs * C.sqr(v) * (r * u - 2.0 * R - r) * (r * u + 4.0 * R - 3.0 * r) * w
    )
    det = (3.0 * q3 / 16.0 * r * r) * cp * qq / v3 * p["sign"]
    return legs + cosines + [det]


def codac_worker(params: dict) -> dict:
    """Run codac's sivia on the constraints ``params["which"]`` (in this separate process)."""
    import codac as C

    X = C.VectorVar(3)
    exprs = _codac_constraints(C, X, params, params["which"])
    bounds = [(params["lmin"], params["lmax"])] * 3
    if len(exprs) > 3:  # cos β_max ≤ cos β ≤ cos β_min; sign·det K ≥ 0
        bounds += [(params["cbmax"], params["cbmin"])] * 9 + [(0.0, math.inf)]
    lo, hi = params["lo"], params["hi"]
    x0 = C.IntervalVector([[lo[k], hi[k]] for k in range(3)])
    n = len(exprs)
    if n <= 10:
        f = C.AnalyticFunction([X], C.vec(*exprs))
        y = C.IntervalVector([list(b) for b in bounds])
        values = f.eval
    else:  # vec takes at most 10: a 7 x 2 matrix (columns), leg 1 repeated in the last cell
        exprs, bounds = exprs + exprs[:1], bounds + bounds[:1]
        f = C.AnalyticFunction([X], C.mat(C.vec(*exprs[:7]), C.vec(*exprs[7:])))
        y = C.IntervalMatrix(7, 2)
        for k, b in enumerate(bounds):
            y[k % 7, k // 7] = C.Interval(*b)

        def values(box):
            m = f.eval(box)
            return [m[k % 7, k // 7] for k in range(n)]

    # agreement check at sample points (degenerate boxes)
    agree = []
    for p in params["samples"]:
        v = values(C.IntervalVector([[p[0], p[0]], [p[1], p[1]], [p[2], p[2]]]))
        agree.append([0.5 * (v[k].lb() + v[k].ub()) for k in range(n)])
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
    ap.add_argument(
        "--codac-matrix-form", action="store_true",
        help="also run codac on the leg lengths written through the rotation matrix (slow)",
    )  # fmt: skip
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
    # technological area: certified (interval enclosures, default) vs sampled (the paper's),
    # and the φ sweep of the possible area: continuous (interval) vs the 2° samples
    from coverings.layers import sweep_possible

    t = time.perf_counter()
    ws_s = tripod_workspace(scene, area_method="sampled", paving=ws_full.paving)
    t_s = time.perf_counter() - t
    t = time.perf_counter()
    ws_c = tripod_workspace(scene, paving=ws_full.paving)
    t_c = time.perf_counter() - t
    sweeps = {}
    for mode in ("interval", "sampled"):
        t = time.perf_counter()
        sw = sweep_possible(scene, ws_c.area_inner | ws_c.area_boundary, mode)
        sweeps[mode] = (time.perf_counter() - t, sw.count)
    for name, w, dt in (("certified", ws_c, t_c), ("sampled", ws_s, t_s)):
        print(
            f"  technological area, {name:<9}: {dt:.2f} s for the workspace + area "
            f"(area {w.stats['area_s']:.2f} s): {w.area_inner.count} certain, "
            f"{w.area_inner.count + w.area_boundary.count} possible voxels"
        )
    (ti, ni), (tsm, ns) = sweeps["interval"], sweeps["sampled"]
    print(
        f"  φ sweep of the certified possible area: continuous {ti:.2f} s ({ni} voxels), "
        f"sampled at {math.degrees(scene.covering.phi_step):g}° {tsm:.2f} s ({ns} voxels); "
        f"certified area + continuous sweep {t_c + ti:.2f} s, ratio to the sampled pair "
        f"{(t_c + ti) / (t_s + tsm):.2f} (load average {os.getloadavg()[0]:.1f} on "
        f"{os.cpu_count()} cores)"
    )
    if args.no_codac:
        return
    rng = np.random.default_rng(0)
    samples = lo + (hi - lo) * rng.random((20, 3))
    legs, det, cosb = legs_and_jacobian(samples, tp.platform_radius, tp.base_radius)
    ours_values = np.column_stack(
        [legs, cosb.reshape(-1, 9), det * legs.prod(axis=1) * tp.det_sign]  # det K = det J·Πl
    )
    params = {
        "r": tp.platform_radius, "R": tp.base_radius, "lmin": tp.leg_min, "lmax": tp.leg_max,
        "cbmin": math.cos(tp.joint_angle_min), "cbmax": math.cos(tp.joint_angle_max),
        "sign": float(tp.det_sign), "scale": s, "delta": delta,
        "lo": [lo[0], lo[1] * s, lo[2] * s], "hi": [hi[0], hi[1] * s, hi[2] * s],
        "samples": [[x[0], x[1] * s, x[2] * s] for x in samples],
    }  # fmt: skip
    runs = [
        ("legs", "legs only", ("legs only, natural", "legs only, centred")),
        ("all", "all constraints", ("all, natural", "all, centred (default)")),
    ]
    if args.codac_matrix_form:
        runs.insert(1, ("legs-matrix", "legs only, matrix form", runs[0][2]))
    vol_scale = s * s
    for which, label, ours in runs:
        proc = subprocess.run(
            [sys.executable, __file__, "--codac-worker"],
            input=json.dumps({**params, "which": which}), capture_output=True, text=True,
            check=True,
        )  # fmt: skip
        res = json.loads(proc.stdout)
        got = np.array(res["samples"])
        err = float(np.abs(got - ours_values[:, : got.shape[1]]).max())
        print(
            f"  codac sivia, {label + ':':<24} {res['seconds']:8.3f} s {res['inner']:8d} inner "
            f"{res['boundary']:8d} boundary   (formula agreement at 20 points: {err:.1e})"
        )
        (p_nat, t_nat), (p_cen, t_cen) = results[ours[0]], results[ours[1]]
        print(
            f"  ratio codac / ours, {label}, equal δ: natural {res['seconds'] / t_nat:.0f}x, "
            f"centred {res['seconds'] / t_cen:.0f}x"
        )
        for name, p in (("natural", p_nat), ("centred", p_cen)):
            print(
                f"    volumes (z·ψ·θ scaled to m³), ours {name}: inner "
                f"{p.volume('inner') * vol_scale:.5f} boundary "
                f"{p.volume('boundary') * vol_scale:.5f}; codac inner "
                f"{res['inner_volume']:.5f} boundary {res['boundary_volume']:.5f}"
            )


if __name__ == "__main__":
    main()
