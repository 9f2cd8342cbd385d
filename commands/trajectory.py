"""``multirobot trajectory {check,plan,view}``: the CLI edge of :mod:`kinematics.trajectory`
and :mod:`kinematics.planner` for the paper's cell, :mod:`kinematics.cell_trajectory` and
:mod:`kinematics.cell_planner` for any other cell (mm, degrees and seconds here; SI inside).

Exit codes: 0 ok; 1 the trajectory collides or a collision cannot be excluded (a
near-contact), or no path was found; 2 bad input.
"""

from __future__ import annotations

import argparse
import json
import math
from collections.abc import Iterator

from kinematics.params import MM, ConfigError
from viewer.trajectory_text import report_lines

from .cli import integer, number

_PLAN_HELP = (
    "KEY=VALUE[,KEY=VALUE...] in file columns, e.g. z_mm=300,theta1_deg=45 (another cell: "
    "its pose keys, e.g. ur5.elbow_joint_deg=30)"
)


def _scene(args):
    from kinematics.config import load_scene

    return load_scene(args.scene)


def _other_cell(args):
    """The scene as a :class:`~kinematics.scene_file.CellFile` if it is not the paper's
    cell (then the any-cell path runs), else None (today's paper path, unchanged)."""
    from kinematics.scene_file import load_cell

    if args.scene is None:
        return None
    cf = load_cell(args.scene)
    return None if cf.scene is not None else cf


def _print_report(args, scene_name: str, rep) -> int:
    if args.json:
        d = {"file": str(args.file), "scene": scene_name, **rep.to_dict()}
        print(json.dumps(d, indent=2, ensure_ascii=False))  # noqa: T201
    else:
        print("\n".join(report_lines(rep)))  # noqa: T201
    return exit_code(rep)


def _floor_ok(args) -> None:
    from kinematics.params import ConfigError

    if args.floor_mm > args.margin_mm:
        raise ConfigError(
            f"--floor-mm {args.floor_mm:g}: must be <= --margin-mm ({args.margin_mm:g} mm)"
        )


def run_cell_check(args, cf) -> int:
    """``trajectory check`` on any cell (:mod:`kinematics.cell_trajectory`)."""
    from kinematics.cell_trajectory import check_cell_trajectory, load_cell_trajectory

    traj = load_cell_trajectory(args.file, cf)
    _floor_ok(args)
    bar = _progress(f"check {traj.name}", args.quiet or args.json)
    try:
        rep = check_cell_trajectory(cf, traj, margin=args.margin_mm * MM,
                                    floor=args.floor_mm * MM, safety=args.safety_mm * MM,
                                    progress=bar)  # fmt: skip
    finally:
        bar.close()
    return _print_report(args, cf.name, rep)


def _add_common(p: argparse.ArgumentParser) -> None:
    # no --no-range-check here: the certificate's motion bounds hold over the scene's
    # ranges only (widen them in a scene file to study a motion beyond them)
    p.add_argument("--scene", default=None,
                   help="scene TOML file, any cell (default: the paper's scene)")  # fmt: skip
    p.add_argument("--json", action="store_true", help="machine-readable output")
    p.add_argument("--quiet", action="store_true", help="no progress bar")


_POSITIVE_MM = number("mm", 0.0, 1e4, lo_open=True)


def _add_check_options(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "--margin-mm",
        type=_POSITIVE_MM,
        default=5.0,
        help="target bound on any link point's motion per sample step (default 5)",
    )
    p.add_argument(
        "--floor-mm", type=_POSITIVE_MM, default=0.01,
        help="refinement floor: no bisection below this motion (default 0.01)",
    )  # fmt: skip
    p.add_argument("--safety-mm", type=number("mm", 0.0, 1e4), default=0.0,
                   help="clearance required; less counts as a collision (default 0)")  # fmt: skip


def exit_code(rep) -> int:
    """1 if a collision was found or cannot be excluded (near-contact), else 0."""
    return 1 if rep.collisions or rep.near_contacts else 0


def _progress(desc: str, quiet: bool):
    from .subcommands import TqdmProgress

    return TqdmProgress(desc, disable=quiet)


def run_check(args) -> int:
    from kinematics.params import ConfigError
    from kinematics.trajectory import load_trajectory
    from kinematics.trajectory_check import check_trajectory

    cf = _other_cell(args)
    if cf is not None:
        return run_cell_check(args, cf)
    scene = _scene(args)
    traj = load_trajectory(args.file, scene)
    if args.floor_mm > args.margin_mm:
        raise ConfigError(
            f"--floor-mm {args.floor_mm:g}: must be <= --margin-mm ({args.margin_mm:g} mm)"
        )
    bar = _progress(f"check {traj.name}", args.quiet or args.json)
    try:
        rep = check_trajectory(scene, traj, margin=args.margin_mm * MM, floor=args.floor_mm * MM,
                               safety=args.safety_mm * MM, progress=bar)  # fmt: skip
    finally:
        bar.close()
    return _print_report(args, scene.name, rep)


def key_values(items, which: str, keys: dict) -> Iterator[tuple[str, float]]:
    """(key, finite value) of ``--WHICH KEY=VALUE[,KEY=VALUE]`` items, KEY in ``keys`` (a
    dict key -> (column, factor, unit)); anything else raises ConfigError naming it."""
    for item in ",".join(items or []).split(","):
        if not item.strip():
            continue
        key, eq, value = item.partition("=")
        key = key.strip()
        if not eq or key not in keys:
            raise ConfigError(
                f"--{which}: {item.strip()!r}: expected KEY=VALUE with KEY one of {list(keys)}"
            )
        try:
            v = float(value)
        except ValueError:
            raise ConfigError(f"--{which}: {key} = {value.strip()!r} is not a number") from None
        if not math.isfinite(v):
            raise ConfigError(f"--{which}: {key} = {v} {keys[key][2]}: must be a finite number")
        yield key, v


def parse_pose(
    scene, base_name: str | None, items: list[str] | None, which: str, range_check: bool = True
):
    """A Configuration: the named pose (default: the scene's pose) with KEY=VALUE
    overrides in file-column units (``z_mm=300``); finite, and in the scene's ranges
    unless ``range_check`` is False (ConfigError naming ``--<which> KEY``)."""
    from kinematics.params import Q_FIELDS, ConfigError, Configuration
    from kinematics.trajectory import COLUMNS

    base = scene.pose
    if base_name:
        try:
            base = scene.pose_named(base_name)
        except KeyError as exc:
            raise ConfigError(f"--{which}-pose: {exc.args[0]}") from None
    q = base.as_array()
    for key, v in key_values(items, which, COLUMNS):
        j, unit, u = COLUMNS[key]
        q[j] = v * unit
    try:
        cfg = Configuration.from_array(q)
    except ConfigError as exc:
        raise ConfigError(f"--{which}: {exc}") from None
    if range_check:
        names = {Q_FIELDS[j]: f"--{which} {k}" for k, (j, _, _) in COLUMNS.items()}
        scene.check_pose(cfg, names=names)
    return cfg


def run_plan(args) -> int:
    from kinematics.params import ConfigError
    from kinematics.planner import plan
    from kinematics.trajectory import load_trajectory, save_trajectory
    from kinematics.trajectory_check import check_trajectory

    cf = _other_cell(args)
    if cf is not None:
        return run_cell_plan(args, cf)
    scene = _scene(args)
    start = parse_pose(scene, args.start_pose, args.start, "start")
    goal = parse_pose(scene, args.goal_pose, args.goal, "goal")
    if args.max_nodes < args.nodes:
        raise ConfigError(f"--max-nodes {args.max_nodes}: must be >= --nodes ({args.nodes})")
    bar = _progress("plan", args.quiet or args.json)
    try:
        res = plan(
            scene, start, goal, seed=args.seed, nodes=args.nodes, max_nodes=args.max_nodes,
            margin=args.margin_mm * MM, safety=args.safety_mm * MM,
            speed=args.speed_mm_s * MM, progress=bar,
            name=f"{args.start_pose or 'start'} -> {args.goal_pose or 'goal'}",
        )  # fmt: skip
    finally:
        bar.close()
    return _plan_output(
        args,
        scene.name,
        res,
        lambda path: check_trajectory(scene, load_trajectory(path, scene)),
        lambda traj, comment: save_trajectory(traj, args.out, comment=comment),
    )


def parse_cell_pose(cf, base_name: str | None, items: list[str] | None, which: str):
    """A joint vector (dof,) SI of any cell: the named pose (default: the scene's [pose])
    with ``robot.joint_deg=VALUE`` overrides; finite and within the joint ranges
    (ConfigError naming ``--<which> KEY``, its unit and range)."""
    import numpy as np

    from kinematics.cell_trajectory import joint_keys
    from kinematics.params import ConfigError

    q = np.array(cf.pose, dtype=np.float64)
    if base_name:
        try:
            q = np.array(cf.pose_named(base_name).q, dtype=np.float64)
        except ConfigError as exc:
            raise ConfigError(f"--{which}-pose: {exc}") from None
    keys = joint_keys(cf)
    for key, v in key_values(items, which, keys):
        k, f, u = keys[key]
        j = cf.cell.joints[k]
        if not j.lower - 1e-9 <= v * f <= j.upper + 1e-9:
            raise ConfigError(
                f"--{which} {key} = {v:g} {u}: outside the joint's range "
                f"[{j.lower / f:g}, {j.upper / f:g}] {u}"
            )
        q[k] = v * f
    return q


def run_cell_plan(args, cf) -> int:
    """``trajectory plan`` on any cell (:func:`kinematics.cell_planner.plan_cell`)."""
    from kinematics.cell_planner import plan_cell
    from kinematics.cell_trajectory import (
        check_cell_trajectory,
        load_cell_trajectory,
        save_cell_trajectory,
    )
    from kinematics.params import ConfigError

    start = parse_cell_pose(cf, args.start_pose, args.start, "start")
    goal = parse_cell_pose(cf, args.goal_pose, args.goal, "goal")
    if args.max_nodes < args.nodes:
        raise ConfigError(f"--max-nodes {args.max_nodes}: must be >= --nodes ({args.nodes})")
    bar = _progress("plan", args.quiet or args.json)
    try:
        res = plan_cell(
            cf, start, goal, seed=args.seed, nodes=args.nodes, max_nodes=args.max_nodes,
            margin=args.margin_mm * MM, safety=args.safety_mm * MM,
            speed=args.speed_mm_s * MM, progress=bar,
            name=f"{args.start_pose or 'start'} -> {args.goal_pose or 'goal'}",
        )  # fmt: skip
    finally:
        bar.close()
    return _plan_output(args, cf.name, res, lambda path: check_cell_trajectory(
        cf, load_cell_trajectory(path, cf)), lambda traj, comment: save_cell_trajectory(
        cf, traj, args.out, comment=comment))  # fmt: skip


def _plan_output(args, scene_name: str, res, recheck, save) -> int:
    """Write, re-check and report a plan (``recheck(path)`` -> report, ``save(traj,
    comment)`` -> path); exit 0 if proven free within the limits, 1 otherwise."""
    out: dict = {"scene": scene_name, "found": res is not None}
    rep = None
    if res is not None:
        comment = (
            f"planned by multirobot trajectory plan (seed {args.seed}): {res.nodes} nodes, "
            f"{res.edges} edges checked, clearance > {args.safety_mm:g} mm"
        )
        path = save(res.trajectory, comment)
        rep = recheck(path)
        out.update({
            "file": str(path), "straight_line_free": res.straight_free, "nodes": res.nodes,
            "edges_checked": res.edges, "samples": res.samples, "seconds": res.seconds,
            "waypoints": len(res.path), "raw_waypoints": len(res.raw),
            "length_mm": res.length / MM, "raw_length_mm": res.raw_length / MM,
            "duration_s": res.trajectory.duration, "recheck": rep.to_dict(),
        })  # fmt: skip
    if args.json:
        print(json.dumps(out, indent=2, ensure_ascii=False))  # noqa: T201
    elif res is None:
        print(f"no path found with up to {args.max_nodes} roadmap nodes")  # noqa: T201
    else:
        assert rep is not None
        proof = "proven free" if rep.proven_free else "NOT proven"
        lines = [
            "straight motion is free" if res.straight_free else "straight motion collides",
            f"roadmap: {res.nodes} nodes, {res.edges} edges checked ({res.samples} samples), "
            f"{res.seconds:.2f} s",
            f"path: {len(res.raw)} -> {len(res.path)} waypoints after shortcutting, length "
            f"(link-point travel bound) {res.raw_length / MM:.1f} -> {res.length / MM:.1f} mm, "
            f"{res.trajectory.duration:.3g} s at ≤ {args.speed_mm_s:g} mm/s",
            f"wrote {out['file']}; re-check: {proof}, minimum clearance "
            f"{rep.min_clearance / MM:.3f} mm (certified ≥ "
            f"{rep.lower_bound / MM:.3f} mm)",
        ]  # fmt: skip
        print("\n".join(lines))  # noqa: T201
    if res is None or rep is None:
        return 1
    return 0 if rep.proven_free and not rep.limit_violations else 1


def run_cell_view(args, cf, port: int) -> int:
    """``trajectory view`` on any cell: the trajectory is checked and played in the any-cell
    viewer (:class:`viewer.any_cell_player.CellPlayer`), starting at its first collision (or
    its start)."""
    from kinematics.cell_trajectory import check_cell_trajectory, load_cell_trajectory
    from viewer.any_cell import AnyCellView
    from viewer.any_cell_player import CellPlayer
    from viewer.ports import moved_note

    traj = load_cell_trajectory(args.file, cf)
    rep = check_cell_trajectory(cf, traj)
    view = AnyCellView(cf, host=args.host, port=port)
    player = CellPlayer(view, rep)
    try:
        note = moved_note(args, view.server.get_port())
        s = player.seek_first_collision()
        head = f"multirobot trajectory view: {view.url}{note} (pose at t = {player.t:.7g} s)"
        if args.once:
            print("\n".join([head, *report_lines(rep), s.text(cf)]))  # noqa: T201
            return 0
        print(f"{head}  (Ctrl-C to stop)")  # noqa: T201
        view.serve()
    finally:
        player.close()
        view.close()
    return 0


def run_view(args) -> int:
    from viewer.ports import moved_note

    from .subcommands import server_port

    port = server_port(args)  # before importing viser and compiling anything
    cf = _other_cell(args)
    if cf is not None:
        return run_cell_view(args, cf, port)
    from viewer.cell_view import CellView

    view = CellView(args.scene, host=args.host, port=port, background_layers=not args.once)
    try:
        note = moved_note(args, view.server.get_port())
        rep = view.load_trajectory(args.file)
        if args.once:
            view.player.seek(rep.first_collision.first if rep.first_collision else 0.0)
            print("\n".join([f"multirobot trajectory view: {view.url}{note}",  # noqa: T201
                             *report_lines(rep), (view.last or view.update()).text()]))  # fmt: skip
            return 0
        print(f"multirobot trajectory view: open {view.url}{note}  (Ctrl-C to stop)")  # noqa: T201
        view.serve()
    finally:
        view.close()
    return 0


def register(sub: argparse._SubParsersAction) -> None:
    """Add ``trajectory`` with its actions check / plan / view."""
    from .subcommands import add_server_arguments

    p = sub.add_parser(
        "trajectory", help="check, plan or play trajectories of all robots of a cell"
    )
    acts = p.add_subparsers(dest="action", required=True)

    c = acts.add_parser("check", help="certified interference check and tripod limits of a "
                        "trajectory file (exit 1 on collision)")  # fmt: skip
    c.add_argument("file", help="trajectory file (.toml or .csv; columns t_s, z_mm, psi_deg, ...)")
    _add_common(c)
    _add_check_options(c)
    c.set_defaults(func=run_check)

    pl = acts.add_parser("plan", help="collision-free path between two poses -> trajectory file")
    pl.add_argument("--start-pose", help="start at a named pose of the scene")
    pl.add_argument("--start", action="append", help="start values: " + _PLAN_HELP)
    pl.add_argument("--goal-pose", help="goal: a named pose of the scene")
    pl.add_argument("--goal", action="append", help="goal values: " + _PLAN_HELP)
    pl.add_argument("--out", required=True, help="trajectory file to write (.toml or .csv)")
    pl.add_argument("--seed", type=integer(0, 2**63 - 1), default=0,
                    help="random seed (default 0)")  # fmt: skip
    pl.add_argument("--nodes", type=integer(2, 10**7), default=1000,
                    help="initial roadmap nodes (1000)")  # fmt: skip
    pl.add_argument("--max-nodes", type=integer(2, 10**7), default=16000,
                    help="give up beyond (16000)")  # fmt: skip
    pl.add_argument("--safety-mm", type=_POSITIVE_MM, default=1.0,
                    help="clearance required (1 mm)")  # fmt: skip
    pl.add_argument("--margin-mm", type=_POSITIVE_MM, default=5.0,
                    help="edge sampling margin (5 mm)")  # fmt: skip
    pl.add_argument("--speed-mm-s", type=number("mm/s", 0.0, 1e6, lo_open=True), default=200.0,
                    help="link-point speed bound for the timing (200 mm/s)")  # fmt: skip
    _add_common(pl)
    pl.set_defaults(func=run_plan)

    v = acts.add_parser("view", help="play a trajectory in the 3-D viewer")
    v.add_argument("file", help="trajectory file (.toml or .csv)")
    v.add_argument("--scene", default=None,
                   help="scene TOML file, any cell (default: the paper's scene)")  # fmt: skip
    add_server_arguments(v)
    v.add_argument(
        "--once", action="store_true",
        help="load, check, go to the first collision (or t = 0), print, exit",
    )  # fmt: skip
    v.set_defaults(func=run_view)
