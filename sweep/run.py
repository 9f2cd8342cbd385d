"""Running a sweep on Dask: the client, the batching, the run loop.

* Without options: a ``LocalCluster`` with one worker process per core and one thread per
  worker (each task sets Numba's kernels to one thread, so the processes do not
  oversubscribe the cores); ``workers=N`` for N local workers.
* ``scheduler="tcp://HOST:PORT"``: the same sweep on an existing cluster (``dask scheduler``
  + ``dask worker``), unchanged.
* ``scheduler="synchronous"``: every task in this process, one after the other (the
  reference a parallel run is compared with; no Dask at all).

Batching: each group of points sharing coverings first runs a probe task of two points;
then two tasks per worker are kept in flight, each cut by guided self-scheduling
(:func:`batch_sizes`): 1 / (2 · workers) of the points left, at most 1 s and at least
100 ms of work at the time per point measured so far, so the big first tasks make Dask's
overhead small and the small last ones let the workers finish together. Coverings used by several
points are loaded on the client and scattered to every worker when the scene's layer files
are current (``client.scatter(..., broadcast=True)``), else computed once by one task whose
result Dask moves to the workers that need it. A task lost with its worker is rerun by
Dask; one that fails for another reason (lost scattered data) is resubmitted, its coverings
scattered again, up to three times.
"""

from __future__ import annotations

import logging
import math
import os
import time
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field
from typing import Any

from .design import Point, design_points
from .spec import SpecError, SweepSpec
from .store import ResultStore, StoreLock
from .tasks import build_layers, layer_needs, load_layers_if_current, plan_points, run_batch

log = logging.getLogger(__name__)

TARGET_TASK_S = 1.0  # the duration of the first (largest) tasks [s]
MIN_TASK_S = 0.1  # a task shorter than this is dominated by Dask's overhead
PROBE_POINTS = 2
MAX_ATTEMPTS = 3

Rows = list[dict[str, Any]]


# ------------------------------------------------------------------------------ executors


class _Done:
    """A finished 'future' of the synchronous executor."""

    def __init__(self, fn, args, kwargs):
        self.status = "finished"
        self._exc: BaseException | None = None
        self._value = None
        try:
            self._value = fn(*args, **kwargs)
        except Exception as exc:  # noqa: BLE001 - reported like a Dask future's error
            self.status = "error"
            self._exc = exc

    def result(self):
        if self._exc is not None:
            raise self._exc
        return self._value

    def exception(self):
        return self._exc


class SynchronousExecutor:
    """The subset of ``distributed.Client`` the run loop uses, executing in this process."""

    n_workers = 1
    numba_threads: int | None = None

    def submit(self, fn, *args, **kwargs):
        kwargs.pop("pure", None)
        kwargs.pop("key", None)
        args = tuple(_resolve(a) for a in args)
        return _Done(fn, args, kwargs)

    def scatter(self, data, broadcast=False, hash=True):  # noqa: A002 - Client's signature
        return [_Done(lambda v: v, (v,), {}) for v in data]

    def close(self) -> None:
        pass


def _resolve(a):
    if isinstance(a, _Done):
        return a.result()
    if isinstance(a, dict):
        return {k: _resolve(v) for k, v in a.items()}
    return a


@dataclass
class Executor:
    """A client and what the run loop needs to know about it."""

    client: Any
    n_workers: int
    numba_threads: int | None
    description: str
    _close: list = field(default_factory=list)

    @property
    def synchronous(self) -> bool:
        return isinstance(self.client, SynchronousExecutor)

    def close(self) -> None:
        for c in reversed(self._close):
            c.close()
        self._close.clear()

    def __enter__(self) -> Executor:
        return self

    def __exit__(self, *exc) -> None:
        self.close()


def make_executor(
    scheduler: str | None = None, workers: int | None = None, numba_threads: int | None = 1
) -> Executor:
    """The executor for ``--scheduler`` / ``--workers`` (see the module docstring)."""
    if workers is not None and workers < 1:
        raise SpecError(f"--workers = {workers}: must be an integer >= 1")
    if scheduler == "synchronous":
        if workers not in (None, 1):
            raise SpecError("--workers: the synchronous scheduler runs in this process only")
        return Executor(SynchronousExecutor(), 1, None, "synchronous (this process)")
    from distributed import Client, LocalCluster

    if logging.getLogger().getEffectiveLevel() >= logging.WARNING:
        logging.getLogger("distributed").setLevel(logging.WARNING)
    if scheduler:
        if workers is not None:
            raise SpecError(
                "--workers is for a local cluster; the cluster at --scheduler has its own workers"
            )
        if not scheduler.startswith(("tcp://", "tls://", "inproc://", "ucx://")):
            raise SpecError(
                f"--scheduler = {scheduler!r}: expected tcp://HOST:PORT or 'synchronous'"
            )
        try:
            client = Client(scheduler, timeout=30)
        except OSError as exc:
            raise SpecError(f"--scheduler {scheduler}: cannot connect ({exc})") from exc
        n = max(1, len(client.scheduler_info()["workers"]))
        return Executor(client, n, numba_threads, f"cluster at {scheduler} ({n} workers)", [client])
    n = workers or os.cpu_count() or 1
    cluster = LocalCluster(
        n_workers=n,
        threads_per_worker=1,
        processes=True,
        dashboard_address=None,
        silence_logs=logging.WARNING,
    )
    client = Client(cluster)
    return Executor(
        client, n, numba_threads, f"LocalCluster ({n} workers × 1 thread)", [cluster, client]
    )


# ------------------------------------------------------------------------------ the loop


def batch_sizes(seconds_per_point: float, n: int, n_workers: int) -> list[int]:
    """Points per task for ``n`` points, in submission order (guided self-scheduling):
    each task takes a share 1 / (2 · workers) of what is left, capped at TARGET_TASK_S of
    work and at least MIN_TASK_S, so the first tasks are large (Dask's overhead small
    beside them) and the last ones small (the workers finish together)."""
    t = max(seconds_per_point, 1e-6)
    floor = math.ceil(MIN_TASK_S / t)
    target = max(floor, math.ceil(TARGET_TASK_S / t))
    sizes = []
    rem = n
    while rem > 0:
        size = max(floor, min(target, math.ceil(rem / (2 * n_workers))))
        if rem - size < floor:  # no task shorter than MIN_TASK_S at the end
            size = rem
        sizes.append(size)
        rem -= size
    return sizes


def _chunks(points: list[Point], sizes: list[int]) -> Iterator[list[Point]]:
    i = 0
    for size in sizes:
        yield points[i : i + size]
        i += size


@dataclass
class RunStats:
    points: int = 0
    tasks: int = 0
    resubmitted: int = 0
    task_seconds: list[float] = field(default_factory=list)  # each task's time in its worker
    cpu_seconds: float = 0.0  # the tasks' CPU time [s] (see sweep.tasks.run_batch)
    build_seconds: float = 0.0  # of which building coverings / checkers [s]
    point_seconds: float = 0.0  # sum of the points' own times [s]
    wall_seconds: float = 0.0  # from the first submission to the last result [s]


def evaluate_points(
    ex: Executor,
    spec: SweepSpec,
    points: list[Point],
    on_rows: Callable[[Rows], None],
    *,
    points_per_task: int | None = None,
    stats: RunStats | None = None,
) -> RunStats:
    """Compute ``points`` on the executor; ``on_rows`` receives each task's rows as it
    completes (in completion order)."""
    stats = stats or RunStats()
    if not points:
        return stats
    t_start = time.perf_counter()
    client = ex.client
    tri_names, ser_names = layer_needs(spec)
    shared_plan, groups = plan_points(spec, points)
    shared: dict[str, Any] = {}

    def make_shared(key: str) -> Any:
        kind, scene = shared_plan[key]
        names = tri_names if kind == "tripod" else ser_names
        layers = load_layers_if_current(scene, names)
        if layers is not None:
            log.info("scattering %s (from the scene's layer files)", key)
            return client.scatter([layers], broadcast=True, hash=False)[0]
        log.info("computing %s once", key)
        return client.submit(build_layers, scene, names, pure=False)

    for key in shared_plan:
        shared[key] = make_shared(key)
    ppt = points_per_task or spec.points_per_task

    def submit(group: tuple, batch: list[Point]) -> Any:
        fut = client.submit(
            run_batch, spec, batch, {k: shared[k] for k in group}, ex.numba_threads, pure=False
        )
        meta[id(fut)] = (group, batch, 1)
        return fut

    meta: dict[int, tuple] = {}
    queue: list[Any] = []
    rest: dict[tuple, list[Point]] = {}
    for group, pts in groups.items():
        if ppt:
            for b in _chunks(pts, [ppt] * math.ceil(len(pts) / ppt)):
                queue.append(submit(group, b))
        else:
            queue.append(submit(group, pts[:PROBE_POINTS]))
            rest[group] = pts[PROBE_POINTS:]

    ac = None
    if not ex.synchronous:
        from distributed import as_completed

        ac = as_completed(queue)
    pending = list(queue)
    in_flight = {g: 1 for g in rest}  # tasks of the group submitted and not yet done
    est = {g: [0.0, 0] for g in rest}  # (seconds, count) of the group's points so far

    def top_up(group: tuple) -> None:
        """Keep two tasks per worker of the group in flight, each sized by the time per
        point measured so far (guided, :func:`batch_sizes`)."""
        todo = rest[group]
        t = est[group][0] / max(est[group][1], 1)
        while todo and in_flight[group] < 2 * ex.n_workers:
            if est[group][1]:
                size = batch_sizes(t, len(todo), ex.n_workers)[0]
            else:  # no point without an error timed yet (errors are fast): an even share
                size = math.ceil(len(todo) / (2 * ex.n_workers))
            log.debug("task of %d points (%.2f ms per point)", size, 1e3 * t)
            new = submit(group, todo[:size])
            todo = todo[size:]
            in_flight[group] += 1
            pending.append(new)
            if ac is not None:
                ac.add(new)
        rest[group] = todo

    while pending:
        if ac is not None:
            fut = next(ac)
            pending.remove(fut)
        else:
            fut = pending.pop(0)
        group, batch, attempt = meta.pop(id(fut))
        if fut.status != "finished":
            try:
                exc = fut.exception()
            except BaseException as e:  # noqa: BLE001 - a cancelled future raises here
                exc = e
            if attempt >= MAX_ATTEMPTS:
                raise RuntimeError(
                    f"a task of {len(batch)} points failed {attempt} times: {exc!r}"
                ) from exc
            log.warning("task failed (%r); resubmitting it (attempt %d)", exc, attempt + 1)
            for k in group:  # scattered data lost with its workers: scatter it again
                if getattr(shared[k], "status", "finished") != "finished":
                    shared[k] = make_shared(k)
            new = submit(group, batch)
            meta[id(new)] = (group, batch, attempt + 1)
            stats.resubmitted += 1
            pending.append(new)
            if ac is not None:
                ac.add(new)
            continue
        out = fut.result()
        rows = out["rows"]
        stats.tasks += 1
        stats.points += len(rows)
        stats.task_seconds.append(out["seconds"])
        stats.cpu_seconds += out["cpu_seconds"]
        stats.build_seconds += out["build_seconds"]
        stats.point_seconds += sum(r["seconds"] for r in rows)
        on_rows(rows)
        if group in rest:
            in_flight[group] -= 1
            ok = [r["seconds"] for r in rows if r["error"] is None]
            est[group][0] += sum(ok)
            est[group][1] += len(ok)
            top_up(group)
    stats.wall_seconds += time.perf_counter() - t_start
    return stats


@dataclass
class SweepResult:
    store: ResultStore
    total: int  # design points
    already: int  # found in the store
    computed: int
    errors: int  # points recorded with an error (this run)
    seconds: float
    stats: RunStats


def run_sweep(
    spec: SweepSpec,
    store_dir,
    ex: Executor,
    *,
    progress: bool = True,
    spec_text: str = "",
    on_rows: Callable[[Rows], None] | None = None,
    points_per_task: int | None = None,
) -> SweepResult:
    """Compute the points of ``spec`` missing from the store at ``store_dir`` (holding the
    store's lock: a second run on it at the same time raises StoreError)."""
    with StoreLock(store_dir):
        return _run_sweep(spec, store_dir, ex, progress=progress, spec_text=spec_text,
                          on_rows=on_rows, points_per_task=points_per_task)  # fmt: skip


def _run_sweep(
    spec: SweepSpec,
    store_dir,
    ex: Executor,
    *,
    progress: bool,
    spec_text: str,
    on_rows: Callable[[Rows], None] | None,
    points_per_task: int | None,
) -> SweepResult:
    t0 = time.perf_counter()
    store = ResultStore(store_dir, spec, spec_text=spec_text)
    points = design_points(spec)
    done = store.done_keys()
    todo = [p for p in points if p.key not in done]
    already = len(points) - len(todo)
    log.info(
        "%d design points, %d in the store, %d to compute on %s",
        len(points),
        already,
        len(todo),
        ex.description,
    )
    from tqdm import tqdm

    bar = tqdm(
        total=len(points),
        initial=already,
        desc=f"sweep {spec.name}",
        unit="pt",
        disable=not progress,
        dynamic_ncols=True,
    )
    errors = 0

    def sink(rows: Rows) -> None:
        nonlocal errors
        store.write(rows)
        errors += sum(r["error"] is not None for r in rows)
        bar.update(len(rows))
        if on_rows is not None:
            on_rows(rows)

    try:
        stats = evaluate_points(ex, spec, todo, sink, points_per_task=points_per_task)
    finally:
        bar.close()
    return SweepResult(
        store, len(points), already, len(todo), errors, time.perf_counter() - t0, stats
    )
