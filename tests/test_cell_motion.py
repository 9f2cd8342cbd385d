"""kinematics.cell_motion and the certificate on any cell: the Lipschitz weights hold (finite
differences on random configurations), and an independent dense sampler (Cell.check, the
interference kernel) never finds a collision on a stretch the certificate calls free."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from kinematics.cell_motion import cell_bounds
from kinematics.certificate import PROVEN, certify
from kinematics.model import CellModel
from kinematics.motion_bounds import motion_bounds
from kinematics.planner import Edges
from kinematics.scene_file import load_cell

SCENES = Path(__file__).resolve().parents[1] / "assets" / "scenes"


CELLS = ("tripod_ur5", "two_pandas", "paper")


@pytest.fixture(scope="module", params=CELLS)
def cf(request):
    return load_cell(SCENES / f"{request.param}.toml")


def _random_q(cell, rng, n):
    lo = np.array([j.lower for j in cell.joints])
    hi = np.array([j.upper for j in cell.joints])
    return rng.uniform(lo, hi, (n, cell.dof)), lo, hi


def test_link_weights_bound_point_motion(cf):
    """|p(q + h e_j) − p(q)| ≤ w[link, j]·h for the axis ends and midpoints of every link,
    random q and h up to 0.2 rad / 20 mm (a global Lipschitz bound, not only to first order)."""
    cell = cf.cell
    rng = np.random.default_rng(1)
    q, lo, hi = _random_q(cell, rng, 300)
    offsets = np.cumsum([0] + [len(r.joints) for r in cell.robots])
    w = np.zeros((cell.n_links, cell.dof))
    row = 0
    for r_i, r in enumerate(cell.robots):
        n = len(r.link_names)
        w[row : row + n, offsets[r_i] : offsets[r_i + 1]] = r.motion_weights()[:n]
        row += n
    s0 = cell.link_segments(q)
    worst = 0.0
    for j, jt in enumerate(cell.joints):
        h = rng.uniform(-1, 1, len(q)) * (0.2 if jt.unit == "rad" else 0.02)
        q1 = q.copy()
        q1[:, j] = np.clip(q[:, j] + h, lo[j], hi[j])
        dq = np.abs(q1[:, j] - q[:, j])
        s1 = cell.link_segments(q1)
        for pts0, pts1 in (
            (s0, s1),
            (s0.mean(axis=2, keepdims=True), s1.mean(axis=2, keepdims=True)),
        ):
            moved = np.linalg.norm(pts1 - pts0, axis=3).max(axis=2)  # (N, links)
            bound = dq[:, None] * w[None, :, j]
            assert (moved <= bound + 1e-12).all(), (cf.name, jt.name)
            with np.errstate(divide="ignore", invalid="ignore"):
                worst = max(worst, float(np.nanmax(np.where(bound > 0, moved / bound, 0))))
    assert worst > 0.3  # the bound is not vacuous (some point moves at a good share of it)


def test_pair_weights_bound_clearance_change(cf):
    """|c_p(q') − c_p(q)| ≤ w_p·|q' − q| on random straight moves (all joints at once)."""
    cell = cf.cell
    mb = cell_bounds(cell)
    rng = np.random.default_rng(2)
    q, lo, hi = _random_q(cell, rng, 400)
    step = rng.normal(size=q.shape) * np.where([j.unit == "rad" for j in cell.joints], 0.1, 0.01)
    q1 = np.clip(q + step, lo, hi)
    dc = np.abs(mb.clearances(q1) - mb.clearances(q))
    bound = np.abs(q1 - q) @ mb.pair_weights.T
    assert (dc <= bound + 1e-12).all()
    # the groups' weights dominate their pairs'
    assert (mb.weights[mb.pair_group] >= mb.pair_weights).all()


def test_paper_cell_weights_match_the_paper_model():
    """On the paper's cell the per-kind weights give the paper model's pair weights."""
    cf = load_cell(SCENES / "paper.toml")
    mb = cell_bounds(cf.cell)
    old = motion_bounds(CellModel.from_scene(cf.scene))
    assert mb.w_all == pytest.approx(old.w_all, rel=1e-12, abs=1e-15)


@pytest.mark.parametrize("name", ["tripod_ur5", "two_pandas"])
def test_dense_sampler_finds_no_collision_where_certified_free(name):
    cf = load_cell(SCENES / f"{name}.toml")
    cell = cf.cell
    mb = cell_bounds(cell)
    rng = np.random.default_rng(3)
    qa, lo, hi = _random_q(cell, rng, 12)
    # short random moves from random poses and from the named poses (some collide)
    poses = np.array([p.q for p in cf.poses])
    qa = np.concatenate([qa, poses])
    span = np.where([j.unit == "rad" for j in cell.joints], 0.6, 0.05)
    qb = np.clip(qa + rng.uniform(-1, 1, qa.shape) * span, lo, hi)
    edges = Edges(qa, qb)
    cert = certify(mb, edges, len(edges), margin=0.02, floor=1e-4)
    proven = cert.iv_status == PROVEN
    assert proven.any() and (~proven).any()  # both kinds of stretch occur
    u = rng.uniform(0, 1, (proven.sum(), 40))
    t = cert.iv_t[proven, :1] + u * (cert.iv_t[proven, 1:] - cert.iv_t[proven, :1])
    piece = np.repeat(cert.iv_piece[proven], 40)
    res = cell.check(edges.at(t.ravel(), piece))
    assert not res.collide.any()
    assert (res.clearance > 0).all()
    # the certified lower bound of each free piece is below every sampled clearance there
    free = cert.piece_free()
    for k in np.flatnonzero(free):
        dense = cell.check(edges.at(np.linspace(0, 1, 400), np.full(400, k)))
        assert dense.clearance.min() >= cert.lower_bound[k] - 1e-9
    # pieces with a colliding sample are not called free
    assert not free[np.unique(cert.piece[cert.collide])].any()
