"""Scale of sweeps on Dask: design points/s and placements/s for one worker and for a
LocalCluster of two, the parallel efficiency, and the per-task overhead, all measured in
the same run against the synchronous executor (this process, no Dask).

Shows:
  * ``placements``: a random placement sweep of the serial arm on the paper's scene with
    the placement verdict and distance only (one placement check per point);
  * ``points``: the same sweep with the shared-reach volume too (a design point: scene,
    placement, two moved workspaces, two intersections);
  * for each: synchronous (one process), LocalCluster of 1 worker, of 2 workers (one
    thread each); the rate, the ratio to synchronous, the efficiency rate₂ / (2·rate₁);
  * Dask's own per-task overhead (no-op tasks on the 2-worker cluster) and, per task of
    the sweeps, the time in the worker, the set-up in the task outside the points, and
    the workers' time outside tasks (workers × wall time − task time).
  * from Dask's task stream of the 2-worker runs (``client.get_task_stream``): per worker
    the time computing, receiving data (transfers), and idle between its first and last
    task, and the bytes of the tasks' results;
  * a CPU-time efficiency, less sensitive to other processes on the host: the tasks' CPU
    time / (workers × wall time);
  * the load average before and after (rates on a loaded host are not comparable).
Workers are warmed up first (layers scattered, checker indexes built, Numba loaded), so
the rates are steady-state. Nothing is asserted; best of ``--repeat`` runs.

    python bench/sweep.py [--n 2048] [--repeat 2]
"""

from __future__ import annotations

import argparse
import os
import platform
import tempfile
import time
from pathlib import Path

import _offpath  # noqa: F401  (first: bench/ must not shadow the packages)

ROOT = Path(__file__).resolve().parents[1]


def spec(n: int, seed: int, reach: bool):
    from sweep.spec import spec_from_dict

    out = {"placement": {"sets": {"current": ["current"]}}}
    if reach:
        out["shared_reach"] = "swept"
    return spec_from_dict(
        {
            "name": "bench",
            "scene": str(ROOT / "assets" / "scenes" / "paper.toml"),
            "design": {"kind": "random", "n": n, "seed": seed},
            "parameters": {
                "placement.x_mm": {"min": -800, "max": 400},
                "placement.y_mm": {"min": -800, "max": 400},
                "placement.lambda_deg": {"min": 0, "max": 360},
            },
            "outputs": out,
        }
    )


def timed(ex, sp, repeat: int, points_per_task: int | None = None):
    """The fresh sweep of ``sp`` of best wall time (its stats; ``client_cpu``: this
    process's CPU time in it [s], with the LocalCluster's scheduler threads)."""
    from sweep.run import run_sweep

    best = None
    for _ in range(repeat):
        with tempfile.TemporaryDirectory() as d:
            c0 = time.process_time()
            res = run_sweep(sp, Path(d) / "s", ex, progress=False, points_per_task=points_per_task)
            res.client_cpu = time.process_time() - c0  # type: ignore[attr-defined]
        if best is None or res.seconds < best.seconds:
            best = res
    return best


def noop_overhead(client, n: int = 400) -> float:
    """Per-task overhead [s] of Dask itself: n no-op tasks on the cluster."""
    client.gather(client.map(lambda i: i, range(20), pure=False))
    t0 = time.perf_counter()
    client.gather(client.map(lambda i: i, range(n), pure=False))
    return (time.perf_counter() - t0) / n


def stream_summary(records: list[dict], wall: float) -> dict:
    """Per worker {compute, transfer, idle} [s] and the result bytes, from task-stream
    records of one sweep (``wall``: the sweep's wall time [s])."""
    per: dict[str, dict[str, float]] = {}
    nbytes = 0
    for r in records:
        w = per.setdefault(r["worker"], {"compute": 0.0, "transfer": 0.0, "lo": 1e300, "hi": 0})
        for ss in r["startstops"]:
            act = "compute" if ss["action"] == "compute" else "transfer"
            w[act] += ss["stop"] - ss["start"]
            w["lo"], w["hi"] = min(w["lo"], ss["start"]), max(w["hi"], ss["stop"])
        nbytes += r.get("nbytes", 0) or 0
    out = {}
    for name, w in per.items():
        span = w["hi"] - w["lo"]
        out[name] = {
            "tasks": sum(r["worker"] == name for r in records),
            "compute": w["compute"],
            "transfer": w["transfer"],
            "idle in span": span - w["compute"] - w["transfer"],
            "outside span": wall - span,
        }
    return {"workers": out, "nbytes": nbytes}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=2048, help="design points per sweep")
    ap.add_argument("--repeat", type=int, default=2)
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args()
    os.environ.setdefault("NUMBA_NUM_THREADS", "1")
    import numba

    from sweep.run import make_executor

    load0 = os.getloadavg()
    print(
        f"{platform.processor() or platform.machine()}, {os.cpu_count()} cores, "
        f"load average {load0[0]:.1f} {load0[1]:.1f} {load0[2]:.1f} (before); "
        f"numba {numba.__version__}"
    )
    kinds = {"placements": spec(args.n, args.seed, False), "points": spec(args.n, args.seed, True)}
    warm = {k: spec(48, args.seed + 1, k == "points") for k in kinds}
    rates: dict[tuple[str, str], float] = {}
    over = {}
    cpu_eff: dict[tuple[str, str], float] = {}
    client_cpu: dict[tuple[str, str], float] = {}
    busy: dict[tuple[str, str], float] = {}
    cpu_pt: dict[tuple[str, str], float] = {}
    streams = {}
    for label, sched, workers in (
        ("synchronous", "synchronous", None),
        ("1 worker", None, 1),
        ("2 workers", None, 2),
    ):
        with make_executor(sched, workers) as ex:
            for k in kinds:
                # scatter the layers, build the indexes, load numba: tasks of 2 points, so
                # that every worker gets some
                timed(ex, warm[k], 1, points_per_task=2)
            for k, sp in kinds.items():
                res = timed(ex, sp, args.repeat)
                rates[label, k] = res.computed / res.seconds
                st = res.stats
                cpu_eff[label, k] = st.cpu_seconds / (ex.n_workers * st.wall_seconds)
                busy[label, k] = sum(st.task_seconds) / (ex.n_workers * st.wall_seconds)
                cpu_pt[label, k] = st.cpu_seconds / res.computed
                client_cpu[label, k] = res.client_cpu / res.seconds
                if label == "2 workers":
                    from distributed import get_task_stream

                    with get_task_stream(ex.client) as ts:
                        one = timed(ex, sp, 1)
                    streams[k] = stream_summary(ts.data, one.stats.wall_seconds)
                if label != "synchronous":
                    n_t = st.tasks
                    task = sum(st.task_seconds) / n_t
                    in_task = (sum(st.task_seconds) - st.point_seconds - st.build_seconds) / n_t
                    idle = (ex.n_workers * st.wall_seconds - sum(st.task_seconds)) / n_t
                    over[label, k] = (n_t, res.computed / n_t, task, in_task, idle)
            if label == "2 workers":
                dask_noop = noop_overhead(ex.client)
    print(
        f"\n{args.n} random placements of the serial arm, paper's scene (δ = 5 mm), best of "
        f"{args.repeat}"
    )
    print(f"{'':14} {'placements/s':>13} {'ratio':>6}   {'design points/s':>16} {'ratio':>6}")
    for label in ("synchronous", "1 worker", "2 workers"):
        rp, rd = rates[label, "placements"], rates[label, "points"]
        print(
            f"{label:14} {rp:13.1f} {rp / rates['synchronous', 'placements']:6.2f}   "
            f"{rd:16.1f} {rd / rates['synchronous', 'points']:6.2f}"
        )
    for k in kinds:
        eff = rates["2 workers", k] / (2 * rates["1 worker", k])
        print(f"parallel efficiency ({k}): rate(2 workers) / (2 · rate(1 worker)) = {eff:.0%}")
    print("CPU-time efficiency: tasks' CPU time / (workers × wall time)")
    for label in ("synchronous", "1 worker", "2 workers"):
        print(
            f"  {label:12} placements {cpu_eff[label, 'placements']:4.0%}, "
            f"points {cpu_eff[label, 'points']:4.0%}"
        )
    print(
        "busy: tasks' wall time / (workers × wall time), the share Dask leaves to tasks "
        "(scheduling, transfers, waiting take the rest); CPU time per point [ms]"
    )
    for label in ("synchronous", "1 worker", "2 workers"):
        print(
            f"  {label:12} busy: placements {busy[label, 'placements']:4.0%}, points "
            f"{busy[label, 'points']:4.0%};  CPU per point: placements "
            f"{cpu_pt[label, 'placements'] * 1e3:5.2f}, points {cpu_pt[label, 'points'] * 1e3:5.2f}"
        )
    for k in kinds:
        b = busy["2 workers", k] / busy["1 worker", k]
        est = b * cpu_pt["1 worker", k] / cpu_pt["2 workers", k]
        print(
            f"efficiency from CPU time ({k}): busy₂ / busy₁ × CPU per point₁ / CPU per "
            f"point₂ = {est:.0%} (what a quiet host would show, the client's CPU time aside)"
        )
    print("this process's CPU time / wall time (client, scheduler threads, store writes)")
    for label in ("1 worker", "2 workers"):
        print(
            f"  {label:12} placements {client_cpu[label, 'placements']:4.0%}, "
            f"points {client_cpu[label, 'points']:4.0%}"
        )
    print(f"\nDask per-task overhead (no-op tasks, 2 workers): {dask_noop * 1e3:.2f} ms")
    print(
        "per task: its time in the worker; in the task but not in a point (batch set-up);"
        " worker time outside tasks (Dask: scheduling, transfers, waiting), per task"
    )
    for (label, k), (n, ppt, task, in_task, idle) in over.items():
        print(
            f"{label:10} {k:10}: {n:4d} tasks of {ppt:6.1f} points, {task * 1e3:7.1f} ms "
            f"per task; set-up {in_task * 1e3:6.2f} ms; outside tasks {idle * 1e3:7.1f} ms "
            f"({idle / task:.0%} of a task)"
        )
    print("task stream, 2 workers (one more run each), per worker [s]:")
    for k, sm in streams.items():
        for w, d in sm["workers"].items():
            print(
                f"  {k:10} {w.split('//')[-1]:>16}: {d['tasks']:3d} tasks, compute "
                f"{d['compute']:6.2f}, transfers {d['transfer']:5.3f}, idle between tasks "
                f"{d['idle in span']:5.3f}, before the first / after the last "
                f"{d['outside span']:5.3f}"
            )
        print(f"  {k:10} results: {sm['nbytes'] / 1e3:.0f} kB in all")
    load1 = os.getloadavg()
    print(f"load average {load1[0]:.1f} {load1[1]:.1f} {load1[2]:.1f} (after)")


if __name__ == "__main__":
    main()
