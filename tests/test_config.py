"""Tests of ``kinematics.config`` and the validation in ``kinematics.params``.

Every invalid value (negative or zero length, l_min ≥ l_max, NaN / inf, reversed or
out-of-bound range, unknown key, wrong type, bad schema_version) raises ConfigError
whose message names the key and its unit; the paper's file survives a round trip through
a TOML writer; the paper's defaults and Section 8 poses are what the paper says.
"""

from __future__ import annotations

import copy
import dataclasses
import json
import logging
import math
import re
import sys
from pathlib import Path

import pytest

from kinematics.config import (
    DEFAULT_SCENE,
    configuration_to_edge,
    load_scene,
    scene_from_dict,
)
from kinematics.params import (
    DEG,
    MM,
    Q_DOMAIN,
    Q_FIELDS,
    RANGE_TOL,
    ConfigError,
    Configuration,
    Scene,
    SerialParams,
    TripodParams,
    from_edge_units,
    to_edge_units,
)

PAPER_SCHEMA1 = Path(__file__).parent / "data" / "paper_schema1.toml"

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib


@pytest.fixture
def paper_dict():
    # the schema-1 layout (assets/scenes/paper.toml is schema 2, tests/test_scene_file.py)
    return tomllib.loads(PAPER_SCHEMA1.read_text(encoding="utf-8"))


# ----------------------------------------------------------------------------------------
# the paper's scene


def test_paper_defaults():
    sc = load_scene()
    assert load_scene(DEFAULT_SCENE) == sc
    tp, ss = sc.tripod, sc.serial
    assert tp.base_radius == pytest.approx(0.4) and tp.platform_radius == pytest.approx(0.1)
    assert tp.tool_offset == pytest.approx(0.1)
    assert (tp.leg_min, tp.leg_max) == pytest.approx((0.3, 0.6))
    assert ss.link_lengths == pytest.approx((0.4, 0.265, 0.035))
    assert ss.joint_min == pytest.approx((math.pi / 6, math.pi / 6, -math.pi))
    assert ss.joint_max == pytest.approx((math.pi / 3, math.pi / 3, math.pi))
    assert tp.det_sign == -1 and isinstance(tp.det_sign, int)
    assert sc.covering.delta == pytest.approx(5 * MM)
    assert sc.tripod.phi_range == pytest.approx((0.0, math.pi / 2))
    # the dataclass defaults agree with the file
    assert _close(TripodParams(), tp)
    assert _close(SerialParams(), ss)


def test_paper_section8_poses():
    sc = load_scene()
    names = [p.name for p in sc.poses]
    assert len(names) == 6 and names[0].startswith("Fig. 12a")
    common = dict(z=0.5, psi=0.0, theta=0.0, phi=78 * DEG, x_s=-0.1, y_s=-0.1)
    want = [
        dict(lam=110 * DEG, theta1=30 * DEG, theta2=35 * DEG, theta3=-20 * DEG),
        dict(lam=110 * DEG, theta1=40 * DEG, theta2=40 * DEG, theta3=10 * DEG),
        dict(lam=60 * DEG, theta1=30 * DEG, theta2=35 * DEG, theta3=-20 * DEG),
    ]
    for pose, w in zip(sc.poses[:3], want):
        for k, v in {**common, **w}.items():
            assert getattr(pose.config, k) == pytest.approx(v, abs=1e-15), (pose.name, k)
    assert [p.expect for p in sc.poses[:3]] == ["links", "free", "turntable"]
    # Fig. 13 placements (problem 2)
    for pose, (x, y, lam) in zip(sc.poses[3:], [(-300, -200, 150), (-200, -200, 100),
                                                 (-100, -100, 45)]):  # fmt: skip
        assert (pose.config.x_s, pose.config.y_s, pose.config.lam) == pytest.approx(
            (x * MM, y * MM, lam * DEG)
        )
    assert sc.pose_named(names[1]) == sc.poses[1].config
    with pytest.raises(KeyError, match="no pose named"):
        sc.pose_named("Fig. 99")


def test_empty_dict_gives_defaults():
    sc = scene_from_dict({}, source="empty.toml")
    assert sc.name == "empty"
    assert _close(sc.tripod, TripodParams()) and _close(sc.serial, SerialParams())
    assert sc.poses == () and sc.obstacles == ()


# ----------------------------------------------------------------------------------------
# round trip through a TOML writer


def _toml_value(v) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        return "nan" if math.isnan(v) else repr(v)
    if isinstance(v, str):
        return json.dumps(v, ensure_ascii=False)
    if isinstance(v, list | tuple):
        return "[" + ", ".join(_toml_value(x) for x in v) + "]"
    raise TypeError(v)


def to_toml(data: dict) -> str:
    """Minimal TOML writer: scalars, lists, tables, arrays of tables."""
    lines = [f"{k} = {_toml_value(v)}" for k, v in data.items() if not isinstance(v, dict | list)]
    lines += [f"{k} = {_toml_value(v)}" for k, v in data.items()
              if isinstance(v, list) and not (v and isinstance(v[0], dict))]  # fmt: skip
    for k, v in data.items():
        if isinstance(v, dict):
            lines.append(f"\n[{k}]")
            lines += [f"{kk} = {_toml_value(vv)}" for kk, vv in v.items()]
        elif isinstance(v, list) and v and isinstance(v[0], dict):
            for item in v:
                lines.append(f"\n[[{k}]]")
                lines += [f"{kk} = {_toml_value(vv)}" for kk, vv in item.items()]
    return "\n".join(lines) + "\n"


def scene_to_dict(sc: Scene) -> dict:
    """The scene in the file schema (edge units), written independently of config.py."""
    tp, tt, ss, pr, cv = sc.tripod, sc.turntable, sc.serial, sc.placement_ranges, sc.covering
    mm = lambda v: v / MM  # noqa: E731
    deg = lambda v: v / DEG  # noqa: E731
    return {
        "schema_version": 1,
        "name": sc.name,
        "tripod": {
            "base_radius_mm": mm(tp.base_radius),
            "platform_radius_mm": mm(tp.platform_radius),
            "tool_offset_mm": mm(tp.tool_offset),
            "leg_min_mm": mm(tp.leg_min),
            "leg_max_mm": mm(tp.leg_max),
            "link_diameter_mm": mm(tp.link_diameter),
            "base_offset_x_mm": mm(tp.base_offset_x),
            "base_offset_y_mm": mm(tp.base_offset_y),
            "joint_angle_min_deg": deg(tp.joint_angle_min),
            "joint_angle_max_deg": deg(tp.joint_angle_max),
            "det_j_sign": tp.det_sign,
            "z_min_mm": mm(tp.z_range[0]),
            "z_max_mm": mm(tp.z_range[1]),
            "psi_min_deg": deg(tp.psi_range[0]),
            "psi_max_deg": deg(tp.psi_range[1]),
            "theta_min_deg": deg(tp.theta_range[0]),
            "theta_max_deg": deg(tp.theta_range[1]),
            "phi_min_deg": deg(tp.phi_range[0]),
            "phi_max_deg": deg(tp.phi_range[1]),
        },
        "turntable": {
            "size_x_mm": mm(tt.size_x),
            "size_y_mm": mm(tt.size_y),
            "thickness_mm": mm(tt.thickness),
            "centre_x_mm": mm(tt.centre_x),
            "centre_y_mm": mm(tt.centre_y),
        },
        "serial": {
            "link_lengths_mm": [mm(v) for v in ss.link_lengths],
            "joint_min_deg": [deg(v) for v in ss.joint_min],
            "joint_max_deg": [deg(v) for v in ss.joint_max],
            "link_diameter_mm": mm(ss.link_diameter),
            "base_height_mm": mm(ss.base_height),
            "plane_offset_deg": deg(ss.plane_offset),
            "lambda_sign": ss.lambda_sign,
        },
        "placement": {
            "x_min_mm": mm(pr.x_range[0]),
            "x_max_mm": mm(pr.x_range[1]),
            "y_min_mm": mm(pr.y_range[0]),
            "y_max_mm": mm(pr.y_range[1]),
            "lambda_min_deg": deg(pr.lam_range[0]),
            "lambda_max_deg": deg(pr.lam_range[1]),
        },
        "pose": configuration_to_edge(sc.pose),
        "covering": {
            "delta_mm": mm(cv.delta),
            "angle_scale_mm_per_rad": mm(cv.angle_scale),
            "phi_step_deg": deg(cv.phi_step),
        },
        "poses": [
            {"name": p.name, "expect": p.expect, **configuration_to_edge(p.config)}
            for p in sc.poses
        ],
        "obstacles": [
            {"name": b.name, "min_mm": [mm(v) for v in b.lo], "max_mm": [mm(v) for v in b.hi]}
            for b in sc.obstacles
        ],
    }


def _close(a, b, rel=1e-14) -> bool:
    """Dataclasses / tuples / floats equal up to relative rounding."""
    if dataclasses.is_dataclass(a):
        return type(a) is type(b) and all(
            _close(getattr(a, f.name), getattr(b, f.name), rel) for f in dataclasses.fields(a)
        )
    if isinstance(a, tuple | list):
        return len(a) == len(b) and all(_close(x, y, rel) for x, y in zip(a, b))
    if isinstance(a, float) or isinstance(b, float):
        return math.isclose(a, b, rel_tol=rel, abs_tol=1e-18)
    return a == b


def test_round_trip_of_the_paper_file(tmp_path, paper_dict):
    sc = load_scene()
    sc2 = scene_from_dict(scene_to_dict(sc), source="paper.toml")
    assert _close(sc, sc2)
    path = tmp_path / "paper.toml"
    path.write_text(to_toml(scene_to_dict(sc)), encoding="utf-8")
    sc3 = load_scene(path)
    assert _close(sc, sc3)
    assert sc3.geometry_hash() == sc.geometry_hash()
    # and the raw file's numbers come back out unchanged (edge units)
    back = scene_to_dict(sc)
    for table in ("tripod", "turntable", "serial", "covering"):
        for k, v in paper_dict[table].items():
            assert back[table][k] == pytest.approx(v, abs=1e-12), (table, k)
    # a changed geometry changes the hash
    sc4 = dataclasses.replace(sc, tripod=dataclasses.replace(sc.tripod, leg_max=0.61))
    assert sc4.geometry_hash() != sc.geometry_hash()
    assert sc4.geometry_hash("serial") == sc.geometry_hash("serial")


def test_edge_units():
    for f in Q_FIELDS:
        assert from_edge_units(f, to_edge_units(f, 0.123)) == pytest.approx(0.123, rel=1e-15)
    assert to_edge_units("z", 0.5) == pytest.approx(500)
    assert to_edge_units("psi", math.pi) == pytest.approx(180)
    c = Configuration(z=0.25, lam=math.pi / 2)
    edge = configuration_to_edge(c)
    assert edge["z_mm"] == pytest.approx(250) and edge["lambda_deg"] == pytest.approx(90)
    assert Configuration.from_array(c.as_array()) == c


# ----------------------------------------------------------------------------------------
# invalid values

# (table or None for the top level, key, value, what the message must contain)
INVALID = [
    ("tripod", "base_radius_mm", -400, "tripod.base_radius_mm = -400 mm"),
    ("tripod", "base_radius_mm", 0, "tripod.base_radius_mm = 0 mm"),
    ("tripod", "platform_radius_mm", -1, "tripod.platform_radius_mm = -1 mm"),
    ("tripod", "tool_offset_mm", 0, "tripod.tool_offset_mm = 0 mm"),
    ("tripod", "link_diameter_mm", -30, "tripod.link_diameter_mm = -30 mm"),
    ("tripod", "base_radius_mm", math.nan, "tripod.base_radius_mm = nan"),
    ("tripod", "leg_max_mm", math.inf, "tripod.leg_max_mm = inf"),
    ("tripod", "base_offset_x_mm", -math.inf, "tripod.base_offset_x_mm = -inf"),
    ("tripod", "base_radius_mm", "400", "tripod.base_radius_mm: expected a number"),
    ("tripod", "leg_min_mm", True, "tripod.leg_min_mm: expected a number"),
    ("tripod", "leg_min_mm", [300], "tripod.leg_min_mm: expected a number"),
    ("tripod", "leg_min_mm", 700, "tripod.leg_min_mm = 700 mm must be < tripod.leg_max_mm"),
    ("tripod", "leg_min_mm", 600, "tripod.leg_min_mm = 600 mm must be < tripod.leg_max_mm"),
    ("tripod", "leg_max_mm", -5, "tripod.leg_max_mm = -5 mm"),
    ("tripod", "joint_angle_min_deg", 175, "tripod.joint_angle_[min|max]_deg: range [175 deg"),
    ("tripod", "joint_angle_max_deg", 200, "tripod.joint_angle_[min|max]_deg: range [10 deg"),
    ("tripod", "joint_angle_min_deg", -5, "tripod.joint_angle_[min|max]_deg: range [-5 deg"),
    ("tripod", "det_j_sign", 0, "tripod.det_j_sign = 0"),
    ("tripod", "det_j_sign", 2, "tripod.det_j_sign = 2"),
    ("tripod", "det_j_sign", -1.5, "tripod.det_j_sign = -1.5"),
    ("tripod", "det_j_sign", 0.5, "tripod.det_j_sign = 0.5"),
    ("tripod", "z_min_mm", 800, "tripod.z_[min|max]_mm: range [800 mm, 700 mm]"),
    ("tripod", "psi_min_deg", 95, "tripod.psi_[min|max]_deg: range [95 deg, 90 deg]"),
    ("tripod", "theta_max_deg", -90, "tripod.theta_[min|max]_deg: range [-90 deg, -90 deg]"),
    ("tripod", "phi_max_deg", 100, "tripod.phi_[min|max]_deg: range [0 deg, 100 deg]"),
    ("tripod", "radius_mm", 3, "[tripod]: unknown key(s) ['radius_mm']"),
    ("tripod", "base_radius", 400, "[tripod]: unknown key(s) ['base_radius']"),
    ("turntable", "size_x_mm", 0, "turntable.size_x_mm = 0 mm"),
    ("turntable", "size_y_mm", -1, "turntable.size_y_mm = -1 mm"),
    ("turntable", "thickness_mm", -40, "turntable.thickness_mm = -40 mm"),
    ("turntable", "centre_x_mm", math.nan, "turntable.centre_x_mm = nan"),
    ("turntable", "centre_y_deg", 0, "[turntable]: unknown key(s) ['centre_y_deg']"),
    ("serial", "link_lengths_mm", [400, -265, 35], "serial.link_lengths_mm[1] = -265 mm"),
    ("serial", "link_lengths_mm", [0, 265, 35], "serial.link_lengths_mm[0] = 0 mm"),
    ("serial", "link_lengths_mm", [400, 265], "serial.link_lengths_mm: expected a list of 3"),
    ("serial", "link_lengths_mm", 400, "serial.link_lengths_mm: expected a list of 3"),
    ("serial", "link_lengths_mm", [400, "a", 35], "serial.link_lengths_mm[1] = 'a'"),
    ("serial", "link_lengths_mm", [400, math.nan, 35], "serial.link_lengths_mm[1] = nan"),
    ("serial", "joint_min_deg", [60, 30, -180], "serial.joint_[min|max]_deg[0]: range [60 deg"),
    ("serial", "joint_max_deg", [60, 60, 200], "serial.joint_[min|max]_deg[2]: range [-180 deg"),
    ("serial", "joint_max_deg", [60, 20, 180], "serial.joint_[min|max]_deg[1]: range [30 deg"),
    ("serial", "link_diameter_mm", 0, "serial.link_diameter_mm = 0 mm"),
    ("serial", "base_height_mm", math.nan, "serial.base_height_mm = nan"),
    ("serial", "plane_offset_deg", "x", "serial.plane_offset_deg: expected a number"),
    ("serial", "lambda_sign", 0, "serial.lambda_sign = 0"),
    ("serial", "lambda_sign", -0.5, "serial.lambda_sign = -0.5"),
    ("serial", "lambda_sign", "cw", "serial.lambda_sign: expected a number"),
    ("placement", "x_min_mm", 1000, "placement.x_[min|max]_mm: range [1000 mm, 1000 mm]"),
    ("placement", "y_max_mm", -2000, "placement.y_[min|max]_mm: range [-1000 mm, -2000 mm]"),
    ("placement", "lambda_min_deg", -400, "placement.lambda_[min|max]_deg: range [-400 deg"),
    ("placement", "x_mm", math.nan, "placement.x_mm = nan"),
    ("placement", "y_mm", "a", "placement.y_mm: expected a number"),
    ("placement", "lambda_deg", math.inf, "placement.lambda_deg = inf"),
    ("pose", "z_mm", math.nan, "pose.z_mm = nan"),
    ("pose", "phi_deg", math.inf, "pose.phi_deg = inf"),
    ("pose", "psi_deg", "0", "pose.psi_deg: expected a number"),
    ("pose", "zz_mm", 1, "[pose]: unknown key(s) ['zz_mm']"),
    ("pose", "z", 500, "[pose]: unknown key(s) ['z']"),
    ("covering", "delta_mm", 0, "covering.delta_mm = 0 mm"),
    ("covering", "delta_mm", 500, "covering.delta_mm = 500 mm: must be <= 200 mm"),
    ("covering", "angle_scale_mm_per_rad", -1, "covering.angle_scale_mm_per_rad = -1 mm"),
    ("covering", "phi_step_deg", 0, "covering.phi_step_deg = 0 deg"),
    (None, "schema_version", 3, "schema_version = 3, this program reads 1 and 2"),
    (None, "schema_version", 0, "schema_version = 0, this program reads 1 and 2"),
    (None, "schema_version", 1.5, "schema_version = 1.5, this program reads 1 and 2"),
    (None, "schema_version", "1", "schema_version: expected a number"),
    (None, "name", 3, "name: expected a string"),
    (None, "foo", 1, "unknown key(s) ['foo']"),
    (None, "tripod", 5, "[tripod]: expected a table"),
    (None, "poses", {"name": "x"}, "[[poses]]: expected an array of tables"),
    (None, "obstacles", 3, "[[obstacles]]: expected an array of tables"),
]


def _unit(key: str) -> str:
    m = re.search(r"_(mm|deg)\b", key)
    return m.group(1) if m else ""


@pytest.mark.parametrize(("table", "key", "value", "expect"), INVALID)
def test_invalid_value(paper_dict, table, key, value, expect):
    data = copy.deepcopy(paper_dict)
    (data[table] if table else data)[key] = value
    with pytest.raises(ConfigError) as exc:
        scene_from_dict(data)
    msg = str(exc.value)
    assert expect in msg
    unit = _unit(key)
    if unit:  # the key (with its unit suffix) is named, and numbers carry the unit
        assert unit in msg
        for num in re.findall(r"= (-?\d+(?:\.\d+)?)\b(?! *[\])])", msg):
            assert re.search(rf"= {re.escape(num)} {unit}", msg), msg


POSES_AND_OBSTACLES = [
    (lambda d: d["poses"][0].update(theta1_deg=math.nan), "poses[0].theta1_deg = nan"),
    (lambda d: d["poses"][1].update(lambda_deg="x"), "poses[1].lambda_deg: expected a number"),
    (lambda d: d["poses"][0].update(foo_deg=1), "[poses[0]]: unknown key(s) ['foo_deg']"),
    (lambda d: d["poses"].append(dict(d["poses"][0])), "poses: duplicate names"),
    (
        lambda d: d.update(obstacles=[{"name": "b", "min_mm": [0, 0, 0], "max_mm": [0, 1, 1]}]),
        "obstacles[b]: min_mm[0] = 0 mm must be < max_mm[0] = 0 mm",
    ),
    (
        lambda d: d.update(obstacles=[{"name": "b", "min_mm": [0, 5, 0], "max_mm": [1, 1, 1]}]),
        "obstacles[b]: min_mm[1] = 5 mm must be < max_mm[1] = 1 mm",
    ),
    (
        lambda d: d.update(obstacles=[{"name": "b", "min_mm": [0, 0], "max_mm": [1, 1, 1]}]),
        "obstacles[0].min_mm: expected a list of 3 numbers",
    ),
    (
        lambda d: d.update(
            obstacles=[{"name": "b", "min_mm": [0, 0, math.nan], "max_mm": [1, 1, 1]}]
        ),
        "obstacles[0].min_mm[2] = nan",
    ),
    (
        lambda d: d.update(obstacles=[{"name": "b", "min_mm": [0, 0, 0]}]),
        "obstacles[0].max_mm: missing (required, a list of 3 numbers)",
    ),
    (
        lambda d: d.update(
            obstacles=[{"name": "b", "min_mm": [0, 0, 0], "max_mm": [1, 1, 1], "colour": 1}]
        ),
        "[obstacles[0]]: unknown key(s) ['colour']",
    ),
    (
        lambda d: d.update(obstacles=[{"name": "b", "min_mm": [0, 0, 0], "max_mm": [1, 1, 1]}] * 2),
        "obstacles: duplicate names in ['b', 'b']",
    ),
]


@pytest.mark.parametrize(("edit", "expect"), POSES_AND_OBSTACLES)
def test_invalid_poses_and_obstacles(paper_dict, edit, expect):
    data = copy.deepcopy(paper_dict)
    edit(data)
    with pytest.raises(ConfigError, match=re.escape(expect)):
        scene_from_dict(data)


def test_files(tmp_path):
    with pytest.raises(ConfigError, match="scene file not found"):
        load_scene(tmp_path / "missing.toml")
    bad = tmp_path / "bad.toml"
    bad.write_text("[tripod\nbase_radius_mm = 1\n", encoding="utf-8")
    with pytest.raises(ConfigError, match="not valid TOML"):
        load_scene(bad)
    nan = tmp_path / "nan.toml"
    nan.write_text("[tripod]\nleg_max_mm = nan\n", encoding="utf-8")
    with pytest.raises(ConfigError, match=re.escape("tripod.leg_max_mm = nan")):
        load_scene(nan)


def test_dataclass_validation_names_field_and_unit():
    """The dataclasses validate on their own (used by the GUI and by replace())."""
    cases = [
        (lambda: TripodParams(base_radius=-0.4), "tripod.base_radius_mm = -400 mm"),
        (lambda: TripodParams(leg_min=0.6, leg_max=0.3), "tripod.leg_min_mm = 600 mm"),
        (lambda: TripodParams(psi_range=(1.0, -1.0)), "tripod.psi_[min|max]_deg"),
        (lambda: SerialParams(link_lengths=(0.4, 0.2)), "serial.link_lengths_mm: need 3"),
        (lambda: SerialParams(link_diameter=math.nan), "serial.link_diameter_mm = nan mm"),
        (lambda: Configuration(z=math.nan), "pose.z = nan mm"),
        (lambda: Configuration(psi=math.inf), "pose.psi = inf deg"),
        (lambda: Configuration().replace(zz=1.0), "unknown field(s) ['zz']"),
        (lambda: Configuration.from_array([0.0] * 9), "need 10 values"),
    ]
    for make, expect in cases:
        with pytest.raises(ConfigError, match=re.escape(expect)):
            make()
    with pytest.raises(dataclasses.FrozenInstanceError):
        TripodParams().leg_min = 0.1  # type: ignore[misc]


# ----------------------------------------------------------------------------------------
# missing keys: an error, or a default said once


def _defaults_logged(caplog, data, source, level=logging.WARNING) -> list[str]:
    """Messages of kinematics.config at ``level`` while reading ``data``."""
    caplog.clear()
    with caplog.at_level(logging.DEBUG, logger="kinematics.config"):
        scene_from_dict(copy.deepcopy(data), source=source)
    return [r.getMessage() for r in caplog.records if r.levelno == level]


def test_the_paper_file_takes_no_default(caplog):
    with caplog.at_level(logging.DEBUG, logger="kinematics.config"):
        load_scene()
    assert not [r for r in caplog.records if "default" in r.getMessage()]


def test_every_default_is_logged_once(caplog, paper_dict):
    msgs = _defaults_logged(caplog, {}, "empty-once.toml")
    assert len(msgs) == 1, msgs
    msg = msgs[0]
    # every key of every table, with its unit and value, and the missing tables
    for key in ("tripod.base_radius_mm = 400", "tripod.psi_min_deg = -90",
                "serial.link_lengths_mm = [400, 265, 35]", "turntable.thickness_mm = 40",
                "covering.delta_mm = 5", "placement.x_min_mm = -1000", "pose.z_mm = 500",
                "placement.lambda_deg = 150", "[tripod] (the whole table", "[covering]",
                "schema_version = 1"):  # fmt: skip
        assert key in msg, (key, msg)
    # the count is the list's length, and the list names every key of the paper's tables
    n = int(re.search(r": (\d+) key\(s\)", msg)[1])
    entries = msg.split("quietly): ", 1)[1].split("; ")
    assert n == len(entries)
    for table, keys in paper_dict.items():
        if isinstance(keys, dict):
            for k in keys:
                assert any(e.split(" = ")[0].endswith(f".{k}") for e in entries), (table, k)
    assert 'defaults = "built-in"' in msg  # how to take them quietly
    # the same file again in this process: said once
    assert _defaults_logged(caplog, {}, "empty-once.toml") == []
    # one key left out of the paper's file: exactly that key
    data = copy.deepcopy(paper_dict)
    del data["tripod"]["link_diameter_mm"]
    msgs = _defaults_logged(caplog, data, "no-diameter.toml")
    assert len(msgs) == 1 and msgs[0].endswith(": tripod.link_diameter_mm = 30")
    assert msgs[0].startswith("no-diameter.toml: 1 key(s) not in the file took built-in")


def test_defaults_asked_for_are_info(caplog, paper_dict):
    data = {"defaults": "built-in", "tripod": {"tool_offset_mm": 120}}
    assert _defaults_logged(caplog, data, "asked.toml", logging.WARNING) == []
    info = _defaults_logged(caplog, data, "asked2.toml", logging.INFO)
    assert len(info) == 1 and "tripod.base_radius_mm = 400" in info[0]
    assert "tripod.tool_offset_mm" not in info[0]
    sc = scene_from_dict(copy.deepcopy(data), source="asked3.toml")
    assert sc.tripod.tool_offset == pytest.approx(0.12)
    with pytest.raises(ConfigError, match=re.escape("defaults = 'paper': the only value")):
        scene_from_dict({"defaults": "paper"})


HALF = [
    ("tripod", "leg_max_mm", "tripod.leg_max_mm: missing while tripod.leg_min_mm is given"),
    ("tripod", "psi_min_deg", "tripod.psi_min_deg: missing while tripod.psi_max_deg is given"),
    ("tripod", "z_max_mm", "tripod.z_max_mm: missing while tripod.z_min_mm"),
    ("tripod", "theta_max_deg", "tripod.theta_max_deg: missing"),
    ("tripod", "phi_min_deg", "tripod.phi_min_deg: missing"),
    ("tripod", "joint_angle_max_deg", "tripod.joint_angle_max_deg: missing"),
    ("serial", "joint_min_deg", "serial.joint_min_deg: missing while serial.joint_max_deg"),
    ("placement", "x_max_mm", "placement.x_max_mm: missing while placement.x_min_mm"),
    ("placement", "y_min_mm", "placement.y_min_mm: missing"),
    ("placement", "lambda_min_deg", "placement.lambda_min_deg: missing"),
]


@pytest.mark.parametrize(("table", "key", "expect"), HALF)
def test_half_a_range_is_an_error(paper_dict, table, key, expect):
    data = copy.deepcopy(paper_dict)
    del data[table][key]
    with pytest.raises(ConfigError, match=re.escape(expect)) as exc:
        scene_from_dict(data)
    assert "both ends of a range or neither" in str(exc.value)
    # both ends missing: the built-in range, said
    other = key.replace("_min_", "_max_") if "_min_" in key else key.replace("_max_", "_min_")
    if key in ("leg_max_mm",):
        other = "leg_min_mm"
    del data[table][other]
    scene_from_dict(data, source=f"both-{key}.toml")


def test_names_of_poses_and_obstacles_are_required(paper_dict):
    data = copy.deepcopy(paper_dict)
    del data["poses"][2]["name"]
    with pytest.raises(ConfigError, match=re.escape("poses[2].name: missing (required")):
        scene_from_dict(data)
    data = copy.deepcopy(paper_dict)
    data["obstacles"] = [{"min_mm": [0, 0, 0], "max_mm": [1, 1, 1]}]
    with pytest.raises(ConfigError, match=re.escape("obstacles[0].name: missing (required")):
        scene_from_dict(data)
    # expect is optional (no expected outcome), not a default
    data = copy.deepcopy(paper_dict)
    del data["poses"][0]["expect"]
    assert scene_from_dict(data).poses[0].expect == ""


# ----------------------------------------------------------------------------------------
# poses inside the scene's ranges


@pytest.mark.parametrize(
    ("edit", "expect"),
    [
        (lambda d: d["pose"].update(theta1_deg=500),
         "pose.theta1_deg = 500 deg: outside the scene's range [30, 60] deg "
         "(serial.joint_[min|max]_deg[0]"),
        (lambda d: d["pose"].update(psi_deg=170),
         "pose.psi_deg = 170 deg: outside the scene's range [-90, 90] deg (tripod.psi_"),
        (lambda d: d["placement"].update(x_mm=1500),
         "placement.x_mm = 1500 mm: outside the scene's range [-1000, 1000] mm"),
        (lambda d: d["poses"][1].update(theta2_deg=20),
         "poses[1] (Fig. 12b: no intersection).theta2_deg = 20 deg: outside the scene's "
         "range [30, 60] deg"),
        (lambda d: d["tripod"].update(phi_max_deg=60),
         "pose.phi_deg = 78 deg: outside the scene's range [0, 60] deg (tripod.phi_"),
    ],
)  # fmt: skip
def test_poses_outside_the_ranges(paper_dict, tmp_path, edit, expect):
    data = copy.deepcopy(paper_dict)
    edit(data)
    with pytest.raises(ConfigError, match=re.escape(expect)):
        scene_from_dict(data)
    sc = scene_from_dict(copy.deepcopy(data), range_check=False)  # a study beyond them
    assert len(sc.poses) == len(data["poses"])
    path = tmp_path / "study.toml"
    path.write_text(to_toml(data), encoding="utf-8")
    with pytest.raises(ConfigError, match=re.escape(expect)):
        load_scene(path)
    assert load_scene(path, range_check=False).pose == sc.pose


def test_pose_ranges_and_check_pose():
    sc = load_scene()
    rng = sc.pose_ranges()
    assert [r[:2] for r in rng] == [
        sc.tripod.z_range, sc.tripod.psi_range, sc.tripod.theta_range, sc.tripod.phi_range,
        *((sc.serial.joint_min[i], sc.serial.joint_max[i]) for i in range(3)),
        sc.placement_ranges.x_range, sc.placement_ranges.y_range, sc.placement_ranges.lam_range,
    ]  # fmt: skip
    # every end of every range is accepted (up to the documented slack), just past is not
    for f, (lo, hi, _) in zip(Q_FIELDS, rng):
        for v in (lo, hi, lo - 0.5 * RANGE_TOL, hi + 0.5 * RANGE_TOL):
            sc.check_pose(sc.pose.replace(**{f: v}))
        for v in (lo - 1e-6, hi + 1e-6):
            with pytest.raises(ConfigError, match=re.escape(f"pose.{f} = ")):
                sc.check_pose(sc.pose.replace(**{f: v}))
    with pytest.raises(ConfigError, match=re.escape("--my-opt = 61 deg")):
        sc.check_pose(sc.pose.replace(theta1=61 * DEG), names={"theta1": "--my-opt"})


def test_configuration_domain():
    """Outside Q_DOMAIN nothing is computed, whatever the scene (sin/cos accuracy)."""
    with pytest.raises(ConfigError, match=re.escape("pose.lam = 5.72958e+301 deg: outside "
                                                    "[-3600 deg, 3600 deg]")):  # fmt: skip
        Configuration(lam=1e300)
    with pytest.raises(ConfigError, match=re.escape("pose.z = 20000 mm: outside [-10000 mm")):
        Configuration(z=20.0)
    for f, (lo, hi) in Q_DOMAIN.items():
        Configuration().replace(**{f: lo})
        Configuration().replace(**{f: hi})
        with pytest.raises(ConfigError, match=f"pose.{f} = "):
            Configuration().replace(**{f: hi * (1 + 1e-12)})
