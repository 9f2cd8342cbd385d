"""Tests of ``multirobot check`` (``commands.cli``), in process via ``main([...])`` and as a
subprocess: the paper's three Fig. 12 poses (exit codes 1 / 0 / 1), ``--json``,
``--all-pairs``, option overrides in mm / deg, and bad input (exit code 2)."""

from __future__ import annotations

import argparse
import json
import os
import re
import shutil
import socket
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from commands.cli import build_parser, check_bind, main
from kinematics.config import load_scene
from kinematics.interference import check_detail
from kinematics.model import CellModel
from kinematics.params import MM, ConfigError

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
    # moving the arm 2 m away (outside the scene's placement range: a study) frees everything
    code, out, err = run(capsys, "check", "--pose", POSE_A, "--x-mm", "2000", "--y-mm", "2000")
    assert code == 2 and "--x-mm = 2000 mm: outside the scene's range [-1000, 1000] mm" in err
    code, out, _ = run(capsys, "check", "--pose", POSE_A, "--x-mm", "2000", "--y-mm", "2000",
                       "--no-range-check")  # fmt: skip
    assert code == 0 and "no link intersection" in out
    # tripod limits are reported in mm
    code, out, _ = run(capsys, "check", "--pose", POSE_B, "--z-mm", "600")
    assert "tripod limits violated" in out and "> l_max = 600 mm" in out


def parse_error(capsys, *argv) -> str:
    """stderr of an argparse refusal (exit 2 while parsing, before any work)."""
    with pytest.raises(SystemExit) as exc:
        main(list(argv))
    assert exc.value.code == 2
    out, err = capsys.readouterr()
    assert out == ""
    return err


def test_bad_input(capsys, tmp_path):
    err = parse_error(capsys, "check", "--z-mm", "nan")
    assert "argument --z-mm: nan mm: allowed: a finite number in [-10000, 10000] mm" in err
    code, _, err = run(capsys, "check", "--pose", "Fig. 99")
    assert code == 2 and "no pose named 'Fig. 99'" in err and POSE_A in err
    code, _, err = run(capsys, "check", str(tmp_path / "nope.toml"))
    assert code == 2 and "scene file not found" in err
    bad = tmp_path / "bad.toml"
    bad.write_text("[tripod]\nleg_min_mm = 700\nleg_max_mm = 600\n", encoding="utf-8")
    code, _, err = run(capsys, "check", str(bad))
    assert code == 2 and "tripod.leg_min_mm = 700 mm" in err
    err = parse_error(capsys, "check", "--z-mm", "abc")
    assert "argument --z-mm: 'abc' is not a number; allowed: a finite number in" in err


# ---------------------------------------------------------------- out-of-range input


@pytest.mark.parametrize(
    ("argv", "expect"),
    [
        (["--theta1-deg", "500"], "--theta1-deg = 500 deg: outside the scene's range [30, 60] deg"),
        (["--psi-deg", "170"], "--psi-deg = 170 deg: outside the scene's range [-90, 90] deg"),
        (["--phi-deg", "-1"], "--phi-deg = -1 deg: outside the scene's range [0, 90] deg"),
        (["--z-mm", "701"], "--z-mm = 701 mm: outside the scene's range [0, 700] mm"),
        (["--lambda-deg", "200"], "--lambda-deg = 200 deg: outside the scene's range [-180, 180]"),
    ],
)
def test_out_of_range_pose_is_refused(capsys, argv, expect):
    code, out, err = run(capsys, "check", *argv)
    assert code == 2 and out == ""
    assert expect in err and "--no-range-check" in err
    # the scene key of the range is named too
    assert re.search(r"\((tripod|serial|placement)\.\w+", err)


def test_no_range_check_computes_outside_the_ranges(capsys):
    code, out, _ = run(capsys, "check", "--no-range-check", "--psi-deg", "170", "--json")
    assert code in (0, 1)
    res = json.loads(out)
    assert res["pose"]["psi-deg"] == pytest.approx(170)
    assert np.isfinite(res["min_clearance_mm"])
    code, out, _ = run(capsys, "check", "--no-range-check", "--theta1-deg", "500")
    assert code in (0, 1) and "theta1-deg=500" in out
    # the limits of the computation itself hold with --no-range-check too
    err = parse_error(capsys, "check", "--no-range-check", "--lambda-deg", "1e308")
    assert "argument --lambda-deg: 1e308 deg: allowed: a finite number in [-3600, 3600] deg" in err


def test_undefined_kinematics_are_an_error_not_nan(capsys):
    # ψ = 0, θ = 180°: cos ψ cos θ = -1, α of eq. (1) is 0/0
    code, out, err = run(capsys, "check", "--no-range-check", "--theta-deg", "180")
    assert code == 2 and out == "" and "nan" not in err
    assert "kinematics are undefined at ψ = 0 deg, θ = 180 deg" in err


def _all_actions(parser: argparse.ArgumentParser, path=()):
    """(command path, action) of every option of every (sub)command."""
    for a in parser._actions:
        if isinstance(a, argparse._SubParsersAction):
            for name, sub in a.choices.items():
                yield from _all_actions(sub, (*path, name))
        else:
            yield path, a


def _numeric_options():
    out = []
    for path, a in _all_actions(build_parser()):
        if a.type in (int, float) and a.choices is None:
            raise AssertionError(f"{' '.join(path)} {a.option_strings}: unchecked {a.type}")
        if a.type is not None and a.type.__name__ in ("number", "integer") and a.option_strings:
            out.append((path, a.option_strings[0], a.nargs))
    return out


NUMERIC = _numeric_options()


def test_every_numeric_option_is_audited():
    """Every numeric option of every command has a checked type (no bare float / int);
    the list covers the options the README names."""
    names = {(" ".join(p), o) for p, o, _ in NUMERIC}
    for want in [("check", "--lambda-deg"), ("view", "--port"), ("covering", "--delta-mm"),
                 ("placement", "--x-range-mm"), ("trajectory check", "--margin-mm"),
                 ("trajectory plan", "--speed-mm-s"), ("trajectory view", "--port")]:  # fmt: skip
        assert want in names, want
    assert len(NUMERIC) >= 29


def _refusal_cases():
    for path, opt, nargs in NUMERIC:
        for bad in ("nan", "inf", "-inf", "1e308", "-1e308", "x"):
            if nargs is None:
                yield path, [f"{opt}={bad}"], opt
            elif not bad.startswith("-"):  # argparse reads "-inf" after "--opt" as an option
                n = nargs if isinstance(nargs, int) else 1
                yield path, [opt, *(["1"] * (n - 1)), bad], opt


@pytest.mark.parametrize(("path", "argv", "opt"), list(_refusal_cases()), ids=str)
def test_numeric_option_refuses(capsys, path, argv, opt):
    """Non-finite, huge and non-numeric values of every numeric option: exit 2 while
    parsing, naming the option and the allowed values."""
    extra = {"check": [], "plan": ["--out", "x.toml"]}.get(path[-1], [])
    if path[0] == "trajectory" and path[-1] != "plan":
        extra = ["f.csv"]
    err = parse_error(capsys, *path, *extra, *argv)
    assert f"argument {opt}: " in err and "allowed: a" in err, err


# ------------------------------------------------------------------- view: host / port


def _blocked(monkeypatch):
    """Make the viewer impossible to import: an option error must come before it."""
    for mod in ("viewer.app", "viewer.cell_view"):
        monkeypatch.setitem(sys.modules, mod, None)


@pytest.mark.parametrize("cmd", [["view"], ["trajectory", "view", "f.csv"]])
def test_busy_port_and_foreign_host_fail_before_start_up(capsys, monkeypatch, cmd):
    _blocked(monkeypatch)
    with socket.socket() as busy:
        busy.bind(("127.0.0.1", 0))
        busy.listen()
        port = busy.getsockname()[1]
        code, out, err = run(capsys, *cmd, "--port", str(port))
        assert code == 2 and out == ""
        assert f"--port {port}: in use on 127.0.0.1; allowed: a free port" in err
    code, out, err = run(capsys, *cmd, "--host", "192.0.2.1", "--port", "0")  # TEST-NET-1
    assert code == 2 and "--host 192.0.2.1: cannot bind" in err and "allowed: an IPv4" in err
    for argv, expect in [
        (["--port", "99999"], "argument --port: 99999: allowed: an integer in [0, 65535]"),
        (["--port", "-1"], "argument --port: -1: allowed: an integer in [0, 65535]"),
        (["--port", "80.5"], "argument --port: '80.5' is not an integer"),
        (["--host", "256.1.1.1"], "argument --host: '256.1.1.1' is not an IP address"),
        (["--host", "example.org"], "argument --host: 'example.org' is not an IP address"),
    ]:
        assert expect in parse_error(capsys, *cmd, *argv)


def test_check_bind():
    with socket.socket() as busy:
        busy.bind(("127.0.0.1", 0))
        busy.listen()
        port = busy.getsockname()[1]
        # the default port may move (the viewer then prints where it serves)
        assert check_bind("127.0.0.1", None, port) == port
        with pytest.raises(ConfigError, match=f"--port {port}: in use"):
            check_bind("127.0.0.1", port, 8080)
    assert check_bind("127.0.0.1", 0, 8080) == 0
    assert check_bind("localhost", 0, 8080) == 0


def _subprocess(*argv):
    env = {**os.environ, "PYTHONIOENCODING": "utf-8"}
    return subprocess.run(
        [sys.executable, "-m", "commands.cli", *argv],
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
    assert proc.returncode == 2 and "--z-mm" in proc.stderr and proc.stdout == ""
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


def _multirobot(*argv, timeout=60):
    """The installed ``multirobot`` command (else the module), with a hang guard."""
    exe = shutil.which("multirobot", path=str(Path(sys.executable).parent))
    cmd = [exe] if exe else [sys.executable, "-m", "commands.cli"]
    env = {**os.environ, "PYTHONIOENCODING": "utf-8"}
    return subprocess.run([*cmd, *argv], capture_output=True, text=True, cwd=ROOT, env=env,
                          timeout=timeout, check=False)  # fmt: skip


def test_subprocess_exit_2_for_every_refusal():
    """The issue's cases, each a fresh ``multirobot`` process: exit 2 with a message naming
    the option and the allowed values, no traceback, no hang (timeout = failure)."""
    with socket.socket() as busy:
        busy.bind(("127.0.0.1", 0))
        busy.listen()
        port = str(busy.getsockname()[1])
        cases = [
            (["view", "--port", port], f"--port {port}: in use"),
            (["view", "--port", "99999"], "argument --port: 99999: allowed: an integer in"),
            (["view", "--host", "256.1.1.1"], "argument --host: '256.1.1.1' is not an IP"),
            (["check", "--lambda-deg", "1e308"], "argument --lambda-deg: 1e308 deg: allowed"),
            (["check", "--theta1-deg", "500"], "--theta1-deg = 500 deg: outside the scene's"),
            (["check", "--psi-deg", "170"], "--psi-deg = 170 deg: outside the scene's range"),
        ]
        for argv, expect in cases:
            proc = _multirobot(*argv)
            assert proc.returncode == 2, (argv, proc.stdout, proc.stderr)
            assert expect in proc.stderr, (argv, proc.stderr)
            assert "Traceback" not in proc.stderr and "nan" not in proc.stdout


@pytest.mark.slow  # starts the real viewer (--once) in a fresh process
def test_view_moves_off_a_busy_default_port_and_says_so(tmp_path):
    """Without --port the viewer takes the next free port after 8080 and prints it."""
    busy = socket.socket()
    try:
        busy.bind(("127.0.0.1", 8080))
        busy.listen()
    except OSError:
        pass  # someone else holds 8080: busy all the same
    try:
        proc = _multirobot("view", "--once", "--layers", str(tmp_path), timeout=300)
    finally:
        busy.close()
    assert proc.returncode == 0, proc.stderr
    m = re.search(r"http://127\.0\.0\.1:(\d+)/ \(port 8080 is in use: serving on (\d+)\)",
                  proc.stdout)  # fmt: skip
    assert m and m[1] == m[2] and m[1] != "8080", proc.stdout
