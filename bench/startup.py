"""Cold and warm start-up of the commands a new user runs first, and the test suite's wall time.

Shows:
  * ``multirobot view --once`` and ``multirobot check``, each a fresh process, from an empty
    Numba cache (``NUMBA_CACHE_DIR`` = a new temporary folder: everything compiles) and then
    warm (the same folder, filled by the first run): seconds, best of ``--repeat``;
  * the ratio cold / warm in the same run (the figure to compare across hosts);
  * with ``--suite``: the wall time of the README's test command (``python -m pytest``) on
    this machine;
  * the host's load average before and after, the CPU and the numba / llvmlite versions.

Nothing here asserts on time.

    python bench/startup.py [--repeat 1] [--suite]
"""

from __future__ import annotations

import argparse
import os
import shutil
import subprocess
import sys
import tempfile
import time

import _offpath  # noqa: F401  (first: bench/ must not shadow the packages)
from _host import cpu_model, load_average

COMMANDS = {
    "view --once": ["view", "--once"],
    "check": ["check"],
}


def run_command(args: list[str], cache: str) -> tuple[float, int]:
    """Wall seconds and exit code of ``multirobot ARGS`` with ``NUMBA_CACHE_DIR=cache``."""
    env = dict(os.environ, NUMBA_CACHE_DIR=cache)
    t0 = time.perf_counter()
    proc = subprocess.run(
        [sys.executable, "-m", "commands.cli", *args],
        env=env,
        capture_output=True,
        text=True,
        check=False,
    )
    dt = time.perf_counter() - t0
    if "Traceback" in proc.stderr:
        print(proc.stderr[-2000:], file=sys.stderr)
    return dt, proc.returncode


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--repeat", type=int, default=1, help="cold/warm repetitions (best kept)")
    ap.add_argument("--suite", action="store_true", help="also time the whole test suite")
    args = ap.parse_args(argv)

    import llvmlite
    import numba

    print("multirobot start-up benchmark")
    print(f"  machine: {cpu_model()}, {os.cpu_count()} CPUs; numba {numba.__version__}, "
          f"llvmlite {llvmlite.__version__}; load average before {load_average()}")  # fmt: skip
    w = 16
    print(f"{'command':<{w}} {'empty cache [s]':>16} {'warm [s]':>10} {'cold/warm':>10}  exit")
    for name, cmd in COMMANDS.items():
        cold = warm = float("inf")
        codes = set()
        for _ in range(args.repeat):
            cache = tempfile.mkdtemp(prefix="numba-cache-")
            try:
                t, rc = run_command(cmd, cache)
                cold = min(cold, t)
                codes.add(rc)
                t, rc = run_command(cmd, cache)
                warm = min(warm, t)
                codes.add(rc)
            finally:
                shutil.rmtree(cache, ignore_errors=True)
        rcs = ",".join(str(c) for c in sorted(codes))
        print(f"{name:<{w}} {cold:16.1f} {warm:10.2f} {cold / warm:10.1f}  {rcs}")
    if args.suite:
        t0 = time.perf_counter()
        proc = subprocess.run([sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider"],
                              capture_output=True, text=True, check=False)  # fmt: skip
        dt = time.perf_counter() - t0
        tail = proc.stdout.strip().splitlines()[-1:] or ["(no output)"]
        print(f"test suite (python -m pytest): {dt:.0f} s wall, exit {proc.returncode}: {tail[0]}")
    print(f"  load average after {load_average()}")


if __name__ == "__main__":
    main()
