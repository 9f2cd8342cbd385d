"""URDF layers (coverings.urdf_layers): possible sets hold every sampled point, certain
voxels have witnesses, possible ⊇ certain, and a planar 2-link arm against its annulus."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from scipy.spatial import cKDTree

from coverings.urdf_layers import UrdfLayers, tool_points, urdf_layers
from kinematics.robots.urdf_chain import UrdfChain, load_urdf_chain

DATA = Path(__file__).parent / "data"
SCENES = Path(__file__).parents[1] / "assets" / "scenes"


def _sample(chain: UrdfChain, n: int, seed: int) -> np.ndarray:
    lo, hi = chain.limits()
    q = np.random.default_rng(seed).uniform(lo, hi, size=(n, len(lo)))
    # the corners of the ranges too: extreme points of the workspace
    q[: 2 ** len(lo)] = np.where(
        (np.arange(2 ** len(lo))[:, None] >> np.arange(len(lo))) & 1, hi, lo
    )[:n]
    return q


def _axis_points(chain: UrdfChain, q: np.ndarray, per_link: int) -> np.ndarray:
    s = chain.link_segments(q)  # (N, L, 2, 3)
    t = np.linspace(0.0, 1.0, per_link)[:, None]
    return ((1 - t) * s[:, :, None, 0] + t * s[:, :, None, 1]).reshape(-1, 3)


def _check_possible(chain: UrdfChain, lay: UrdfLayers, n: int, seed: int) -> None:
    for c in range(0, n, 25_000):
        q = _sample(chain, min(25_000, n - c), seed + c)
        tp = tool_points(chain, q)
        out = ~lay.workspace_possible.contains(tp)
        assert not out.any(), f"{out.sum()} tool points outside the possible workspace"
        pts = _axis_points(chain, q, 20)
        out = ~lay.area_possible.contains(pts)
        assert not out.any(), f"{out.sum()} link axis points outside the possible area"


def _check_certain(chain: UrdfChain, lay: UrdfLayers, n: int) -> None:
    assert lay.workspace_certain.issubset(lay.workspace_possible)
    assert lay.area_certain.issubset(lay.area_possible)
    assert len(lay.workspace_witness_ijk) == lay.workspace_certain.count > 0
    assert len(lay.area_witness_ijk) == lay.area_certain.count > 0
    lo, hi = chain.limits()
    d = lay.delta
    rng = np.random.default_rng(1)
    k = rng.choice(len(lay.workspace_witness_ijk), min(n, len(lay.workspace_witness_ijk)))
    q = lay.workspace_witness_q[k]
    assert ((q >= lo) & (q <= hi)).all()
    ijk = np.floor(tool_points(chain, q) / d + 0.5).astype(np.int64)
    assert (ijk == lay.workspace_witness_ijk[k]).all()
    assert lay.workspace_certain.contains_indices(ijk).all()
    k = rng.choice(len(lay.area_witness_ijk), min(n, len(lay.area_witness_ijk)))
    q = lay.area_witness_q[k]
    assert ((q >= lo) & (q <= hi)).all()
    s = chain.link_segments(q)[np.arange(len(k)), lay.area_witness_link[k]]
    t = lay.area_witness_t[k][:, None]
    ijk = np.floor(((1 - t) * s[:, 0] + t * s[:, 1]) / d + 0.5).astype(np.int64)
    assert (ijk == lay.area_witness_ijk[k]).all()
    assert lay.area_certain.contains_indices(ijk).all()


@pytest.fixture(scope="module")
def planar() -> UrdfChain:
    return load_urdf_chain(DATA / "planar_2link.urdf")


@pytest.fixture(scope="module", params=[True, False], ids=["revolve", "plain"])
def planar_layers(planar, request) -> UrdfLayers:
    lay = urdf_layers(planar, 0.02, n_random=20_000, n_area_configs=5_000,
                      revolve=request.param)  # fmt: skip
    assert (lay.stats["revolution_axis_xy"] is not None) == request.param
    return lay


def test_planar_chain_is_the_annulus_arm(planar):
    q = _sample(planar, 1000, 3)
    r = np.linalg.norm(tool_points(planar, q)[:, :2], axis=1)
    want = np.hypot(0.3 + 0.2 * np.cos(q[:, 1]), 0.2 * np.sin(q[:, 1]))
    np.testing.assert_allclose(r, want, atol=1e-12)
    assert planar.body_names[-1] == "tip"


def test_planar_possible_holds_every_sample(planar, planar_layers):
    _check_possible(planar, planar_layers, 100_000, 10)


def test_planar_certain_has_witnesses(planar, planar_layers):
    _check_certain(planar, planar_layers, 2000)


def test_planar_workspace_against_the_annulus(planar_layers):
    """Possible holds every voxel meeting the annulus 0.1 <= r <= 0.5 (z = 0) and lies within
    target + a voxel diagonal of it; certain voxels all meet it."""
    lay = planar_layers
    d = lay.delta
    # the voxels whose centre square meets the annulus densely: sample it on a fine grid
    g = np.arange(-0.5, 0.5 + 1e-9, d / 4)
    x, y = np.meshgrid(g, g)
    r = np.hypot(x, y)
    m = (r >= 0.1) & (r <= 0.5)
    pts = np.stack([x[m], y[m], np.zeros(m.sum())], axis=1)
    assert lay.workspace_possible.contains(pts).all()
    slack = lay.target + d * math.sqrt(3)
    c = lay.workspace_possible.to_points()
    rc = np.hypot(c[:, 0], c[:, 1])
    assert (rc >= 0.1 - slack).all() and (rc <= 0.5 + slack).all()
    assert (np.abs(c[:, 2]) <= slack).all()
    c = lay.workspace_certain.to_points()
    rc = np.hypot(c[:, 0], c[:, 1])
    half = d * math.sqrt(2) / 2 + 1e-12
    assert (rc >= 0.1 - half).all() and (rc <= 0.5 + half).all()
    assert (np.abs(c[:, 2]) <= d / 2).all()
    # the certain set covers most of the annulus's voxels (dense sampling of the arm)
    ann = np.pi * (0.5**2 - 0.1**2) / d**2
    assert lay.workspace_certain.count > 0.5 * ann
    # and possible is not much larger than the annulus grown by the slack
    grown = np.pi * ((0.5 + slack) ** 2 - max(0.1 - slack, 0) ** 2) / d**2 * (2 * slack / d + 1)
    assert lay.workspace_possible.count < grown


def test_a_small_budget_stays_outer(planar):
    lay = urdf_layers(planar, 0.02, budget=16, n_random=2000, n_area_configs=500,
                      revolve=False)  # fmt: skip
    assert lay.stats["budget_hit"] and lay.stats["boxes_evaluated"] <= 16
    _check_possible(planar, lay, 20_000, 20)
    _check_certain(planar, lay, 500)


def test_narrowed_ranges_shrink_the_layers(planar, planar_layers):
    nar = load_urdf_chain(DATA / "planar_2link.urdf", limits={"shoulder": (0.0, 1.0)})
    lay = urdf_layers(nar, 0.02, n_random=5000, n_area_configs=2000)
    assert lay.workspace_possible.count < 0.5 * planar_layers.workspace_possible.count
    _check_possible(nar, lay, 20_000, 30)
    # every possible voxel lies within target + a voxel diagonal of a reachable point
    tree = cKDTree(tool_points(nar, _sample(nar, 100_000, 31)))
    dist, _ = tree.query(lay.workspace_possible.to_points())
    assert dist.max() <= lay.target + lay.delta * math.sqrt(3)


@pytest.mark.parametrize(
    "kw, field",
    [({"delta": 0.0}, "delta"), ({"delta": float("nan")}, "delta"),
     ({"delta": 0.02, "target": -1.0}, "target"), ({"delta": 0.02, "budget": 0}, "budget"),
     ({"delta": 0.02, "tool": "nope"}, "tool"), ({"delta": 1e-5, "budget": 10}, "--delta-mm")],
)  # fmt: skip
def test_bad_input_names_the_field(planar, kw, field):
    with pytest.raises(ValueError, match=field):
        urdf_layers(planar, **kw)


def test_ur5_possible_and_certain():
    """The shipped UR5 (tripod_ur5 ranges) at a coarse δ and a small budget: 10^6 random
    configurations all inside possible (20 points per link axis); witnesses re-checked."""
    pytest.importorskip("yourdfpy")
    from kinematics.params import ConfigError
    from kinematics.scene_file import load_cell

    try:
        cf = load_cell(SCENES / "tripod_ur5.toml")
    except ConfigError as e:  # example-robot-data not installed
        pytest.skip(str(e))
    ur5 = next(r for r in cf.cell.robots if r.name == "ur5")
    assert isinstance(ur5, UrdfChain)
    lay = urdf_layers(ur5, 0.05, budget=200_000, n_random=20_000, n_area_configs=5_000)
    assert lay.tool == "tool0"
    _check_possible(ur5, lay, 1_000_000, 40)
    _check_certain(ur5, lay, 2000)


def test_save_and_hash(planar, planar_layers, tmp_path):
    from coverings.urdf_layers import KINDS, layers_hash, save_urdf_layers
    from coverings.voxels import VoxelSet

    paths = save_urdf_layers(planar, planar_layers, tmp_path)
    key = layers_hash(planar, planar_layers)
    for kind, p in zip(KINDS, paths):
        vox, meta = VoxelSet.load(p, return_metadata=True)
        assert vox == getattr(planar_layers, kind)
        assert meta["hash"] == key and meta["kind"] == kind
    nar = load_urdf_chain(DATA / "planar_2link.urdf", limits={"shoulder": (0.0, 1.0)})
    assert layers_hash(nar, planar_layers) != key


def test_command_line(tmp_path):
    """urdf-covering writes the four sets; bad robot / scene / delta exit 2."""
    from commands.cli import main
    from coverings.voxels import VoxelSet

    scene = tmp_path / "planar.toml"
    scene.write_text(
        'schema_version = 2\nname = "planar"\n[[robots]]\nname = "arm2"\nkind = "urdf"\n'
        f'urdf = "{(DATA / "planar_2link.urdf").as_posix()}"\n'
        "mount = { position_mm = [0, 0, 0], rpy_deg = [0, 0, 0] }\n"
    )
    out = tmp_path / "layers"
    argv = ["urdf-covering", str(scene), "--robot", "arm2", "--delta-mm", "40", "--out", str(out)]
    assert main(argv) == 0
    vox = VoxelSet.load(out / "arm2_workspace_possible.npz")
    assert vox.count > 0 and vox.frame == "arm2_base"
    assert main([*argv[:3], "nope", *argv[4:]]) == 2
    assert main(["urdf-covering", str(tmp_path / "missing.toml"), "--robot", "arm2"]) == 2
    with pytest.raises(SystemExit) as e:
        main([*argv[:5], "0", *argv[6:]])
    assert e.value.code == 2


def test_hash_covers_the_options_that_change_the_sets(planar, planar_layers):
    from dataclasses import replace

    from coverings.urdf_layers import layers_hash

    key = layers_hash(planar, planar_layers)
    for k, v in (("revolve", not planar_layers.stats["revolve"]), ("seed", 1), ("n_random", 7),
                 ("area", False)):  # fmt: skip
        other = replace(planar_layers, stats={**planar_layers.stats, k: v})
        assert layers_hash(planar, other) != key, k
    # files written before the area flag was recorded keep their hash (area computed)
    old = {k: v for k, v in planar_layers.stats.items() if k != "area"}
    assert layers_hash(planar, replace(planar_layers, stats=old)) == key


def test_layers_without_area_are_never_taken_for_an_area(planar, tmp_path):
    """``area=False`` leaves the area sets empty: their files carry another hash, and
    ``saved_options`` reports it, so a placement cannot reuse them as an outer area."""
    from coverings.urdf_layers import layers_hash, save_urdf_layers, saved_options
    from coverings.voxels import VoxelSet

    lay = urdf_layers(planar, 0.04, n_random=2000, n_area_configs=500, area=False)
    assert lay.area_possible.count == 0 and lay.stats["area"] is False
    full = urdf_layers(planar, 0.04, n_random=2000, n_area_configs=500)
    assert layers_hash(planar, lay) != layers_hash(planar, full)
    p = [q for q in save_urdf_layers(planar, lay, tmp_path) if q.name.endswith("area_possible.npz")]
    vox, meta = VoxelSet.load(p[0], return_metadata=True)
    opts = saved_options(planar, vox.delta, meta)
    assert opts is not None and opts["area"] is False


def test_centred_layers_stay_outer(planar):
    """The paving with the mean-value form: every sample inside possible; never larger."""
    lay = urdf_layers(planar, 0.02, n_random=5000, n_area_configs=2000, centred=True)
    nat = urdf_layers(planar, 0.02, n_random=5000, n_area_configs=2000)
    _check_possible(planar, lay, 100_000, 41)
    assert lay.area_possible.count <= nat.area_possible.count
    assert lay.stats["centred"] and not nat.stats["centred"]
    from coverings.urdf_layers import layers_hash

    assert layers_hash(planar, lay) != layers_hash(planar, nat)
