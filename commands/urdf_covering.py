"""``multirobot urdf-covering SCENE --robot NAME``: the possible / certain workspace and
technological area of one URDF robot of a scene (:mod:`coverings.urdf_layers`), written to
``<out>/<robot>_{workspace,area}_{possible,certain}.npz`` in the robot's base frame."""

from __future__ import annotations

import argparse
import json


def cmd_urdf_covering(args) -> int:
    from coverings.urdf_layers import layers_hash, save_urdf_layers, urdf_layers
    from kinematics.config import ASSETS
    from kinematics.params import MM, ConfigError
    from kinematics.robots.urdf_chain import UrdfChain
    from kinematics.scene_file import load_cell

    if args.scene is None:
        raise ConfigError("urdf-covering needs a scene file with a robot of kind 'urdf'")
    cf = load_cell(args.scene)
    urdf = {r.name: r for r in cf.cell.robots if isinstance(r, UrdfChain)}
    if args.robot not in urdf:
        raise ConfigError(
            f"--robot {args.robot!r}: not a URDF robot of {cf.name}; URDF robots: {sorted(urdf)}"
        )
    chain = urdf[args.robot]
    lay = urdf_layers(chain, args.delta_mm * MM, budget=args.budget)
    out = args.out or ASSETS / "coverings" / cf.name
    paths = save_urdf_layers(chain, lay, out)
    result = {
        "scene": cf.name,
        "robot": chain.name,
        "frame": lay.frame,
        "tool": lay.tool,
        "delta_mm": args.delta_mm,
        "hash": layers_hash(chain, lay),
        "files": [str(p) for p in paths],
        **lay.stats,
    }
    if args.json:
        print(json.dumps(result, indent=2))  # noqa: T201
    else:
        d3 = lay.delta**3
        print(f"{chain.name} layers at δ = {args.delta_mm:g} mm written to {out}")  # noqa: T201
        for k in ("workspace", "area"):
            p, c = result[f"{k}_possible"], result[f"{k}_certain"]
            print(f"  {k}: possible {p} voxels ({p * d3:.3f} m³), "  # noqa: T201
                  f"certain {c} ({c * d3:.3f} m³)")  # fmt: skip
        print(f"  {lay.stats['boxes_evaluated']} boxes, budget hit: "  # noqa: T201
              f"{lay.stats['budget_hit']}, {lay.stats['seconds']:.1f} s")  # fmt: skip
    return 0


def register(sub: argparse._SubParsersAction) -> None:
    """Add ``urdf-covering``."""
    from coverings.urdf_layers import DEFAULT_BUDGET

    from .cli import add_scene_argument, integer, number

    p = sub.add_parser(
        "urdf-covering",
        help="possible / certain workspace and technological area of a URDF robot of a scene",
    )
    add_scene_argument(p)
    p.add_argument("--robot", required=True, help="name of a robot of kind 'urdf' in the scene")
    p.add_argument("--delta-mm", type=number("mm", 1.0, 200.0), default=20.0,
                   help="voxel edge δ [mm] (default 20)")  # fmt: skip
    p.add_argument("--budget", type=integer(1, 10**9), default=DEFAULT_BUDGET,
                   help=f"most joint boxes of the paving (default {DEFAULT_BUDGET})")  # fmt: skip
    p.add_argument("--out", default=None, help="directory (default assets/coverings/<scene>/)")
    p.add_argument("--json", action="store_true", help="print the figures as JSON")
    p.set_defaults(func=cmd_urdf_covering)
