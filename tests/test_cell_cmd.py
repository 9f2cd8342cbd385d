"""``multirobot pairs`` / ``check`` on any cell (commands.cell) and bad scene input (exit 2,
message naming file, element and reason), through the command line."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from commands.cli import main as cli_main
from kinematics.config import ASSETS, DEFAULT_SCENE
from tests.test_urdf_chain import _TREE, _write_tree
from tests.urdf_fixtures import needs_robots

SCENES = ASSETS / "scenes"

# a cell of a synthetic URDF robot (no extra needed) next to the paper's tripod
_CELL = """schema_version = 2
name = "tree_cell"
allowed_pairs = ALLOWED

[[robots]]
name = "tripod"
kind = "tripod"
defaults = "built-in"

[[robots]]
name = "tree"
kind = KIND
urdf = "tree.urdf"
mount = MOUNT

[robots.joints]
slide_mm = [-100, 200]

[pose]
tree.spin_deg = 30

[[poses]]
name = "inside the tripod"
expect = "links"
tree.slide_mm = 0

[[obstacles]]
name = "post"
min_mm = [2000, 0, 0]
max_mm = [2100, 100, 1000]
"""


_MOUNT = "{ position_mm = [0, 0, 100], rpy_deg = [0, 0, 90] }"


def _scene(tmp_path: Path, *, urdf=_TREE, kind='"urdf"', mount=_MOUNT, allowed="[]") -> Path:
    _write_tree(tmp_path, urdf)
    text = _CELL.replace("KIND", kind).replace("MOUNT", mount).replace("ALLOWED", allowed)
    text = text.replace('defaults = "built-in"\n', "")
    p = tmp_path / "cell.toml"
    p.write_text(text)
    return p


def _run(capsys, *argv):
    rc = cli_main([str(a) for a in argv])
    out, err = capsys.readouterr()
    return rc, out, err


def test_pairs_json_lists_reasons_and_gaps(tmp_path, capsys):
    rc, out, _ = _run(capsys, "pairs", _scene(tmp_path), "--json")
    assert rc == 0
    res = json.loads(out)
    reasons = {(e["a"], e["b"]): e["reason"] for e in res["excluded"]}
    assert reasons[("tree/base", "tree/arm")] == "adjacent"
    assert reasons[("tripod/turntable", "post")] == "boxes"
    assert reasons[("tree/base", "post")] == "fixed"
    assert ("tripod/leg1", "tree/arm") in {(c["a"], c["b"]) for c in res["checked"]}
    bodies = {b["name"]: b for b in res["bodies"]}
    assert bodies["tree/arm"]["capsule"] == "fitted" and bodies["tree/arm"]["gap_mm"] > 0
    assert bodies["tree/base"]["capsule"] == "cylinder"
    assert res["largest_gap_mm"] == max(b["gap_mm"] or 0 for b in res["bodies"])


def test_pairs_text_of_the_paper(capsys):
    rc, out, _ = _run(capsys, "pairs", DEFAULT_SCENE)
    assert rc == 0
    assert "62 pairs checked:" in out
    assert "tripod/leg1 -- tripod/turntable: adjacent" in out


def test_allowed_pair_is_excluded(tmp_path, capsys):
    p = _scene(tmp_path, allowed='[["tripod/leg1", "tree/arm", "welded"]]')
    res = json.loads(_run(capsys, "pairs", p, "--json")[1])
    assert {"a": "tripod/leg1", "b": "tree/arm", "reason": "allowed",
            "detail": "welded"} in res["excluded"]  # fmt: skip


def test_check_any_cell(tmp_path, capsys):
    p = _scene(tmp_path)
    rc, out, _ = _run(capsys, "check", p, "--pose", "inside the tripod", "--json")
    res = json.loads(out)
    assert rc == (1 if res["collides"] else 0)
    assert res["joints"]["tree.spin_deg"] == pytest.approx(30)
    far = ["--joint", "tripod.z_mm=500", "--joint", "tree.slide_mm=200"]
    rc2, out2, _ = _run(capsys, "check", p, *far, "--all-pairs")
    assert "tree.slide_mm = 200" in out2 and rc2 in (0, 1)


def test_check_paper_keeps_todays_output(capsys):
    from commands.cli import build_parser, cmd_check

    rc, out, _ = _run(capsys, "check", "--pose", "Fig. 12a: links intersect")
    args = build_parser().parse_args(["check", "--pose", "Fig. 12a: links intersect"])
    assert rc == cmd_check(args) == 1  # the paper's own command, called directly
    assert out == capsys.readouterr().out
    assert "COLLISION" in out and "legs [" in out


@needs_robots
def test_check_shipped_scene_poses(capsys):
    for scene in ("tripod_ur5", "two_pandas"):
        rc, out, _ = _run(capsys, "pairs", SCENES / f"{scene}.toml")
        assert rc == 0 and "largest capsule gap" in out and "(fitted)" in out
        rc, out, _ = _run(capsys, "check", SCENES / f"{scene}.toml", "--json")
        assert rc == 0, out  # the scenes' [pose] is free
    rc, out, _ = _run(capsys, "check", SCENES / "tripod_ur5.toml", "--pose",
                      "UR5 reaches into the tripod")  # fmt: skip
    assert rc == 1 and "COLLISION" in out


@needs_robots
@pytest.mark.parametrize("cmd", ["covering", "reproduce"])  # placement: test_cell_placement
def test_paper_only_commands_refuse_other_cells(cmd, capsys):
    rc = cli_main([cmd, str(SCENES / "tripod_ur5.toml")] if cmd != "reproduce"
                  else [cmd, "--scene", str(SCENES / "tripod_ur5.toml")])  # fmt: skip
    err = capsys.readouterr().err
    assert rc == 2
    assert "tripod_ur5.toml" in err and "works on the paper's cell only" in err


BAD = [
    # (what, scene kwargs, urdf edit, expected fragments of the message)
    ("URDF missing", {}, "delete", ["cell.toml", "robots[1] (tree).urdf", "not found"]),
    ("malformed XML", {}, '<robot name="x"><link name="a"></robot>',
     ["cell.toml", "robots[1] (tree)", "tree.urdf", "cannot be parsed"]),
    ("closed loop", {}, _TREE.replace("</robot>",
     '<joint name="loop" type="revolute"><parent link="base"/><child link="ball"/>'
     '<axis xyz="0 0 1"/><limit lower="0" upper="1" effort="1" velocity="1"/></joint></robot>'),
     ["tree.urdf", "joint 'loop'", "closed kinematic loop"]),
    ("unsupported joint", {}, _TREE.replace('type="continuous"', 'type="floating"'),
     ["tree.urdf", "joint 'spin'", "type 'floating' is not supported"]),
    ("unreadable mesh", {}, "garbage mesh", ["tree.urdf", "link 'arm'", "part.stl"]),
    ("unknown link in allowed_pairs", {"allowed": '[["tree/arm", "tree/nope", "x"]]'}, None,
     ["cell.toml", "allowed_pairs[0]", "unknown link or obstacle 'tree/nope'"]),
    ("unknown robot kind", {"kind": '"scara"'}, None,
     ["cell.toml", "robots[1] (tree).kind = 'scara'", "unknown robot kind"]),
    ("NaN in mount", {"mount": "{ position_mm = [0, nan, 0] }"}, None,
     ["cell.toml", "robots[1] (tree).mount.position_mm[1]", "finite"]),
    ("mount of wrong length", {"mount": "{ rpy_deg = [0, 0] }"}, None,
     ["cell.toml", "robots[1] (tree).mount.rpy_deg", "list of 3 numbers"]),
    ("unknown mount key", {"mount": "{ xyz_mm = [0, 0, 0] }"}, None,
     ["cell.toml", "robots[1] (tree).mount", "unknown key", "xyz_mm"]),
]  # fmt: skip


@pytest.mark.parametrize("what, kw, urdf, fragments", BAD, ids=[b[0] for b in BAD])
def test_bad_input_exits_2(tmp_path, capsys, what, kw, urdf, fragments):
    p = _scene(tmp_path, **kw)
    if urdf == "delete":
        (tmp_path / "tree.urdf").unlink()
    elif urdf == "garbage mesh":
        (tmp_path / "part.stl").write_bytes(b"\x00garbage" * 3)
    elif urdf is not None:
        (tmp_path / "tree.urdf").write_text(urdf)
    for cmd in ("pairs", "check"):
        rc, out, err = _run(capsys, cmd, p)
        assert rc == 2, (what, out, err)
        assert out == ""
        for f in fragments:
            assert f in err, (what, f, err)


def test_bad_joint_option(tmp_path, capsys):
    p = _scene(tmp_path)
    for opt, frag in (("tree.nope_deg=1", "not a joint of the scene"),
                      ("tree.spin_deg=abc", "not a number"),
                      ("tree.spin_deg", "expected ROBOT.JOINT_deg=VALUE"),
                      ("tree.slide_mm=500", "outside the joint's range")):  # fmt: skip
        rc, _, err = _run(capsys, "check", p, "--joint", opt)
        assert rc == 2 and frag in err, (opt, err)
    rc, _, err = _run(capsys, "check", p, "--z-mm", "400")
    assert rc == 2 and "options of the paper's cell" in err and "tripod.z_mm" in err


def test_declared_capsule_in_the_scene(tmp_path, capsys):
    p = _scene(tmp_path)
    text = p.read_text().replace(
        "[robots.joints]\nslide_mm",
        "[robots.capsules]\narm = { p0_mm = [0, 0, 0], p1_mm = [100, 0, 0], radius_mm = 40 }\n\n"
        "[robots.joints]\nslide_mm",
    )
    p.write_text(text)
    res = json.loads(_run(capsys, "pairs", p, "--json")[1])
    arm = next(b for b in res["bodies"] if b["name"] == "tree/arm")
    assert arm["capsule"] == "declared" and arm["gap_mm"] is None
    p.write_text(text.replace("arm = {", "nolink = {"))
    rc, _, err = _run(capsys, "pairs", p)
    assert rc == 2 and "capsules" in err and "nolink" in err
