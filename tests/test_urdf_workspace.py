"""Interval forward kinematics of URDF chains: soundness by sampling, shrinking, bad input."""

from __future__ import annotations

import numpy as np
import pytest

from coverings.urdf_workspace import interval_frames, interval_link_segments
from kinematics.robots import urdf_chain as uc
from tests.test_urdf_chain import _write_tree
from tests.urdf_fixtures import needs_robots, panda, robot_cache, ur5  # noqa: F401


def _random_boxes(chain, n_boxes, rng, rel_width):
    lo, hi = chain.limits()
    span = hi - lo
    w = span * rel_width * rng.uniform(0, 1, (n_boxes, len(lo)))
    a = lo + (span - w) * rng.uniform(0, 1, (n_boxes, len(lo)))
    if n_boxes > 2:
        w[0] = 0.0  # a degenerate box (a point)
        a[1], w[1] = lo, span  # the whole joint range
    return a, a + w


def _samples_in(a, b, m, rng):
    """m joint vectors per box (B*m, dof): corners first, then uniform."""
    t = rng.uniform(0, 1, (a.shape[0], m, a.shape[1]))
    t[:, 0], t[:, 1] = 0.0, 1.0
    return (a[:, None] + t * (b - a)[:, None]).reshape(-1, a.shape[1])


def _check_sound(chain, rel_width, seed, n_boxes=60, m=100):
    rng = np.random.default_rng(seed)
    a, b = _random_boxes(chain, n_boxes, rng, rel_width)
    s_lo, s_hi = interval_link_segments(chain, a, b)
    f_lo, f_hi = interval_frames(chain, a, b)
    q = _samples_in(a, b, m, rng)
    seg = chain.link_segments(q).reshape(n_boxes, m, *s_lo.shape[1:])
    fr = chain.frames(q).reshape(n_boxes, m, *f_lo.shape[1:])
    assert (seg >= s_lo[:, None]).all() and (seg <= s_hi[:, None]).all()
    assert (fr >= f_lo[:, None]).all() and (fr <= f_hi[:, None]).all()
    return s_hi - s_lo


@pytest.mark.parametrize("rel_width", [1e-9, 1e-3, 0.05, 0.5, 1.0])
def test_tree_enclosure_is_sound(tmp_path, rel_width):
    chain = uc.load_urdf_chain(_write_tree(tmp_path))  # continuous, prismatic, mimic, fixed
    _check_sound(chain, rel_width, seed=int(rel_width * 1e9) % 2**31)


@needs_robots
@pytest.mark.parametrize("robot", ["ur5", "panda"])
@pytest.mark.parametrize("rel_width", [1e-6, 0.02, 0.3])
def test_shipped_robots_enclosure_is_sound(robot, rel_width, request):
    chain = request.getfixturevalue(robot)
    _check_sound(chain, rel_width, seed=7)


@needs_robots
def test_enclosure_shrinks_with_the_box(ur5):  # noqa: F811
    rng = np.random.default_rng(3)
    lo, hi = ur5.limits()
    centre = rng.uniform(lo, hi, (20, len(lo)))
    widths = []
    for h in (1e-2, 1e-3, 1e-4):
        s_lo, s_hi = interval_link_segments(ur5, centre - h, centre + h)
        widths.append((s_hi - s_lo).max())
    assert widths[0] < 0.1  # [m] at ±0.01 rad per joint
    assert widths[1] < widths[0] / 5 and widths[2] < widths[1] / 5  # ~linear in the box
    point = interval_link_segments(ur5, centre, centre)
    assert (point[1] - point[0]).max() < 1e-12


def test_bad_boxes(tmp_path):
    chain = uc.load_urdf_chain(_write_tree(tmp_path))
    with pytest.raises(ValueError, match=r"box 0: joint slide lower 0.1 > upper 0.0 m"):
        interval_link_segments(chain, [[0.0, 0.1, 0.0]], [[0.0, 0.0, 0.0]])
    with pytest.raises(ValueError, match="same shape"):
        interval_link_segments(chain, np.zeros((2, 3)), np.zeros((1, 3)))
    with pytest.raises(ValueError, match=r"q_lo: expected shape \(N, 3\)"):
        interval_link_segments(chain, np.zeros((1, 2)), np.zeros((1, 2)))


def _check_centred(chain, rel_width, seed, n_boxes=40, m=100):
    """The mean-value form: holds every sample, never wider than the natural enclosure."""
    from coverings.urdf_workspace import _run, _run_centred

    rng = np.random.default_rng(seed)
    a, b = _random_boxes(chain, n_boxes, rng, rel_width)
    f_lo, f_hi, s_lo, s_hi = _run_centred(chain, a, b)
    n_flo, n_fhi, n_slo, n_shi = _run(chain, a, b)
    q = _samples_in(a, b, m, rng)
    seg = chain.link_segments(q).reshape(n_boxes, m, *s_lo.shape[1:])
    org = chain.frames(q)[..., 3].reshape(n_boxes, m, -1, 3)
    assert (seg >= s_lo[:, None]).all() and (seg <= s_hi[:, None]).all()
    assert (org >= f_lo[:, None, :, 9:]).all() and (org <= f_hi[:, None, :, 9:]).all()
    assert (s_lo >= n_slo).all() and (s_hi <= n_shi).all()
    assert (f_lo[..., 9:] >= n_flo[..., 9:]).all() and (f_hi[..., 9:] <= n_fhi[..., 9:]).all()
    return (s_hi - s_lo).max(), (n_shi - n_slo).max()


@pytest.mark.parametrize("rel_width", [1e-9, 1e-3, 0.05, 1.0])
def test_centred_form_is_sound_on_the_tree(tmp_path, rel_width):
    chain = uc.load_urdf_chain(_write_tree(tmp_path))  # continuous, prismatic, mimic, fixed
    _check_centred(chain, rel_width, seed=5)


@needs_robots
@pytest.mark.parametrize("robot", ["ur5", "panda"])
def test_centred_form_is_sound_and_tighter(robot, request):
    chain = request.getfixturevalue(robot)
    for rel_width in (1e-6, 0.02, 0.3):
        _check_centred(chain, rel_width, seed=9)
    # narrow boxes: the mean-value form is clearly tighter (measured ~1/3 at ±0.025 rad)
    from coverings.urdf_workspace import _run, _run_centred

    rng = np.random.default_rng(2)
    lo, hi = chain.limits()
    c = rng.uniform(lo, hi, (50, len(lo)))
    a, b = np.maximum(c - 0.025, lo), np.minimum(c + 0.025, hi)
    nat, cen = _run(chain, a, b), _run_centred(chain, a, b)
    assert (cen[3] - cen[2]).max(axis=(1, 2, 3)).mean() < 0.9 * (nat[3] - nat[2]).max(
        axis=(1, 2, 3)
    ).mean()
