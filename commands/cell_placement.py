"""``multirobot placement SCENE`` on a cell other than the paper's: the certified verdict
between two robots at their scene mounts (:mod:`coverings.cell_placement`), with the paper-style
voxel criterion beside it."""

from __future__ import annotations

import argparse
import json
import time

#: URDF layers computed for a placement when no cache matches: joint boxes of the paving
DEFAULT_URDF_BUDGET = 200_000


def add_arguments(p: argparse.ArgumentParser) -> None:
    """The options of the any-cell path (the paper's scene ignores them)."""
    from .cli import integer, number

    p.add_argument("--robots", default=None, metavar="A,B",
                   help="two robots of a non-paper cell (default: every pair)")  # fmt: skip
    p.add_argument("--urdf-delta-mm", type=number("mm", 1.0, 200.0), default=20.0,
                   help="δ [mm] of URDF robots' layers (default 20; an urdf-covering layer "
                   "at this or a finer δ and budget is reused, never replaced)")  # fmt: skip
    p.add_argument("--area-delta-mm", type=number("mm", 1.0, 200.0), default=20.0,
                   help="δ [mm] of a tripod's (other than the paper's) or planar arm's area "
                   "computed for the placement (default 20; cached by parameter hash)")  # fmt: skip
    p.add_argument("--urdf-budget", type=integer(1, 10**9), default=DEFAULT_URDF_BUDGET,
                   help=f"joint boxes of a URDF robot's paving when no cache matches (default "
                   f"{DEFAULT_URDF_BUDGET}; `urdf-covering` defaults to more)")  # fmt: skip


def run_cell(args, cf) -> int:
    """The verdicts for the robot pairs of the cell file ``cf``; exit 0 iff all proven safe."""
    from pathlib import Path

    from coverings.cell_placement import PROVEN_SAFE, CellPlacement, robot_area, robot_pairs
    from kinematics.config import ASSETS
    from kinematics.params import MM, ConfigError

    paper_only = [o for o, v in (("--x-mm", args.x_mm), ("--y-mm", args.y_mm),
                                 ("--lambda-deg", args.lambda_deg), ("--pose", args.pose),
                                 ("--map", args.map), ("--swept", args.swept),
                                 ("--certain", args.certain)) if v]  # fmt: skip
    if paper_only or args.criterion == "paper":
        bad = paper_only + (["--criterion paper"] if args.criterion == "paper" else [])
        raise ConfigError(f"{', '.join(bad)}: options of the paper's cell (serial arm "
                          f"placements); {cf.name} places its robots at their scene mounts "
                          "(use --robots A,B; the paper criterion is printed beside)")  # fmt: skip
    names = None if args.robots is None else [n.strip() for n in args.robots.split(",")]
    pairs = robot_pairs(cf.cell, names)
    if not pairs:
        raise ConfigError(f"{cf.name}: fewer than two robots, nothing to place")
    cache = Path(args.layers) if args.layers else ASSETS / "coverings" / cf.name
    areas: dict[int, object] = {}
    out: dict = {"scene": cf.name, "criterion": "certified", "robot_pairs": []}
    for ia, ib in pairs:
        for i in (ia, ib):
            if i not in areas:
                t0 = time.perf_counter()
                areas[i] = robot_area(cf.cell, i, delta=args.urdf_delta_mm * MM,
                                      budget=args.urdf_budget, cache=cache,
                                      area_delta=args.area_delta_mm * MM)  # fmt: skip
                out.setdefault("areas", {})[cf.cell.robots[i].name] = {
                    "source": areas[i].source,  # type: ignore[attr-defined]
                    "voxels": areas[i].area.count,  # type: ignore[attr-defined]
                    "delta_mm": areas[i].area.delta * 1e3,  # type: ignore[attr-defined]
                    "seconds": round(time.perf_counter() - t0, 3),
                }
        cp = CellPlacement(cf.cell, areas[ia], areas[ib])  # type: ignore[arg-type]
        proof = cp.prove()
        entry = {"robots": [cp.a.name, cp.b.name], **proof.as_dict(),
                 "stats": proof.stats, "paper": cp.paper()}  # fmt: skip
        out["robot_pairs"].append(entry)
    ok = all(e["verdict"] == PROVEN_SAFE for e in out["robot_pairs"])
    if args.json:
        print(json.dumps(out, indent=2))  # noqa: T201
        return 0 if ok else 1
    lines = [f"{cf.name}: placement at the scene mounts (certified criterion)"]
    for name, a in out.get("areas", {}).items():
        lines.append(f"  area {name}: {a['voxels']} voxels at δ = {a['delta_mm']:g} mm "
                     f"({a['source']}; {a['seconds']:.1f} s)")  # fmt: skip
    for e in out["robot_pairs"]:
        a, b = e["robots"]
        s = (
            f"  {a} -- {b}: {e['verdict']}: lower bound {e['lower_bound_mm']:.1f} mm vs radii "
            f"{e['radii_sum_mm']:.1f} mm"
        )
        if e["witness"]:
            w = e["witness"]
            s += f"; witness {w['links'][0]} -- {w['links'][1]} at {w['axis_distance_mm']:.1f} mm"
        elif e["verdict"] != PROVEN_SAFE:
            s += f"; gap {e['gap_mm']:.1f} mm"
            if e["best_clearance_mm"] is not None:
                s += f", least clearance found {e['best_clearance_mm']:.1f} mm"
        p = e["paper"]
        s += (
            f"  [paper (56): {p['verdict']}, Δ = {p['distance_mm']:.1f} mm, threshold "
            f"{p['threshold_mm']:.1f} mm]"
        )
        lines.append(s)
    print("\n".join(lines))  # noqa: T201
    return 0 if ok else 1
