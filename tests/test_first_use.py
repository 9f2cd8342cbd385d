"""First use never breaks: the commands a new user runs, each a fresh process, in any order,
from an empty Numba cache, concurrently, and with the cache the test suite leaves behind.

Every run must exit with its documented code (0 ok, 1 collides / not safe) and never print a
traceback. The cache-dependence bug this guards against: a cached Interval specialisation,
loaded while a float function was being typed, imported :mod:`coverings.interval` in the
middle of that compilation ("Cannot unify Function(<built-in function sin>) and ...").
"""

from __future__ import annotations

import os
import socket
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
TRAJECTORY = ROOT / "assets" / "trajectories" / "through_fig12a.toml"
TIMEOUT_S = 1200  # one command, from an empty cache, on a loaded 2-core machine

pytestmark = pytest.mark.slow


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def commands(tmp: Path) -> list[tuple[list[str], int]]:
    """(arguments, documented exit code) of the first-use sequence (a), in order."""
    return [
        (["covering", "--robot", "tripod", "--out", str(tmp / "cov"), "--quiet"], 0),
        (["view", "--once", "--port", str(_free_port())], 0),
        (["check"], 1),  # the scene pose: leg3–serial1 intersect
        (["placement"], 1),  # Fig. 13b / 13c are not safe
        (["trajectory", "check", str(TRAJECTORY), "--quiet"], 1),  # passes Fig. 12a
        (["reproduce", "--quick", "--out", str(tmp / "reproduce"), "--quiet"], 0),
    ]


def _argv(args: list[str]) -> list[str]:
    script = Path(sys.executable).with_name("multirobot")
    head = [str(script)] if script.exists() else [sys.executable, "-m", "commands.cli"]
    return head + args


def _env(cache: Path | None) -> dict[str, str]:
    env = dict(os.environ)
    if cache is not None:
        env["NUMBA_CACHE_DIR"] = str(cache)
    return env


def _check(proc: tuple[int, str, str], args: list[str], code: int) -> None:
    rc, out, err = proc
    assert "Traceback" not in out + err, f"multirobot {' '.join(args)}:\n{err[-3000:]}"
    assert rc == code, f"multirobot {' '.join(args)} exited {rc}, expected {code}:\n{err[-3000:]}"


def run(args: list[str], cache: Path | None, cwd: Path) -> tuple[int, str, str]:
    """Run ``multirobot ARGS`` in a fresh process; (exit code, stdout, stderr)."""
    p = subprocess.run(_argv(args), env=_env(cache), cwd=cwd, capture_output=True, text=True,
                       timeout=TIMEOUT_S, check=False)  # fmt: skip
    return p.returncode, p.stdout, p.stderr


def start(args: list[str], cache: Path | None, cwd: Path) -> subprocess.Popen:
    """Start ``multirobot ARGS`` without waiting (stdout and stderr piped)."""
    return subprocess.Popen(_argv(args), env=_env(cache), cwd=cwd, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)  # fmt: skip


def test_sequence_forward_from_empty_cache(tmp_path):
    cache = tmp_path / "numba-cache"
    for args, code in commands(tmp_path):
        _check(run(args, cache, tmp_path), args, code)


def test_sequence_reverse_from_empty_cache(tmp_path):
    cache = tmp_path / "numba-cache"
    for args, code in reversed(commands(tmp_path)):
        _check(run(args, cache, tmp_path), args, code)


PRIME = """
import importlib, pkgutil
import kinematics, coverings, viewer, commands, reproduce
for pkg in (kinematics, coverings, viewer, commands, reproduce):
    for m in pkgutil.walk_packages(pkg.__path__, pkg.__name__ + "."):
        importlib.import_module(m.name)
from coverings.interval import Interval
from kinematics.tripod import det_k, joint_angle_cosines, leg_length, tool_point_closed
I = Interval(0.1, 0.2)
Z = Interval(0.4, 0.41)
leg_length(Z, I, I, I, I, 0.1, 0.4, 0)
det_k(Z, I, I, I, 0.1, 0.4)
joint_angle_cosines(Z, I, I, I, I, 0.1, 0.4, 0)
tool_point_closed(Z, I, I, I, I, 0.1, 0.05)
"""


def test_commands_after_every_module_and_interval_code_compiled(tmp_path):
    cache = tmp_path / "numba-cache"
    p = subprocess.run([sys.executable, "-c", PRIME], env=_env(cache), cwd=tmp_path,
                       capture_output=True, text=True, timeout=TIMEOUT_S, check=False)  # fmt: skip
    assert p.returncode == 0, p.stderr[-3000:]
    for args, code in commands(tmp_path):
        _check(run(args, cache, tmp_path), args, code)


def test_two_commands_at_once_on_one_empty_cache(tmp_path):
    cache = tmp_path / "numba-cache"
    cmds = commands(tmp_path)
    for first, second in ((cmds[0], cmds[2]), (cmds[1], cmds[4])):
        procs = [(args, code, start(args, cache, tmp_path)) for args, code in (first, second)]
        for args, code, p in procs:
            out, err = p.communicate(timeout=TIMEOUT_S)
            _check((p.returncode, out, err), args, code)


@pytest.mark.suite_cache
def test_sequence_with_the_cache_the_suite_left(tmp_path):
    """Runs last (tests/conftest.py): the cache is whatever the whole suite compiled."""
    for args, code in commands(tmp_path):
        _check(run(args, None, tmp_path), args, code)
