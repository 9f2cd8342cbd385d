"""Tests of ``multirobot check`` (``viewer.cli``), in process via ``main([...])`` and as a
subprocess: the paper's three Fig. 12 poses (exit codes 1 / 0 / 1), ``--json``,
``--all-pairs``, option overrides in mm / deg, and bad input (exit code 2)."""

from __future__ import annotations

import json
import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from kinematics.config import load_scene
from kinematics.interference import check_detail
from kinematics.model import CellModel
from kinematics.params import MM
from viewer.cli import main

POSE_A = "Fig. 12a: links intersect"
POSE_B = "Fig. 12b: no intersection"
POSE_C = "Fig. 12c: serial arm hits the turntable"
ROOT = Path(__file__).resolve().parents[1]


def run(capsys, *argv):
    code = main(list(argv))
    out, err = capsys.readouterr()
    return code, out, err


def test_fig12a(capsys):
    code, out, _ = run(capsys, "check", "--pose", POSE_A)
    assert code == 1
    assert re.search(r"COLLISION: \d+ pair\(s\) intersect", out)
    assert re.search(r"\n  (leg|platform|base|tool)\w*–serial\d +clearance +-", out)
    assert "turntable" not in out
    assert "x-mm=-100" in out and "lambda-deg=110" in out and "phi-deg=78" in out
    assert "tripod limits ok" in out


def test_fig12b(capsys):
    code, out, _ = run(capsys, "check", "--pose", POSE_B)
    assert code == 0
    assert "no link intersection" in out and "COLLISION" not in out
    assert "minimum clearance" in out


def test_fig12c(capsys):
    code, out, _ = run(capsys, "check", "--pose", POSE_C)
    assert code == 1
    assert "serial1–turntable" in out


def test_json(capsys):
    code, out, _ = run(capsys, "check", "--pose", POSE_C, "--json")
    assert code == 1
    res = json.loads(out)
    assert res["scene"] == "paper" and res["collides"] is True
    assert res["pose"]["lambda-deg"] == pytest.approx(60)
    assert res["pose"]["z-mm"] == pytest.approx(500)
    pairs = {p["pair"]: p["clearance_mm"] for p in res["colliding_pairs"]}
    assert "serial1–turntable" in pairs and all(v <= 0 for v in pairs.values())
    # the numbers are check_detail's, in mm
    scene = load_scene()
    rep = check_detail(CellModel.from_scene(scene), scene.pose_named(POSE_C).as_array())[0]
    assert res["min_clearance_mm"] == pytest.approx(rep.clearance.min() / MM, abs=1e-9)
    assert res["min_pair"] == rep.names[rep.min_index]
    assert len(res["closest_points_mm"]) == 2 and len(res["leg_lengths_mm"]) == 3
    assert res["det_j"] < 0 and res["tripod_limits_ok"] is True
    code, out, _ = run(capsys, "check", "--pose", POSE_B, "--json", "--all-pairs")
    res = json.loads(out)
    assert code == 0 and res["collides"] is False and res["colliding_pairs"] == []
    assert len(res["pairs"]) == 62
    assert min(p["clearance_mm"] for p in res["pairs"]) == pytest.approx(res["min_clearance_mm"])


def test_overrides_in_edge_units(capsys):
    # Fig. 12b's arm turned to λ = 60° hits the turntable like Fig. 12c's
    code, out, _ = run(capsys, "check", "--pose", POSE_B, "--lambda-deg", "60", "--json")
    res = json.loads(out)
    assert res["pose"]["lambda-deg"] == pytest.approx(60)
    assert res["pose"]["theta1-deg"] == pytest.approx(40)
    # moving the arm 2 m away frees everything
    code, out, _ = run(capsys, "check", "--pose", POSE_A, "--x-mm", "2000", "--y-mm", "2000")
    assert code == 0 and "no link intersection" in out
    # tripod limits are reported in mm
    code, out, _ = run(capsys, "check", "--pose", POSE_B, "--z-mm", "600")
    assert "tripod limits violated" in out and "> l_max = 600 mm" in out


def test_bad_input(capsys, tmp_path):
    code, out, err = run(capsys, "check", "--z-mm", "nan")
    assert code == 2 and out == ""
    assert err.startswith("multirobot: error: ") and "pose.z" in err and "mm" in err
    assert "finite" in err
    code, _, err = run(capsys, "check", "--pose", "Fig. 99")
    assert code == 2 and "no pose named 'Fig. 99'" in err and POSE_A in err
    code, _, err = run(capsys, "check", str(tmp_path / "nope.toml"))
    assert code == 2 and "scene file not found" in err
    bad = tmp_path / "bad.toml"
    bad.write_text("[tripod]\nleg_min_mm = 700\n", encoding="utf-8")
    code, _, err = run(capsys, "check", str(bad))
    assert code == 2 and "tripod.leg_min_mm = 700 mm" in err
    with pytest.raises(SystemExit) as exc:
        main(["check", "--z-mm", "abc"])
    assert exc.value.code == 2
    assert "invalid float value" in capsys.readouterr().err


def _subprocess(*argv):
    env = {**os.environ, "PYTHONIOENCODING": "utf-8"}
    return subprocess.run(
        [sys.executable, "-m", "viewer.cli", *argv],
        capture_output=True, text=True, cwd=ROOT, env=env, timeout=120, check=False,
    )  # fmt: skip


@pytest.mark.parametrize(("pose", "code"), [(POSE_A, 1), (POSE_B, 0), (POSE_C, 1)])
def test_subprocess_named_poses(pose, code):
    proc = _subprocess("check", "--pose", pose, "--json")
    assert proc.returncode == code, proc.stderr
    res = json.loads(proc.stdout)
    assert res["collides"] is bool(code)


def test_subprocess_errors_and_entry_point():
    proc = _subprocess("check", "--z-mm", "nan")
    assert proc.returncode == 2 and "pose.z" in proc.stderr and proc.stdout == ""
    proc = _subprocess("check", "--pose", "no such pose")
    assert proc.returncode == 2 and "no pose named" in proc.stderr
    exe = shutil.which("multirobot", path=str(Path(sys.executable).parent))
    if exe is None:
        pytest.skip("the multirobot console script is not installed next to python")
    proc = subprocess.run(
        [exe, "check", "--pose", POSE_B], capture_output=True, text=True, timeout=120,
        check=False,
    )  # fmt: skip
    assert proc.returncode == 0 and "no link intersection" in proc.stdout
