"""``multirobot``: the command line. A thin shell over the packages; each subcommand's
defaults come from the scene file (default: the paper's scene, assets/scenes/paper.toml).

Units at this edge: millimetres and degrees (option names say which); SI inside.
Exit codes: 0 ok, 1 the checked thing collides / is unsafe, 2 bad input.
"""

from __future__ import annotations

import argparse
import json
import logging
import sys
from collections.abc import Sequence

from kinematics.params import (
    MM,
    Q_FIELDS,
    Q_UNITS,
    ConfigError,
    Configuration,
    from_edge_units,
    to_edge_units,
)

log = logging.getLogger("multirobot")

_POSE_OPTS = {
    "z": "z-mm",
    "psi": "psi-deg",
    "theta": "theta-deg",
    "phi": "phi-deg",
    "theta1": "theta1-deg",
    "theta2": "theta2-deg",
    "theta3": "theta3-deg",
    "x_s": "x-mm",
    "y_s": "y-mm",
    "lam": "lambda-deg",
}


def add_scene_argument(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "scene", nargs="?", default=None, help="scene TOML file (default: the paper's scene)"
    )


def add_pose_arguments(p: argparse.ArgumentParser) -> None:
    """--pose NAME and one option per configuration field, in mm / deg."""
    p.add_argument("--pose", help="start from a named pose of the scene file ([[poses]] name)")
    for fld, opt in _POSE_OPTS.items():
        unit = Q_UNITS[Q_FIELDS.index(fld)]
        p.add_argument(f"--{opt}", type=float, dest=fld, help=f"{fld} [{unit}]")


def pose_from_args(scene, args) -> Configuration:
    """The scene's pose, or a named one, overridden by explicit options (edge units)."""
    base = scene.pose
    if getattr(args, "pose", None):
        try:
            base = scene.pose_named(args.pose)
        except KeyError as exc:
            raise ConfigError(str(exc.args[0])) from None
    changes = {
        fld: from_edge_units(fld, getattr(args, fld))
        for fld in _POSE_OPTS
        if getattr(args, fld, None) is not None
    }
    return base.replace(**changes)


def _load(args):
    from kinematics.config import load_scene

    return load_scene(args.scene)


# ---------------------------------------------------------------------------------- check


def cmd_check(args) -> int:
    """Interference and tripod limits of one pose (Section 8, problem 1)."""
    from kinematics.interference import check_detail
    from kinematics.limits import tripod_limits
    from kinematics.model import CellModel

    scene = _load(args)
    cfg = pose_from_args(scene, args)
    model = CellModel.from_scene(scene)
    q = cfg.as_array()[None, :]
    rep = check_detail(model, q)[0]
    lim = tripod_limits(scene.tripod, q)
    colliding = rep.colliding
    imin = rep.min_index
    result = {
        "scene": scene.name,
        "pose": {opt: to_edge_units(f, getattr(cfg, f)) for f, opt in _POSE_OPTS.items()},
        "collides": bool(colliding),
        "colliding_pairs": [
            {"pair": rep.names[p], "clearance_mm": rep.clearance[p] / MM} for p in colliding
        ],
        "min_clearance_mm": float(rep.clearance[imin] / MM),
        "min_pair": rep.names[imin],
        "closest_points_mm": (rep.closest[imin] / MM).tolist(),
        "tripod_limits_ok": bool(lim.ok[0]),
        "tripod_limit_violations": lim.explain(0, scene.tripod),
        "leg_lengths_mm": (lim.legs[0] / MM).tolist(),
        "det_j": float(lim.det[0]),
    }
    if args.all_pairs:
        result["pairs"] = [
            {"pair": rep.names[p], "clearance_mm": float(rep.clearance[p] / MM)}
            for p in range(len(rep.names))
        ]
    if args.json:
        print(json.dumps(result, indent=2, ensure_ascii=False))  # noqa: T201
    else:
        out = [f"scene {scene.name}: " + ", ".join(f"{k}={v:g}" for k, v in result["pose"].items())]
        if colliding:
            out.append(f"COLLISION: {len(colliding)} pair(s) intersect")
            for c in result["colliding_pairs"]:
                out.append(f"  {c['pair']:<24} clearance {c['clearance_mm']:9.3f} mm")
        else:
            out.append("no link intersection")
        out.append(
            f"minimum clearance {result['min_clearance_mm']:.3f} mm between {result['min_pair']}"
        )
        legs = ", ".join(f"{v:.1f}" for v in result["leg_lengths_mm"])
        out.append(f"legs [{legs}] mm, det J = {result['det_j']:.4g}")
        if result["tripod_limit_violations"]:
            out.append("tripod limits violated:")
            out.extend("  " + v for v in result["tripod_limit_violations"])
        else:
            out.append("tripod limits ok")
        if args.all_pairs:
            out.append("all pairs:")
            for c in result["pairs"]:
                out.append(f"  {c['pair']:<24} {c['clearance_mm']:10.3f} mm")
        print("\n".join(out))  # noqa: T201
    return 1 if colliding else 0


# ---------------------------------------------------------------------------------- main


def build_parser() -> argparse.ArgumentParser:
    ap = argparse.ArgumentParser(
        prog="multirobot",
        description="Workspaces, technological areas and link interference of a tripod + "
        "serial-arm cell (Behera et al., Appl. Sci. 2021).",
    )
    ap.add_argument("-v", "--verbose", action="count", default=0, help="more log output")
    sub = ap.add_subparsers(dest="command", required=True)

    p = sub.add_parser("check", help="link interference and tripod limits of one pose")
    add_scene_argument(p)
    add_pose_arguments(p)
    p.add_argument("--json", action="store_true", help="machine-readable output")
    p.add_argument("--all-pairs", action="store_true", help="list every checked pair")
    p.set_defaults(func=cmd_check)

    for register in _registrars():
        register(sub)
    return ap


def _registrars():
    """Subcommands that live next to the code they drive (imported lazily when run)."""
    from sweep.cli import REGISTRARS as sweep_registrars

    from . import commands

    return commands.REGISTRARS + sweep_registrars


def main(argv: Sequence[str] | None = None) -> int:
    ap = build_parser()
    args = ap.parse_args(argv)
    level = logging.WARNING - 10 * args.verbose
    logging.basicConfig(
        level=max(level, logging.DEBUG), format="%(levelname)s %(name)s: %(message)s"
    )
    try:
        return int(args.func(args) or 0)
    except ConfigError as exc:
        print(f"multirobot: error: {exc}", file=sys.stderr)  # noqa: T201
        return 2
    except KeyboardInterrupt:  # pragma: no cover
        return 130


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
