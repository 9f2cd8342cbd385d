"""The shipped covering layers (coverings.layers) checked like a sceptic, independently of the
code that made them:

* every voxel of a random sample of each layer's *certain* set holds a point (O' or a point
  of a link axis) of a configuration (z, ψ, θ[, φ]) found here by a search of our own (a
  table of random configurations refined by Newton steps) and proven feasible here with the
  kinematics functions: leg lengths, joint angles, det J sign, ranges, and no tripod link
  intersection (exact capsule check) where the layer requires it;
* random feasible configurations never put O' outside the workspace layers' *possible* sets
  (the φ-swept one at the φ values it sweeps), nor a point of a link axis outside the area
  layers' *possible* sets (tripod frame 1 and the serial arm's plane).

``MULTIROBOT_AREA_SAMPLES`` sets the number of feasible configurations of the area tests
(default 10⁶, the issue's count; ≈ 60 s for the three area tests on 2 cores).
"""

from __future__ import annotations

import json
import math
import os

import numpy as np
import pytest
from scipy.spatial import cKDTree

from coverings.store import load_layers
from kinematics.config import load_scene
from kinematics.interference import check_batch
from kinematics.model import CellModel
from kinematics.params import DEG
from kinematics.tripod import legs_and_jacobian, tripod_points

#: The links of the technological area, as (point, point) of kinematics.tripod.POINT_NAMES:
#: legs D_iE_i, platform edges, tool axis OO', base edges.
LINKS = ((0, 3), (1, 4), (2, 5), (3, 4), (4, 5), (5, 3), (6, 7), (0, 1), (1, 2), (2, 0))
TOOL = ((7, 7),)
N_VOXELS = 2000
N_AREA = int(os.environ.get("MULTIROBOT_AREA_SAMPLES", "1000000"))
POINTS_PER_LINK = 20  # the two ends and 18 random points
MARGIN = 1e-9


@pytest.fixture(scope="module")
def scene():
    return load_scene()


@pytest.fixture(scope="module")
def layers(scene):
    found, problems = load_layers(scene)
    assert not problems, problems
    return found


@pytest.fixture(scope="module")
def model(scene):
    return CellModel.from_scene(scene, pairs="tripod")


def feasible(scene, cons, q, model=None):
    """(N,) bool: q (N, 4) = (z, ψ, θ, φ) satisfies every constraint with a margin far above
    rounding error (and, with ``model``, no tripod link intersection)."""
    t = scene.tripod
    legs, det, cosb = legs_and_jacobian(q, t.platform_radius, t.base_radius)
    ok = ((legs > t.leg_min + MARGIN) & (legs < t.leg_max - MARGIN)).all(1)
    for k, (lo, hi) in enumerate((t.z_range, t.psi_range, t.theta_range, t.phi_range)):
        ok &= (q[:, k] >= lo) & (q[:, k] <= hi)
    if cons["joint_angles"]:
        c_lo, c_hi = math.cos(t.joint_angle_max), math.cos(t.joint_angle_min)
        ok &= ((cosb > c_lo + MARGIN) & (cosb < c_hi - MARGIN)).all((1, 2))
    if cons["det_sign"]:
        ok &= cons["det_sign"] * det > MARGIN
    if model is not None and ok.any():
        qq = np.zeros((int(ok.sum()), 10))
        qq[:, :4] = q[ok]
        idx = np.flatnonzero(ok)
        ok[idx[check_batch(model, qq).collide]] = False
    return ok


def link_point(scene, q, link, s, frame):
    """(N, 3) point at parameter s along link (a, b) = LINKS-style pairs, frame 0 or 1."""
    t = scene.tripod
    pts = tripod_points(q, t.platform_radius, t.base_radius, t.tool_offset, t.base_offset_x,
                        t.base_offset_y)[:, 1 if frame == 0 else 0]  # fmt: skip
    n = np.arange(len(q))
    a = pts[n, link[:, 0]]
    b = pts[n, link[:, 1]]
    return a + s[:, None] * (b - a)


def random_configs(scene, n, rng, phis=None):
    t = scene.tripod
    lo = np.array([t.z_range[0], t.psi_range[0], t.theta_range[0]])
    hi = np.array([t.z_range[1], t.psi_range[1], t.theta_range[1]])
    q = np.zeros((n, 4))
    q[:, :3] = lo + (hi - lo) * rng.random((n, 3))
    if phis is not None:
        q[:, 3] = rng.choice(phis, n)
    return q


def own_phi_values(scene):
    """The paper's sampled sweep: φ_min, φ_min + step, ..., and φ_max."""
    lo, hi = scene.tripod.phi_range
    step = scene.covering.phi_step
    v = [min(lo + step * k, hi) for k in range(int(math.floor((hi - lo) / step + 1e-9)) + 1)]
    if hi - v[-1] > 1e-12:
        v.append(hi)
    return np.array(v)


def find_witnesses(scene, cons, model, ijk, delta, links, phis, rng, rounds=4):
    """For each voxel ijk (M, 3) [frame 0 if phis is not None, else frame 1]: True if a
    configuration proven feasible here puts a point of one of ``links`` into it (up to
    ``rounds`` searches, each with a new table, for the voxels still without one)."""
    ok = np.zeros(len(ijk), bool)
    for _ in range(rounds):
        todo = np.flatnonzero(~ok)
        if not len(todo):
            break
        ok[todo] = _search(scene, cons, model, ijk[todo], delta, links, phis, rng)
    return ok


def _search(scene, cons, model, ijk, delta, links, phis, rng):
    n_keep = 200_000 if len(links) == 1 else 20_000
    frame = 0 if phis is not None else 1
    links = np.array(links)
    # a table of feasible configurations and points along their links (frame 1)
    q = random_configs(scene, 6 * n_keep, rng)
    q = q[feasible(scene, cons, q, model)][:n_keep]
    s_grid = np.linspace(0.0, 1.0, 1 if len(links) == 1 else 21)
    tq = np.repeat(np.arange(len(q)), len(links) * len(s_grid))
    tl = np.tile(np.repeat(np.arange(len(links)), len(s_grid)), len(q))
    ts = np.tile(s_grid, len(q) * len(links))
    moving = (links[tl] > 2).any(1) | (tq == 0)  # base edges (D_iD_j) once: they never move
    tq, tl, ts = tq[moving], tl[moving], ts[moving]
    tp = link_point(scene, q[tq], links[tl], ts, 1)
    reach = 4 * delta if phis is not None else 20 * delta
    centre = ijk * delta
    motions = [(0.0, np.eye(3), np.zeros(3))]
    if phis is not None:
        t = scene.tripod
        motions = []
        for phi in phis:
            c, s = math.cos(phi), math.sin(phi)
            rot = np.array([[c, 0.0, -s], [0.0, 1.0, 0.0], [s, 0.0, c]])
            motions.append((phi, rot, rot @ np.array([t.base_offset_x, 0, 0])
                            + np.array([0, t.base_offset_y, 0])))  # fmt: skip
    cand_v, cand_d, cand_q, cand_l, cand_s, cand_phi, cand_k = [], [], [], [], [], [], []
    for li in range(len(links)):  # the nearest table points of each link (no link crowds out)
        rows = np.flatnonzero(tl == li)
        tree = cKDTree(tp[rows])
        a, b = links[li]
        leg = a < 3 <= b  # a leg: pivots about the fixed D_i, so search by direction too
        if leg:
            ends = link_point(scene, q, np.tile(links[li], (len(q), 1)), np.ones(len(q)), 1)
            d_i = link_point(scene, q[:1], links[li][None], np.zeros(1), 1)[0]
            u = (ends - d_i) / np.linalg.norm(ends - d_i, axis=1, keepdims=True)
            dtree = cKDTree(u)
        for phi, rot, tr in motions:
            c1 = (centre - tr) @ rot  # rotᵀ (c - t), row-wise
            dist, nb = tree.query(c1, k=4, distance_upper_bound=reach)
            hit = np.isfinite(dist)
            v = np.nonzero(hit)[0]
            e = rows[nb[hit]]
            cand_v.append(v)
            cand_k.append(np.full(len(v), li))
            cand_d.append(dist[hit])
            cand_q.append(q[tq[e]])
            cand_l.append(links[tl[e]])
            cand_s.append(ts[e])
            cand_phi.append(np.full(len(v), phi))
            if leg:
                w = c1 - d_i
                lw = np.linalg.norm(w, axis=1)
                dd, nq = dtree.query(w / lw[:, None], k=4, distance_upper_bound=0.5)
                hit = np.isfinite(dd)
                v = np.nonzero(hit)[0]
                e = nq[hit]
                cand_v.append(v)
                cand_k.append(np.full(len(v), li))
                cand_d.append(dd[hit] * lw[v])
                cand_q.append(q[e])
                cand_l.append(np.tile(links[li], (len(v), 1)))
                cand_s.append(np.clip(lw[v] / np.linalg.norm(ends[e] - d_i, axis=1), 0, 1))
                cand_phi.append(np.full(len(v), phi))
    group = np.concatenate(cand_v) * len(links) + np.concatenate(cand_k)
    order = np.lexsort((np.concatenate(cand_d), group))  # by voxel and link, nearest first
    g = group[order]
    rank = np.arange(len(g)) - np.searchsorted(g, g)
    keep = order[rank < (8 if phis is not None else 4)]  # starts per voxel and link
    v = np.concatenate(cand_v)[keep]
    qq = np.concatenate(cand_q)[keep]
    qq[:, 3] = np.concatenate(cand_phi)[keep]
    ll = np.concatenate(cand_l)[keep]
    ss = np.concatenate(cand_s)[keep]
    lo = (ijk[v] - 0.5 + 1e-6) * delta
    hi = (ijk[v] + 0.5 - 1e-6) * delta
    ss = _best_s(scene, qq, ll, lo, hi, frame)
    ok0 = _verified(scene, cons, model, ijk, v, qq, ll, ss, delta, frame)
    q_start, s_start = qq.copy(), ss.copy()
    for _ in range(16):  # damped Newton steps towards the nearest point of the voxel
        p = link_point(scene, qq, ll, ss, frame)
        r = np.clip(p, lo, hi) - p
        jac = np.empty((len(qq), 3, 4))
        for k in range(3):
            dq = qq.copy()
            dq[:, k] += 1e-7
            jac[:, :, k] = (link_point(scene, dq, ll, ss, frame) - p) / 1e-7
        jac[:, :, 3] = (link_point(scene, qq, ll, np.minimum(ss + 1e-7, 1 + 1e-7), frame) - p
                        ) / 1e-7  # fmt: skip
        if len(links) == 1:
            jac[:, :, 3] = 0.0
        jjt = jac @ jac.transpose(0, 2, 1) + 1e-12 * np.eye(3)
        step = (jac.transpose(0, 2, 1) @ np.linalg.solve(jjt, r[..., None]))[..., 0]
        step *= np.minimum(1.0, 0.05 / np.abs(step).max(1, keepdims=True).clip(1e-300))
        qq[:, :3] += step[:, :3]
        ss = np.clip(ss + step[:, 3], 0.0, 1.0)
    ok = ok0 | _verified(scene, cons, model, ijk, v, qq, ll, ss, delta, frame)
    # voxels still without a witness: a random local search that only ever accepts feasible
    # configurations (Newton steps may leave the feasible set where it is thin)
    rest = ~ok[v]
    v, qq, ll, ss, lo, hi = v[rest], q_start[rest], ll[rest], s_start[rest], lo[rest], hi[rest]
    scale = np.tile([0.01, 0.05, 0.05], (len(v), 1))  # per start, adapted (1/5th-rule like)
    m = 24
    for _ in range(60):
        if not len(v):
            break
        p = link_point(scene, qq, ll, ss, frame)
        d0 = np.abs(np.clip(p, lo, hi) - p).sum(1)
        tq = np.repeat(qq, m, 0)
        tq[:, :3] += rng.normal(size=(len(tq), 3)) * np.repeat(scale, m, 0)
        tll = np.repeat(ll, m, 0)
        tlo, thi = np.repeat(lo, m, 0), np.repeat(hi, m, 0)
        ts = _best_s(scene, tq, tll, tlo, thi, frame)
        d = _box_gap(scene, tq, tll, ts, tlo, thi, frame)
        d[~feasible(scene, cons, tq)] = np.inf
        d = d.reshape(-1, m)
        best = d.argmin(1)
        better = d[np.arange(len(v)), best] < d0
        pick = np.arange(len(v)) * m + best
        qq[better] = tq[pick[better]]
        ss[better] = ts[pick[better]]
        scale[better] = np.minimum(scale[better] * 1.5, [0.02, 0.1, 0.1])
        scale[~better] *= 0.6
    ok |= _verified(scene, cons, model, ijk, v, qq, ll, ss, delta, frame)
    # last: dense random samples around the best configuration of each voxel still open
    # (some voxels hold reachable points only in a sliver, micrometres thick)
    for vi in np.unique(v[~ok[v]]):
        rows = np.flatnonzero(v == vi)
        best = rows[np.argmin(_box_gap(scene, qq[rows], ll[rows], ss[rows], lo[rows], hi[rows],
                                       frame))]  # fmt: skip
        for w in (0.003, 0.001, 0.0003):
            n = 20_000
            tq = np.repeat(qq[best][None], n, 0)
            tq[:, :3] += rng.normal(size=(n, 3)) * np.array([w, 5 * w, 5 * w])
            tll = np.repeat(ll[best][None], n, 0)
            ts = _best_s(scene, tq, tll, np.repeat(lo[best][None], n, 0),
                         np.repeat(hi[best][None], n, 0), frame)  # fmt: skip
            got = _verified(scene, cons, model, ijk, np.full(n, vi), tq, tll, ts, delta, frame)
            if got[vi]:
                ok[vi] = True
                break
    return ok


def _best_s(scene, q, ll, lo, hi, frame):
    """(s, a, b-a): per row, the parameter of the middle of the part of the link inside the
    box [lo, hi] (slab clipping), or of the point nearest to the box's centre if none."""
    pa = link_point(scene, q, ll, np.zeros(len(q)), frame)
    ab = link_point(scene, q, ll, np.ones(len(q)), frame) - pa
    flat = np.abs(ab) < 1e-300
    den = np.where(flat, 1.0, ab)
    t1 = (lo - pa) / den
    t2 = (hi - pa) / den
    inside = (pa >= lo) & (pa <= hi)
    t_lo = np.where(flat, np.where(inside, 0.0, 2.0), np.minimum(t1, t2))
    t_hi = np.where(flat, np.where(inside, 1.0, -1.0), np.maximum(t1, t2))
    s0 = np.maximum(t_lo.max(1), 0.0)
    s1 = np.minimum(t_hi.min(1), 1.0)
    c = 0.5 * (lo + hi)
    proj = np.clip(((c - pa) * ab).sum(1) / np.maximum((ab * ab).sum(1), 1e-300), 0, 1)
    return np.where(s0 <= s1, 0.5 * (s0 + s1), proj)


def _box_gap(scene, q, ll, ss, lo, hi, frame):
    p = link_point(scene, q, ll, ss, frame)
    return np.abs(np.clip(p, lo, hi) - p).sum(1)


def _verified(scene, cons, model, ijk, v, qq, ll, ss, delta, frame):
    """(M,) bool: voxels ijk[v[n]] holding the point of candidate n, proven feasible."""
    ok = np.zeros(len(ijk), bool)
    p = link_point(scene, qq, ll, ss, frame)
    inside = (np.floor(p / delta + 0.5).astype(np.int64) == ijk[v]).all(1)
    good = inside.copy()
    good[inside] = feasible(scene, cons, qq[inside], model)
    ok[v[good]] = True
    return ok


CERTAIN = [
    ("tripod_workspace", TOOL, False),
    ("tripod_area", LINKS, False),
    ("tripod_workspace_swept", TOOL, True),
    ("tripod_area_swept", LINKS, True),
]


@pytest.mark.parametrize("name, links, swept", CERTAIN)
def test_certain_voxels_hold_a_proven_point(scene, layers, model, name, links, swept):
    lay = layers[name]
    cons = layers["tripod_workspace"].meta["constraints"]
    phis = None
    if swept:
        phis = own_phi_values(scene)
        assert np.allclose(np.array(lay.meta["phi_deg"]) * DEG, phis)
    rng = np.random.default_rng(13)
    ijk = lay.inner.to_indices()
    ijk = ijk[rng.choice(len(ijk), min(N_VOXELS, len(ijk)), replace=False)]
    ok = find_witnesses(scene, cons, model, ijk, lay.delta, links, phis, rng)
    assert ok.all(), f"{name}: no proven point in {(~ok).sum()} voxels: {ijk[~ok][:10].tolist()}"


def test_the_reported_voxel_is_not_certain(layers):
    # issue 13: frame-0 voxel (-116, 6, 29) was certain, from the moved centre of a sub-cell
    # of frame-1 voxel (-4, 6, 119) at φ = 74°, which holds no reachable O'
    assert not layers["tripod_workspace_swept"].inner.contains_indices([[-116, 6, 29]])[0]


@pytest.mark.parametrize("name, swept", [("tripod_workspace", False),
                                         ("tripod_workspace_swept", True)])  # fmt: skip
def test_feasible_configurations_never_fall_outside_possible(scene, layers, name, swept):
    lay = layers[name]
    cons = layers["tripod_workspace"].meta["constraints"]
    rng = np.random.default_rng(7)
    n_ok = 0
    while n_ok < 1_000_000:
        q = random_configs(scene, 1_000_000, rng)
        if swept:  # φ continuous over its range (the swept sets enclose every tilt)
            q[:, 3] = rng.uniform(*scene.tripod.phi_range, len(q))
        q = q[feasible(scene, cons, q)]
        p = link_point(scene, q, np.full((len(q), 2), 7), np.zeros(len(q)), 0 if swept else 1)
        out = ~lay.possible.contains(p)
        assert not out.any(), f"{name}: feasible O' outside possible: {q[out][:5].tolist()}"
        n_ok += len(q)


def _link_params(rng, n):
    """(n, POINTS_PER_LINK) parameters along a link: both ends and uniform random ones."""
    s = rng.random((n, POINTS_PER_LINK))
    s[:, 0], s[:, 1] = 0.0, 1.0
    return s


@pytest.mark.parametrize("swept", [False, True])
def test_feasible_link_points_never_fall_outside_the_possible_area(scene, layers, model, swept):
    """N_AREA random configurations, feasible (constraints and no tripod link intersection),
    POINTS_PER_LINK points on each of the ten link axes: none outside tripod_area's possible
    set (frame 1), nor, with φ random over its continuous range, outside
    tripod_area_swept's (frame 0)."""
    lay = layers["tripod_area_swept" if swept else "tripod_area"]
    cons = layers["tripod_workspace"].meta["constraints"]
    t = scene.tripod
    rng = np.random.default_rng(17)
    links = np.array(LINKS)
    n_ok = 0
    while n_ok < N_AREA:
        q = random_configs(scene, 50_000, rng)
        if swept:
            q[:, 3] = rng.uniform(*t.phi_range, len(q))
        q = q[feasible(scene, cons, q, model)][: N_AREA - n_ok]
        pts = tripod_points(q, t.platform_radius, t.base_radius, t.tool_offset, t.base_offset_x,
                            t.base_offset_y)[:, 1 if swept else 0]  # fmt: skip
        s = _link_params(rng, len(q) * len(links)).reshape(len(q), len(links), -1, 1)
        a, b = pts[:, links[:, 0], None], pts[:, links[:, 1], None]
        p = (a + s * (b - a)).reshape(-1, 3)
        out = ~lay.possible.contains(p)
        if out.any():
            k = np.flatnonzero(out)[:5] // (len(links) * POINTS_PER_LINK)
            raise AssertionError(f"feasible link points outside possible: {q[k].tolist()}")
        n_ok += len(q)
    assert n_ok >= N_AREA


def test_serial_link_points_never_fall_outside_the_possible_area(scene, layers):
    """N_AREA random joint vectors in the joint box (eq. 53), POINTS_PER_LINK points on each
    link axis, by our own forward kinematics: none outside serial_area's possible set."""
    lay = layers["serial_area"]
    ss = scene.serial
    lo, hi = np.array(ss.joint_min), np.array(ss.joint_max)
    rng = np.random.default_rng(19)
    for start in range(0, N_AREA, 100_000):
        n = min(100_000, N_AREA - start)
        th = lo + (hi - lo) * rng.random((n, 3))
        th[:8] = np.array(
            [[a, b, c] for a in (lo[0], hi[0]) for b in (lo[1], hi[1]) for c in (lo[2], hi[2])]
        )  # fmt: skip  (the joint box's corners)
        ang = np.cumsum(th, axis=1)
        steps = np.array(ss.link_lengths)[None, :, None] * np.stack([np.cos(ang), np.sin(ang)], -1)
        joints = np.concatenate([np.zeros((n, 1, 2)), np.cumsum(steps, axis=1)], axis=1)
        s = _link_params(rng, n * 3).reshape(n, 3, -1, 1)
        a, b = joints[:, :3, None], joints[:, 1:, None]
        p = (a + s * (b - a)).reshape(-1, 2)
        p3 = np.c_[p[:, 0], np.zeros(len(p)), p[:, 1]]
        out = ~lay.possible.contains(p3)
        bad = th[np.flatnonzero(out)[:5] // (3 * POINTS_PER_LINK)]
        assert not out.any(), f"serial link points outside possible: {bad.tolist()}"


def test_covering_cli_phi_step_gives_the_sampled_sweep_only_beside_the_scene_layers(
    tmp_path, capsys
):
    """--phi-step-deg writes the paper's sampled sweep (never over the certified layers): a
    subset of the continuous sweep at the same δ, marked "sampled" in the file."""
    from commands.cli import main
    from coverings.store import load_layer

    assert main(["covering", "--phi-step-deg", "2", "--quiet"]) == 2
    assert "--out" in capsys.readouterr().err
    vols = {}
    for mode, extra in (("interval", []), ("sampled", ["--phi-step-deg", "10"])):
        out = tmp_path / mode
        argv = ["covering", "--robot", "tripod", "--delta-mm", "40", "--out", str(out),
                "--quiet", "--json", *extra]  # fmt: skip
        assert main(argv) == 0
        rep = json.loads(capsys.readouterr().out)
        vols[mode] = rep["tripod_workspace_swept"]["possible_mm3"]
        layer = load_layer(next(out.glob("tripod_workspace_swept*.npz")))
        assert layer.meta["phi_sweep"] == mode, layer.meta
    # a sampled sweep is never taken for the scene's certified layer, even under its hash
    from coverings.store import CoveringFileError

    scene = load_scene()
    sampled = tmp_path / "sampled2"
    assert main(["covering", "--robot", "tripod", "--phi-step-deg", "2", "--out", str(sampled),
                 "--quiet", "--json", "--delta-mm", "40"]) == 0  # fmt: skip
    capsys.readouterr()
    import dataclasses

    coarse = dataclasses.replace(scene, covering=dataclasses.replace(scene.covering, delta=0.04))
    with pytest.raises(CoveringFileError, match="not the certified layer"):
        load_layer(sampled / "tripod_workspace_swept.npz", coarse)
    layers, problems = load_layers(coarse, sampled, names=["tripod_workspace_swept"])
    assert not layers and "--phi-step-deg" in problems["tripod_workspace_swept"]
    load_layer(sampled / "tripod_workspace.npz", coarse)  # frame-1 layers are unaffected
    assert 0 < vols["sampled"] < vols["interval"]
