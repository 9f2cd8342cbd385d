"""``optimize placement`` (sweep.optimize): the reported optimum against a brute-force grid
evaluated independently with the placement checker; the scene file it writes."""

from __future__ import annotations

import itertools
import math

import pytest

from coverings.placement import PlacementChecker, placement_areas
from coverings.store import load_layers
from kinematics.config import load_scene
from kinematics.params import DEG, MM
from sweep.optimize import Axis, Problem, optimize_placement, set_scene_keys, write_best_scene
from sweep.run import make_executor
from sweep.spec import SpecError

# λ from 90° to 180°, x_s and y_s around the paper's Fig. 13 placements
AXES = (
    Axis("x", -500.0, -100.0, 100.0, 50.0, "mm"),
    Axis("y", -400.0, 0.0, 100.0, 50.0, "mm"),
    Axis("lambda", 90.0, 180.0, 30.0, 7.5, "deg"),
)


@pytest.fixture(scope="module")
def checker():
    scene = load_scene()
    layers, _ = load_layers(scene)
    return PlacementChecker(scene, *placement_areas(scene, layers))


@pytest.fixture(scope="module")
def result():
    problem = Problem(scene=None, axes=AXES, objective="distance", require="safe", radius=2)
    with make_executor("synchronous") as ex:
        return optimize_placement(problem, ex)


def test_optimum_beats_a_brute_force_grid_around_it(result, checker):
    """Minimal distance Δ between the technological areas among safe placements: no point of
    a 5 × 5 × 5 grid of final steps around the optimum is safe and closer."""
    best = result.best[0]
    x0, y0, l0 = (best[k] for k in ("placement.x_mm", "placement.y_mm", "placement.lambda_deg"))
    ref = checker.check(x0 * MM, y0 * MM, l0 * DEG)
    assert ref.verdict == "safe"
    assert best["placement.required.distance_mm"] == pytest.approx(ref.distance / MM, abs=1e-9)
    n_checked = 0
    for i, j, k in itertools.product(range(-2, 3), repeat=3):
        x, y, lam = x0 + 50 * i, y0 + 50 * j, l0 + 7.5 * k
        if not (-500 <= x <= -100 and -400 <= y <= 0 and 90 <= lam <= 180):
            continue
        r = checker.check(x * MM, y * MM, lam * DEG)
        n_checked += 1
        if r.verdict == "safe":
            assert r.distance >= ref.distance - 1e-12, (x, y, lam)
    assert n_checked >= 27
    # and not a trivial optimum: it is within a few δ of the threshold, and the coarse
    # grid alone did not find it
    assert ref.distance < checker.threshold + 20 * MM
    assert result.evaluated > result.coarse_points


def test_optimum_is_at_least_the_best_coarse_point(result, checker):
    coarse = [
        r for c, r in result.table.items() if all(c[a] % AXES[a].ratio == 0 for a in range(3))
    ]
    safe = [
        r["placement.required.distance_mm"]
        for r in coarse
        if r["placement.required.verdict"] == "safe"
    ]
    assert len(coarse) == result.coarse_points == 5 * 5 * 4
    assert result.best[0]["placement.required.distance_mm"] <= min(safe)


def test_written_scene_has_the_best_placement(result, tmp_path):
    problem = result.problem
    path = write_best_scene(problem, result.best[0], tmp_path / "best.toml")
    sc = load_scene(path)
    b = result.best[0]
    assert sc.pose.x_s == pytest.approx(b["placement.x_mm"] * MM)
    assert sc.pose.lam == pytest.approx(b["placement.lambda_deg"] * DEG)
    assert sc.tripod == load_scene().tripod and len(sc.poses) == len(load_scene().poses)
    text = path.read_text()
    assert "# R (Section 6)" in text  # comments kept


def test_set_scene_keys_adds_missing_keys_and_tables():
    text = "name = 'x'\n[placement]\nx_mm = 1  # c\n[[poses]]\nx_mm = 5\n"
    out = set_scene_keys(text, {"placement.x_mm": -2.5, "placement.y_mm": 3, "pose.z_mm": 4})
    assert "x_mm = -2.5  # c" in out and "y_mm = 3" in out and "[pose]\nz_mm = 4" in out
    assert "[[poses]]\nx_mm = 5" in out


def test_bad_problems():
    with pytest.raises(SpecError, match="whole multiple"):
        Axis("--x-range-mm", 0, 100, 30, 20, "mm")
    with pytest.raises(SpecError, match="final step"):
        Axis("--x-range-mm", 0, 100, 30, 0, "mm")
    with pytest.raises(SpecError, match="objective"):
        Problem(None, AXES, objective="volume")
    assert math.isfinite(AXES[2].value(3))
