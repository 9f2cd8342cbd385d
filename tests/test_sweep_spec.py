"""Sweep files (sweep.spec) and design generators (sweep.design)."""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest
from scipy.stats import qmc

from kinematics.config import ASSETS
from kinematics.params import ConfigError
from sweep.design import design_points, design_values, point_key
from sweep.spec import SpecError, apply_parameters, load_spec, scene_at, spec_from_dict
from sweep.tasks import mounting_error

SCENE = str(ASSETS / "scenes" / "paper.toml")


def base(**over):
    d = {
        "scene": SCENE,
        "parameters": {
            "placement.x_mm": {"min": -400, "max": -100, "steps": 4},
            "placement.lambda_deg": {"values": [100, 150]},
        },
        "outputs": {"placement": {"sets": {"current": ["current"]}}},
    }
    d.update(over)
    return d


def test_shipped_sweeps_load():
    for name in ("serial_placement", "tripod_design"):
        s = load_spec(ASSETS / "sweeps" / f"{name}.toml")
        assert s.name == name and s.hash == load_spec(ASSETS / "sweeps" / f"{name}.toml").hash


@pytest.mark.parametrize(
    "change, words",
    [
        (
            {"parameters": {"placement.x_mm": {"min": 5, "max": 1, "steps": 3}}},
            ['parameters."placement.x_mm"', "min = 5 mm", "max = 1 mm"],
        ),
        (
            {"parameters": {"placement.x_mm": {"min": 0, "max": 1}}},
            ['parameters."placement.x_mm".steps', "grid", "integer >= 1"],
        ),
        (
            {"parameters": {"placement.x_mm": {"min": 0, "max": 1, "steps": 0}}},
            ["placement.x_mm", "steps = 0", "[1, "],
        ),
        (
            {"parameters": {"tripod.leg_min_deg": {"values": [1]}}},
            ["tripod.leg_min_deg", "not a key of the scene"],
        ),
        ({"parameters": {"robot.x_mm": {"values": [1]}}}, ["robot.x_mm", "not a scene key"]),
        (
            {"parameters": {"placement.x_mm": {"values": [1, float("nan")]}}},
            ["values[1]", "finite number mm"],
        ),
        ({"parameters": {}}, ["[parameters]", "missing or empty"]),
        ({"design": {"kind": "latin"}}, ["design.kind", "grid", "sobol"]),
        ({"design": {"kind": "sobol", "n": 8}}, ["design.seed", "missing"]),
        ({"design": {"kind": "random", "seed": 1}}, ["design.n", "missing"]),
        ({"outputs": {}}, ["[outputs]", "nothing to compute"]),
        ({"outputs": {"volumes": ["tripod_volume"]}}, ["outputs.volumes", "tripod_volume"]),
        (
            {"outputs": {"placement": {"sets": {"a": ["Fig. 99"]}}}},
            ["outputs.placement.sets.a", "Fig. 99"],
        ),
        (
            {"outputs": {"shared_reach": "swept", "reach_zone_mm": [0, 0, 0, 1, 1]}},
            ["outputs.reach_zone_mm", "mm"],
        ),
        ({"outputs": {"trajectories": ["nope.toml"]}}, ["outputs.trajectories", "not found"]),
        ({"colour": "red"}, ["unknown key", "colour"]),
        ({"name": "../elsewhere"}, ["name = '../elsewhere'", "letters, digits"]),
        ({"scene": "missing.toml"}, ["scene", "not found"]),
    ],
)
def test_bad_specs_name_field_unit_range(change, words):
    d = base()
    for k, v in change.items():
        if k == "design":
            d[k] = v
            if v.get("kind") in ("random", "sobol"):  # ranges without steps
                d["parameters"] = {"placement.x_mm": {"min": -400, "max": -100}}
        else:
            d[k] = v
    with pytest.raises(SpecError) as exc:
        spec_from_dict(d)
    for w in words:
        assert w in str(exc.value), (w, str(exc.value))


def test_spec_hash_follows_what_results_depend_on():
    a = spec_from_dict(base())
    b = spec_from_dict(base(name="other", run={"points_per_task": 7}))
    assert a.hash == b.hash  # name and run options do not change results
    c = spec_from_dict(base(parameters={"placement.x_mm": {"values": [-300.0]}}))
    assert c.hash != a.hash


def test_parameters_map_to_scene_keys():
    s = spec_from_dict(base())
    sc = scene_at(s, {"placement.x_mm": -250.0, "placement.lambda_deg": 120.0})
    assert sc.pose.x_s == pytest.approx(-0.25) and sc.pose.lam == pytest.approx(math.radians(120))
    # named poses without their own x take the swept one; with their own, keep it
    assert sc.pose_named("Fig. 12a: links intersect").x_s == pytest.approx(-0.25)
    assert sc.pose_named("Fig. 13a placement: areas safe").x_s == pytest.approx(-0.3)
    d = apply_parameters(
        s.scene_data(), {"serial.joint_max_deg[1]": 55.0, "tripod.det_j_sign": 1.0}
    )
    assert d["serial"]["joint_max_deg"] == [60, 55.0, 180] and d["tripod"]["det_j_sign"] == 1
    assert s.scene_data()["serial"]["joint_max_deg"] == [60, 60, 180]  # the spec is unchanged
    with pytest.raises(ConfigError, match="leg_min_mm"):
        scene_at(s, {"tripod.leg_min_mm": 700.0})


def test_robot_mounted_inside_the_turntable_is_an_error():
    s = spec_from_dict(base())
    sc = scene_at(s, {"serial.base_height_mm": -20.0, "placement.x_mm": 0.0})
    assert "inside the turntable" in mounting_error(sc)
    assert mounting_error(scene_at(s, {})) is None


# ------------------------------------------------------------------------------ designs


def test_grid_is_the_full_product_last_parameter_fastest():
    s = spec_from_dict(base())
    pts = design_points(s)
    want = list(itertools.product([-400, -300, -200, -100], [100, 150]))
    assert [(p.params["placement.x_mm"], p.params["placement.lambda_deg"]) for p in pts] == want
    assert len({p.key for p in pts}) == len(pts)
    assert [p.index for p in pts] == list(range(len(pts)))


def test_grid_single_step_is_the_midpoint():
    s = spec_from_dict(base(parameters={"placement.x_mm": {"min": -400, "max": -100, "steps": 1}}))
    assert design_values(s)[:, 0].tolist() == [-250.0]


def test_point_key_is_exact_and_order_free():
    a = point_key({"a.x_mm": 0.1, "b.y_mm": 2.0})
    assert a == point_key({"b.y_mm": 2.0, "a.x_mm": 0.1})
    assert a != point_key({"a.x_mm": 0.1 + 1e-16 * 2, "b.y_mm": 2.0})


@pytest.mark.parametrize("kind", ["random", "sobol"])
def test_sampled_designs_are_seeded_and_in_range(kind):
    prm = {
        "placement.x_mm": {"min": -400, "max": -100},
        "placement.lambda_deg": {"values": [0, 90, 180]},
    }
    s = spec_from_dict(base(design={"kind": kind, "n": 64, "seed": 7}, parameters=prm))
    v = design_values(s)
    assert v.shape == (64, 2)
    assert ((v[:, 0] >= -400) & (v[:, 0] < -100)).all()
    assert set(v[:, 1]) <= {0.0, 90.0, 180.0} and len(set(v[:, 1])) == 3
    assert np.array_equal(v, design_values(s))  # same seed, same points
    s2 = spec_from_dict(base(design={"kind": kind, "n": 64, "seed": 8}, parameters=prm))
    assert not np.array_equal(v, design_values(s2))


def test_sobol_design_is_scipy_scrambled_sobol():
    prm = {"placement.x_mm": {"min": -400, "max": -100}, "placement.y_mm": {"min": 0, "max": 10}}
    s = spec_from_dict(base(design={"kind": "sobol", "n": 32, "seed": 3}, parameters=prm))
    u = qmc.Sobol(2, scramble=True, seed=np.random.default_rng(3)).random(32)
    ref = np.stack([-400 + 300 * u[:, 0], 10 * u[:, 1]], axis=1)
    assert np.allclose(design_values(s), ref)
    # the balance property of a base-2 net: each half of each axis holds n/2 points
    for j in range(2):
        assert (u[:, j] < 0.5).sum() == 16
