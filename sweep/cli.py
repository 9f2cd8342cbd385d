"""The ``sweep`` and ``optimize placement`` subcommands (registered by commands/cli.py)."""

from __future__ import annotations

import argparse
import json
import math

from commands.cli import integer, number  # the checked option types of every command


def _add_cluster_options(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "--scheduler",
        default=None,
        help="tcp://HOST:PORT of a running Dask scheduler, or 'synchronous' (this "
        "process, serially); default: a LocalCluster",
    )
    p.add_argument(
        "--workers",
        type=integer(1, 1024),
        default=None,
        help="local worker processes (default: one per core)",
    )
    p.add_argument(
        "--numba-threads",
        type=integer(1, 256),
        default=1,
        help="Numba threads per task on a cluster (default 1: one per worker)",
    )


def _executor(args):

    from .run import make_executor

    return make_executor(args.scheduler, args.workers, args.numba_threads)


def _sweep(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("sweep", help="parameter sweep of the cell on Dask (results: Parquet)")
    p.add_argument("spec", help="sweep file (TOML), e.g. assets/sweeps/serial_placement.toml")
    p.add_argument(
        "--out",
        default=None,
        help="result store directory (default out/sweeps/<sweep name>); a rerun "
        "computes only the points missing from it",
    )
    p.add_argument(
        "--points-per-task",
        type=integer(1, 10**7),
        default=None,
        help="design points per Dask task (default: guided, 0.1 to 1 s of work per task)",
    )
    _add_cluster_options(p)
    p.add_argument("--json", action="store_true", help="print the summary as JSON")
    p.add_argument("--quiet", action="store_true", help="no progress bar")

    def run(args) -> int:
        from pathlib import Path

        from .run import run_sweep
        from .spec import load_spec

        spec = load_spec(args.spec)
        out = Path(args.out) if args.out else Path("out") / "sweeps" / spec.name
        text = Path(args.spec).read_text(encoding="utf-8")
        with _executor(args) as ex:
            res = run_sweep(
                spec,
                out,
                ex,
                progress=not args.quiet,
                spec_text=text,
                points_per_task=args.points_per_task,
            )
            where = ex.description
        st = res.stats
        summary = {
            "store": str(out),
            "spec_hash": spec.hash,
            "executor": where,
            "design_points": res.total,
            "already_in_store": res.already,
            "computed": res.computed,
            "errors": res.errors,
            "tasks": st.tasks,
            "resubmitted_tasks": st.resubmitted,
            "seconds": res.seconds,
            "points_per_s": res.computed / res.seconds if res.seconds > 0 else None,
        }
        if args.json:
            print(json.dumps(summary, indent=2, ensure_ascii=False))  # noqa: T201
        else:
            rate = summary["points_per_s"]
            print(  # noqa: T201
                f"sweep {spec.name} ({spec.hash}): {res.total} points, {res.already} already "
                f"in {out}, {res.computed} computed ({res.errors} with an error) in "
                f"{res.seconds:.1f} s"
                + (f" = {rate:.1f} points/s" if rate else "")
                + f" on {where}, {st.tasks} tasks"
            )
        return 0

    p.set_defaults(func=run)


def _optimize(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("optimize", help="optimise the cell (placement of the serial arm)")
    osub = p.add_subparsers(dest="what", required=True)
    q = osub.add_parser(
        "placement",
        help="best placement (x_s, y_s, λ) of the serial arm: coarse sweep on Dask + local "
        "refinement; writes a scene file with the best one",
    )
    q.add_argument(
        "scene", nargs="?", default=None, help="scene TOML file (default: the paper's scene)"
    )
    q.add_argument(
        "--x-range-mm",
        type=number("mm", -1e4, 1e4),
        nargs=3,
        metavar=("MIN", "MAX", "STEP"),
        default=(-800.0, 400.0, 100.0),
        help="x_s range and coarse step [mm]",
    )
    q.add_argument(
        "--y-range-mm",
        type=number("mm", -1e4, 1e4),
        nargs=3,
        metavar=("MIN", "MAX", "STEP"),
        default=(-800.0, 400.0, 100.0),
        help="y_s range and coarse step [mm]",
    )
    q.add_argument(
        "--lambda-range-deg",
        type=number("deg", -3600, 3600),
        nargs=3,
        metavar=("MIN", "MAX", "STEP"),
        default=(-180.0, 165.0, 15.0),  # the paper scene's λ range [-180, 180]°
        help="λ range and coarse step [deg]",
    )
    q.add_argument(
        "--final-step-mm",
        type=number("mm", 0, 1e4, lo_open=True),
        default=25.0,
        help="refinement lattice step of x_s, y_s [mm] (default 25)",
    )
    q.add_argument(
        "--final-step-deg",
        type=number("deg", 0, 360, lo_open=True),
        default=3.75,
        help="refinement lattice step of λ [deg] (default 3.75)",
    )
    q.add_argument(
        "--objective",
        choices=("shared-reach", "footprint", "distance"),
        default="shared-reach",
        help="maximise the shared reach, minimise the footprint, or minimise the "
        "distance between the technological areas",
    )
    q.add_argument(
        "--require",
        choices=("safe", "possible"),
        default="safe",
        help="verdict the poses' technological areas must have (possible = do not intersect)",
    )
    q.add_argument(
        "--pose",
        action="append",
        default=None,
        help="named pose of the scene that must be safe (repeatable; default: the "
        "scene's current pose)",
    )
    q.add_argument(
        "--trajectory",
        action="append",
        default=[],
        help="trajectory file that must be collision-free (repeatable)",
    )
    q.add_argument(
        "--work-zone-mm",
        type=number("mm", -1e4, 1e4),
        nargs=6,
        metavar=("X0", "Y0", "Z0", "X1", "Y1", "Z1"),
        help="box in frame 0 both robots must reach (certain voxels)",
    )
    q.add_argument(
        "--reach",
        choices=("swept", "pose"),
        default="swept",
        help="tripod workspace for the shared reach: swept over φ or at the pose's φ",
    )
    q.add_argument(
        "--seeds", type=integer(1, 100), default=3, help="coarse points refined (default 3)"
    )
    q.add_argument(
        "--radius",
        type=integer(1, 5),
        default=2,
        help="final exhaustive neighbourhood, in final steps (default 2)",
    )
    q.add_argument("--top", type=integer(1, 1000), default=3, help="placements printed (default 3)")
    q.add_argument(
        "--out",
        default=None,
        help="scene file written with the best placement (default out/<scene>_optimized.toml)",
    )
    _add_cluster_options(q)
    q.add_argument("--json", action="store_true")

    def run(args) -> int:
        from pathlib import Path

        from .optimize import Axis, Problem, optimize_placement, write_best_scene
        from .spec import CURRENT

        xr, yr, lr = args.x_range_mm, args.y_range_mm, args.lambda_range_deg
        axes = (
            Axis("--x-range-mm", xr[0], xr[1], xr[2], args.final_step_mm, "mm"),
            Axis("--y-range-mm", yr[0], yr[1], yr[2], args.final_step_mm, "mm"),
            Axis("--lambda-range-deg", lr[0], lr[1], lr[2], args.final_step_deg, "deg"),
        )
        problem = Problem(
            scene=args.scene,
            axes=axes,
            objective=args.objective,
            require=args.require,
            poses=tuple(args.pose or [CURRENT]),
            trajectories=tuple(args.trajectory),
            reach=args.reach,
            zone_mm=tuple(args.work_zone_mm) if args.work_zone_mm else None,
            seeds=args.seeds,
            radius=args.radius,
        )
        with _executor(args) as ex:
            res = optimize_placement(problem, ex)
        out: dict = {
            "objective": problem.objective,
            "evaluated": res.evaluated,
            "coarse_points": res.coarse_points,
            "feasible": res.feasible_points,
            "rounds": res.rounds,
            "best": [_evidence(r) for r in res.best[: args.top]],
        }
        if res.best:
            name = Path(args.scene).stem if args.scene else "paper"
            path = Path(args.out) if args.out else Path("out") / f"{name}_optimized.toml"
            out["scene_written"] = str(write_best_scene(problem, res.best[0], path))
        if args.json:
            print(json.dumps(out, indent=2, ensure_ascii=False, default=float))  # noqa: T201
        else:
            lines = [
                f"optimize placement ({problem.objective}, areas {problem.require}): "
                f"{res.evaluated} placements evaluated ({res.coarse_points} coarse, "
                f"{res.feasible_points} feasible), {res.rounds} refinement rounds"
            ]
            if not res.best:
                lines.append("no placement meets the constraints")
            for i, e in enumerate(out["best"]):
                lines.append(
                    f"  #{i + 1} x={e['x_mm']:g} mm y={e['y_mm']:g} mm λ={e['lambda_deg']:g}°: "
                    f"Δ = {_mm(e['distance_mm'])} ({e['verdict']}), shared reach "
                    f"{e['shared_reach_certain_voxels']} certain / "
                    f"{e['shared_reach_possible_voxels']} possible voxels, footprint "
                    f"{e['footprint_m2']:.3f} m²"
                    + "".join(f", {k}: {v}" for k, v in e.get("trajectories", {}).items())
                )
            if "scene_written" in out:
                lines.append(f"wrote {out['scene_written']} (the best placement)")
            print("\n".join(lines))  # noqa: T201
        return 0 if res.best else 1

    q.set_defaults(func=run)


def _mm(v: float | None) -> str:
    """A distance for the text report; None = beyond the checker's index margin."""
    return "beyond the index margin" if v is None else f"{v:.1f} mm"


def _evidence(row: dict) -> dict:
    tr = {}
    for k, v in row.items():
        if k.startswith("trajectory.") and k.endswith(".collides"):
            label = k[len("trajectory.") : -len(".collides")]
            mc = row[f"trajectory.{label}.min_clearance_mm"]
            tr[label] = ("collides" if v else "collision-free") + f" (min clearance {mc:.1f} mm)"
    out = {
        "x_mm": row["placement.x_mm"],
        "y_mm": row["placement.y_mm"],
        "lambda_deg": row["placement.lambda_deg"],
        "distance_mm": row["placement.required.distance_mm"],
        "verdict": row["placement.required.verdict"],
        "closest_pose": row["placement.required.pose"],
        "shared_reach_certain_voxels": row["shared_reach.certain_voxels"],
        "shared_reach_possible_voxels": row["shared_reach.possible_voxels"],
        "shared_reach_certain_m3": row["shared_reach.certain_m3"],
        "footprint_m2": row["footprint_m2"],
    }
    if tr:
        out["trajectories"] = tr
    if not math.isfinite(out["distance_mm"]):
        out["distance_mm"] = None
    return out


REGISTRARS = [_sweep, _optimize]
