"""Running sweeps (sweep.run, sweep.store, sweep.tasks): serial reference, resumability, a
worker killed mid-sweep, a cluster started with the ``dask scheduler`` / ``dask worker``
commands."""

from __future__ import annotations

import json
import math
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from coverings.placement import PlacementChecker, placement_areas
from coverings.store import load_layers
from kinematics.config import ASSETS, load_scene
from kinematics.params import DEG, MM
from kinematics.serial import serial_frame_pose
from sweep.design import design_points
from sweep.run import make_executor, run_sweep
from sweep.spec import SpecError, scene_at, spec_from_dict
from sweep.store import ResultStore, StoreError, read_table
from sweep.tasks import VOLATILE

SPEC = {
    "name": "test_small",
    "scene": str(ASSETS / "scenes" / "paper.toml"),
    "parameters": {
        "placement.x_mm": {"min": -400, "max": -100, "steps": 4},
        "placement.lambda_deg": {"values": [100, 150]},
        "serial.link_diameter_mm": {"values": [30, 0]},  # 0: invalid, recorded as an error
    },
    "outputs": {
        "volumes": ["serial_workspace"],
        "shared_reach": "swept",
        "placement": {
            "sets": {
                "current": ["current"],
                "fig13": [
                    "Fig. 13a placement: areas safe",
                    "Fig. 13b placement: collision possible",
                ],
            }
        },
    },
}
ENV = {**os.environ, "NUMBA_NUM_THREADS": "1"}


def rows(table):
    return [{k: v for k, v in r.items() if k not in VOLATILE} for r in table.to_pylist()]


@pytest.fixture(scope="module")
def spec():
    return spec_from_dict(SPEC)


@pytest.fixture(scope="module")
def reference(spec, tmp_path_factory):
    """The serial run (--scheduler synchronous)."""
    out = tmp_path_factory.mktemp("ref") / "store"
    with make_executor("synchronous") as ex:
        res = run_sweep(spec, out, ex, progress=False)
    assert res.computed == res.total == 16
    return rows(read_table(out))


def test_serial_results_are_the_existing_computations(spec, reference):
    scene = load_scene()
    layers, _ = load_layers(scene)
    tri, ser = placement_areas(scene, layers)
    pc = PlacementChecker(scene, tri, ser)
    ws = layers["tripod_workspace_swept"]
    sw = layers["serial_workspace"]
    assert [r["index"] for r in reference] == list(range(16))
    for r in reference:
        if r["serial.link_diameter_mm"] == 0:
            assert (
                "serial.link_diameter_mm" in r["error"] and r["placement.current.verdict"] is None
            )
            continue
        assert r["error"] is None
        x, lam = r["placement.x_mm"] * MM, r["placement.lambda_deg"] * DEG
        y = scene.pose.y_s
        c = pc.check(x, y, lam)
        d = r["placement.current.distance_mm"]
        if math.isinf(d):  # beyond the checker's indexed margin: safe
            assert c.distance > pc.index.margin and c.verdict == "safe"
        else:
            assert d == pytest.approx(c.distance / MM, abs=1e-9)
        assert r["placement.current.verdict"] == c.verdict
        rot, t = serial_frame_pose(scene.serial, x, y, lam)
        moved = sw.possible.transformed(rot, t, frame="frame0")
        assert r["shared_reach.possible_voxels"] == (moved & ws.possible).count
        assert r["serial_workspace.possible_m2"] == pytest.approx(sw.possible.count * 25e-6)
        # the set's worst pose is one of its poses, at a distance no larger than each
        f13 = [
            pc.check(p.x_s, p.y_s, p.lam).distance / MM
            for p in (scene.pose_named(n) for n in SPEC["outputs"]["placement"]["sets"]["fig13"])
        ]
        assert r["placement.fig13.distance_mm"] == pytest.approx(min(f13), abs=1e-9)


def test_store_keeps_spec_hash_and_program_version(spec, tmp_path):
    with make_executor("synchronous") as ex:
        run_sweep(spec, tmp_path / "s", ex, progress=False, spec_text="# text")
    meta = json.loads((tmp_path / "s" / "sweep.json").read_text())
    assert meta["spec_hash"] == spec.hash and meta["spec"] == spec.to_json()
    assert "multirobot" in meta["program_version"] and meta["spec_text"] == "# text"
    other = spec_from_dict({**SPEC, "parameters": {"placement.x_mm": {"values": [-300]}}})
    with pytest.raises(StoreError, match="another sweep"):
        ResultStore(tmp_path / "s", other)


class Interrupt(Exception):
    pass


def test_resume_computes_only_the_missing_points(spec, reference, tmp_path):
    out = tmp_path / "store"
    seen = []

    def stop_after_two_tasks(r):
        seen.append(len(r))
        if len(seen) == 2:
            raise Interrupt

    with make_executor("synchronous") as ex, pytest.raises(Interrupt):
        run_sweep(spec, out, ex, progress=False, on_rows=stop_after_two_tasks, points_per_task=3)
    done = ResultStore(out, spec).done_keys()
    assert len(done) == 6  # two whole tasks written, nothing else
    (out / "parts" / "part-999-junk.parquet.tmp").write_bytes(b"half a file")  # ignored
    computed = []
    with make_executor("synchronous") as ex:
        res = run_sweep(spec, out, ex, progress=False, on_rows=lambda r: computed.extend(r))
    assert res.already == 6 and res.computed == 10
    assert {r["key"] for r in computed} == {p.key for p in design_points(spec)} - done
    assert rows(read_table(out)) == reference
    with make_executor("synchronous") as ex:  # complete: nothing more to do
        assert run_sweep(spec, out, ex, progress=False).computed == 0


def test_bad_scheduler_options():
    with pytest.raises(SpecError, match="--workers"):
        make_executor(None, 0)
    with pytest.raises(SpecError, match="--scheduler"):
        make_executor("localhost:8786")
    with pytest.raises(SpecError, match="synchronous"):
        make_executor("synchronous", 2)


@pytest.mark.slow
def test_killed_worker_sweep_completes_identical_to_serial(spec, reference, tmp_path):
    killed = []
    with make_executor(None, 2) as ex:
        client = ex.client

        def kill_a_busy_worker(_rows):
            if killed:
                return
            busy = [w for w, keys in client.processing().items() if keys]
            if not busy:
                return
            pid = client.run(os.getpid, workers=busy[:1])[busy[0]]
            os.kill(pid, signal.SIGKILL)
            killed.append(pid)

        res = run_sweep(
            spec,
            tmp_path / "store",
            ex,
            progress=False,
            on_rows=kill_a_busy_worker,
            points_per_task=1,
        )
    assert killed, "no worker was busy after the first task"
    with pytest.raises(ProcessLookupError):
        os.kill(killed[0], 0)
    assert res.computed == 16
    assert rows(read_table(tmp_path / "store")) == reference


def _dask(*args, **kw):
    exe = Path(sys.executable).parent / "dask"
    return subprocess.Popen(
        [str(exe), *args],
        env=ENV,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
        text=True,
        **kw,
    )


@pytest.mark.slow
def test_sweep_on_a_scheduler_and_two_workers_started_as_processes(spec, reference, tmp_path):
    from distributed import Client

    sched_file = tmp_path / "scheduler.json"
    procs = [
        _dask(
            "scheduler",
            "--host",
            "127.0.0.1",
            "--port",
            "0",
            "--no-dashboard",
            "--scheduler-file",
            str(sched_file),
        )
    ]
    try:
        for _ in range(600):
            if sched_file.exists():
                break
            time.sleep(0.1)
        address = json.loads(sched_file.read_text())["address"]
        assert address.startswith("tcp://127.0.0.1:")
        for _ in range(2):
            procs.append(
                _dask(
                    "worker",
                    address,
                    "--nthreads",
                    "1",
                    "--nworkers",
                    "1",
                    "--no-dashboard",
                    "--host",
                    "127.0.0.1",
                )
            )
        with Client(address, timeout=60) as c:
            c.wait_for_workers(2, timeout=120)
            assert len(c.scheduler_info()["workers"]) == 2
        spec_file = tmp_path / "small.toml"
        spec_file.write_text(_toml(SPEC))
        out = tmp_path / "store"
        cmd = [
            sys.executable,
            "-m",
            "commands.cli",
            "sweep",
            str(spec_file),
            "--out",
            str(out),
            "--scheduler",
            address,
            "--json",
            "--quiet",
        ]
        run = subprocess.run(cmd, env=ENV, capture_output=True, text=True, timeout=600)
        assert run.returncode == 0, run.stderr
        summary = json.loads(run.stdout)
        assert summary["computed"] == 16 and summary["errors"] == 8
        assert "2 workers" in summary["executor"]
        assert rows(read_table(out)) == reference
    finally:
        for p in reversed(procs):
            p.terminate()
        for p in reversed(procs):
            try:
                p.wait(timeout=30)
            except subprocess.TimeoutExpired:
                p.kill()


def _toml(d, prefix=""):
    """A tiny TOML writer for the test spec (tables of scalars and lists)."""
    lines, tables = [], []
    for k, v in d.items():
        if isinstance(v, dict):
            tables.append((k, v))
        else:
            lines.append(f"{json.dumps(k) if '.' in k else k} = {json.dumps(v)}")
    out = "\n".join(lines) + "\n"
    for k, v in tables:
        name = (
            f"{prefix}.{json.dumps(k) if '.' in k else k}"
            if prefix
            else (json.dumps(k) if "." in k else k)
        )
        out += f"[{name}]\n" + _toml(v, name)
    return out


def test_cli_bad_input_exit_code_2(tmp_path, capsys):
    from commands.cli import main

    bad = tmp_path / "bad.toml"
    bad.write_text('[parameters."placement.x_mm"]\nmin = 5\nmax = 1\nsteps = 2\n'
                   "[outputs]\nshared_reach = 'swept'\n")  # fmt: skip
    assert main(["sweep", str(bad), "--scheduler", "synchronous"]) == 2
    assert "min = 5 mm must be < max = 1 mm" in capsys.readouterr().err
    good = tmp_path / "good.toml"
    good.write_text(_toml(SPEC))
    with pytest.raises(SystemExit) as exit_:  # refused while parsing, before any start-up
        main(["sweep", str(good), "--workers", "0", "--out", str(tmp_path / "s")])
    assert exit_.value.code == 2
    assert "argument --workers: 0: allowed: an integer in [1, 1024]" in capsys.readouterr().err
    args = ["optimize", "placement", "--x-range-mm", "0", "100", "30", "--scheduler", "synchronous"]
    assert main(args) == 2
    assert "whole multiple" in capsys.readouterr().err


def test_trajectory_outputs_follow_the_placement(tmp_path):
    from kinematics.trajectory_check import check_trajectory
    from sweep.tasks import placed_trajectory

    traj = ASSETS / "trajectories" / "free_motion.toml"
    sp = spec_from_dict({
        "scene": SPEC["scene"],
        "parameters": {"placement.x_mm": {"values": [-100, -350]}},
        "outputs": {"trajectories": [str(traj)]},
    })  # fmt: skip
    with make_executor("synchronous") as ex:
        run_sweep(sp, tmp_path / "s", ex, progress=False)
    got = read_table(tmp_path / "s").to_pylist()
    scene = load_scene()
    for r in got:
        sc = scene_at(sp, {"placement.x_mm": r["placement.x_mm"]})
        t = placed_trajectory(traj.read_text(), str(traj), sc)
        assert (t.q[:, 7] == r["placement.x_mm"] * MM).all()  # moved with the placement
        rep = check_trajectory(sc, t)
        assert r["trajectory.free_motion.collides"] == bool(rep.collisions)
        assert r["trajectory.free_motion.min_clearance_mm"] == pytest.approx(rep.min_clearance / MM)
        assert r["trajectory.free_motion.proven_free"] == rep.proven_free
    assert scene.pose.x_s == -100 * MM and got[0]["trajectory.free_motion.collides"] is False
    bad = tmp_path / "bad.toml"
    bad.write_text(traj.read_text().replace("z_mm = 480", "z_mm = 4800"))
    with pytest.raises(SpecError, match="outputs.trajectories"):
        spec_from_dict({**sp_dict(traj), "outputs": {"trajectories": [str(bad)]}})


def sp_dict(traj):
    return {"scene": SPEC["scene"], "parameters": {"placement.x_mm": {"values": [-100]}}}


def test_a_second_run_on_a_store_in_use_is_refused(spec, tmp_path, capsys):
    """Two runs on one store at once: the second (here the command line, while another
    process holds the store) is refused with exit code 2 naming the first; nothing of the
    store is touched, and once the first is done a run goes through."""
    from commands.cli import main
    from sweep.store import LOCK_NAME, StoreLock

    store = tmp_path / "s"
    holder = subprocess.Popen(
        [sys.executable, "-c", "import sys, time; from sweep.store import StoreLock\n"
         "with StoreLock(sys.argv[1]):\n    print('locked', flush=True); sys.stdin.read()",
         str(store)],
        stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True, env=ENV,
    )  # fmt: skip
    try:
        assert holder.stdout.readline().strip() == "locked"
        good = tmp_path / "good.toml"
        good.write_text(_toml(SPEC))
        assert main(["sweep", str(good), "--scheduler", "synchronous", "--out", str(store),
                     "--quiet"]) == 2  # fmt: skip
        err = capsys.readouterr().err
        assert "in use by another `multirobot sweep`" in err and f"pid {holder.pid}" in err
        assert not (store / "sweep.json").exists()  # refused before reading or writing it
        with make_executor("synchronous") as ex, pytest.raises(StoreError, match="in use"):
            run_sweep(spec, store, ex, progress=False)
    finally:
        holder.stdin.close()
        holder.wait(30)
    assert holder.returncode == 0 and (store / LOCK_NAME).read_text() == ""  # released
    with StoreLock(store), pytest.raises(StoreError, match=f"pid {os.getpid()}"):
        with StoreLock(store):  # the same process twice: refused as well
            pass


def test_a_stale_lock_is_taken_over(spec, reference, tmp_path, caplog):
    """A lock file whose run is gone (its record left, no flock held) is taken over."""
    from sweep.store import LOCK_NAME

    gone = subprocess.Popen([sys.executable, "-c", "pass"])
    gone.wait(30)  # its pid no longer runs
    store = tmp_path / "s"
    store.mkdir()
    import socket

    (store / LOCK_NAME).write_text(json.dumps({"pid": gone.pid, "host": socket.gethostname(),
                                               "since_utc": "2026-01-01T00:00:00Z"}))  # fmt: skip
    with make_executor("synchronous") as ex:
        res = run_sweep(spec, store, ex, progress=False)
    assert res.computed == 16 and rows(read_table(store)) == reference
    assert "stale lock" in caplog.text and f"pid {gone.pid}" in caplog.text
    assert (store / LOCK_NAME).read_text() == ""


_HOLD = (
    "import sys\nfrom sweep.store import StoreError, StoreLock\n"
    "try:\n    lock = StoreLock(sys.argv[1]).__enter__()\n"
    "except StoreError:\n    print('refused', flush=True); sys.exit(0)\n"
    "print('locked', flush=True); sys.stdin.read(); lock.__exit__(None, None, None)"
)


def test_the_lock_of_a_killed_run_is_released_by_the_system(tmp_path, caplog):
    """A run killed with SIGKILL cannot clean up: the kernel drops its flock, the next run
    takes the store (warning that the previous one did not finish)."""
    from sweep.store import StoreLock

    store = tmp_path / "s"
    holder = subprocess.Popen([sys.executable, "-c", _HOLD, str(store)], stdin=subprocess.PIPE,
                              stdout=subprocess.PIPE, text=True, env=ENV)  # fmt: skip
    assert holder.stdout.readline().strip() == "locked"
    with pytest.raises(StoreError, match=f"pid {holder.pid}"):
        with StoreLock(store):
            pass
    holder.kill()
    holder.wait(30)
    with StoreLock(store):
        pass
    assert "stale lock" in caplog.text and f"pid {holder.pid}" in caplog.text


def test_racing_runs_on_a_stale_lock_get_it_once(tmp_path):
    """Six runs started together on a store whose lock file names a dead run: exactly
    one takes the lock, the others are refused (the O_EXCL + remove-stale scheme could let
    two through)."""
    from sweep.store import LOCK_NAME

    store = tmp_path / "s"
    store.mkdir()
    (store / LOCK_NAME).write_text(json.dumps({"pid": 2**22 + 7, "host": "gone"}))
    procs = [
        subprocess.Popen(
            [sys.executable, "-c", _HOLD, str(store)],
            stdin=subprocess.PIPE,
            stdout=subprocess.PIPE,
            text=True,
            env=ENV,
        )  # fmt: skip
        for _ in range(6)
    ]
    try:
        said = sorted(p.stdout.readline().strip() for p in procs)
    finally:
        for p in procs:
            p.stdin.close()
            p.wait(30)
    assert said == ["locked"] + ["refused"] * 5
    assert (store / LOCK_NAME).read_text() == ""


def test_plan_groups_points_as_their_own_scenes_do():
    """plan_points builds one scene per distinct value of the covering tables' parameters:
    every valid point lands in the group of the shared keys its own scene gives (what its
    task looks up), and every key two valid points use is shared."""
    from sweep.tasks import plan_points, resource_keys

    sp = spec_from_dict(
        {
            "scene": SPEC["scene"],
            "parameters": {
                "placement.x_mm": {"values": [-300, -100, 5000]},  # 5000: out of range
                "tripod.base_radius_mm": {"values": [400, 420]},
                "serial.link_diameter_mm": {"values": [30, 0]},  # 0: invalid
            },
            "outputs": SPEC["outputs"],
        }
    )
    points = design_points(sp)
    shared, groups = plan_points(sp, points)
    group_of = {p.key: g for g, pts in groups.items() for p in pts}
    assert sorted(group_of) == sorted(p.key for p in points)
    uses: dict[str, int] = {}
    naive = {}
    for p in points:
        try:
            naive[p.key] = resource_keys(sp, scene_at(sp, p.params))
        except Exception:  # noqa: BLE001 - an invalid point: its task records the error
            continue
        for k in naive[p.key].values():
            uses[k] = uses.get(k, 0) + 1
    assert len(naive) == 4  # x = 5000 and link diameter 0 are invalid
    assert {k for k, n in uses.items() if n >= 2} <= set(shared)
    for key, keys in naive.items():
        assert group_of[key] == tuple(sorted(k for k in keys.values() if k in shared))
    assert len(shared) == 3  # two tripods (R), one arm (the 0 mm arm is invalid)


@pytest.mark.parametrize(
    "t, n, workers",
    [(2.5e-3, 2046, 2), (5e-3, 2046, 2), (1e-3, 14, 2), (0.3, 10, 2), (0.02, 999, 3)],
)
def test_batch_sizes_are_guided(t, n, workers):
    """Every point in one task; tasks of MIN_TASK_S to TARGET_TASK_S of work (a sweep
    shorter than MIN_TASK_S in one task), non-increasing but for the merged last one."""
    from sweep.run import MIN_TASK_S, TARGET_TASK_S, batch_sizes

    sizes = batch_sizes(t, n, workers)
    assert sum(sizes) == n and min(sizes) >= 1
    floor, cap = math.ceil(MIN_TASK_S / t), math.ceil(TARGET_TASK_S / t)
    if n >= floor:
        assert min(sizes) >= floor
    else:
        assert sizes == [n]
    assert all(s <= cap for s in sizes[:-1]) and sizes[-1] < cap + floor
    assert all(a >= b for a, b in zip(sizes[:-2], sizes[1:-1]))
