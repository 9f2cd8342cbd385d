"""``multirobot pairs SCENE`` and ``multirobot check`` on any cell (schema-2 scenes).

``pairs`` lists the checked pairs and every excluded pair with its reason, and for capsules
fitted around meshes how far each stands off its mesh (the gap of
:mod:`kinematics.robots.capsule_fit`). ``check`` on the paper's cell is today's command
(:func:`commands.cli.cmd_check`, the fused kernel); on any other cell it checks the pose with
:meth:`kinematics.cell.Cell.check` and lists every colliding pair. Joint values come from
``--pose NAME`` and ``--joint ROBOT.JOINT_deg=VALUE`` (or ``_mm``), in the scene file's
keys. Exit codes: 0 free, 1 collides, 2 bad input.

:mod:`commands.cli` adds ``pairs`` with :func:`register` and runs ``check`` as
:func:`cmd_check_any`, with :func:`add_joint_argument` among its options.
"""

from __future__ import annotations

import argparse
import json
import logging
import math
from collections.abc import Sequence

from kinematics.params import DEG, MM, ConfigError

log = logging.getLogger(__name__)


def add_joint_argument(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "--joint", action="append", default=[], metavar="ROBOT.JOINT_UNIT=VALUE",
        help="a joint value in the scene file's key, e.g. ur5.elbow_joint_deg=30 or "
        "tripod.z_mm=450 (repeatable; any cell)",
    )  # fmt: skip


def _load_cell(args):
    from kinematics.scene_file import load_cell

    return load_cell(args.scene, range_check=getattr(args, "range_check", True))


def _joint_values(cf, items: Sequence[str]) -> dict[int, float]:
    """``--joint key=value`` -> {joint index: SI value}; ConfigError naming the option."""
    keys = {cf.joint_key(k): k for k in range(cf.cell.dof)}
    out: dict[int, float] = {}
    for item in items:
        key, sep, text = item.partition("=")
        key = key.strip()
        if not sep:
            raise ConfigError(f"--joint {item!r}: expected ROBOT.JOINT_deg=VALUE (or _mm)")
        if key not in keys:
            raise ConfigError(
                f"--joint {item!r}: {key!r} is not a joint of the scene (joints: {', '.join(keys)})"
            )
        try:
            v = float(text)
        except ValueError:
            raise ConfigError(f"--joint {item!r}: {text!r} is not a number") from None
        if not math.isfinite(v):
            raise ConfigError(f"--joint {item!r}: must be a finite number")
        out[keys[key]] = v * (DEG if key.endswith("_deg") else MM)
    return out


def cell_pose(cf, args):
    """The pose of ``--pose`` (default: the scene's [pose]) with ``--joint`` values, checked
    against the joint ranges unless ``--no-range-check``."""
    q = cf.pose.copy()
    if getattr(args, "pose", None):
        q = cf.pose_named(args.pose).q.copy()
    for k, v in _joint_values(cf, getattr(args, "joint", []) or []).items():
        q[k] = v
    if getattr(args, "range_check", True):
        for k, j in enumerate(cf.cell.joints):
            if not j.lower - 1e-9 <= q[k] <= j.upper + 1e-9:
                f, u = (DEG, "deg") if j.unit == "rad" else (MM, "mm")
                raise ConfigError(
                    f"{cf.joint_key(k)} = {q[k] / f:g} {u}: outside the joint's range "
                    f"[{j.lower / f:g}, {j.upper / f:g}] {u} (--no-range-check to check it anyway)"
                )
    return q


def _paper_options_given(args) -> list[str]:
    from .cli import POSE_OPTION_NAMES

    return [opt for fld, opt in POSE_OPTION_NAMES.items() if getattr(args, fld, None) is not None]


def cmd_check_any(args) -> int:
    """``check`` on any scene: today's command on the paper's cell, the Cell elsewhere."""
    cf = _load_cell(args)
    if cf.scene is not None and not getattr(args, "joint", None):
        from .cli import cmd_check

        return cmd_check(args)
    given = _paper_options_given(args)
    if given and cf.scene is None:
        raise ConfigError(
            f"{', '.join(given)}: options of the paper's cell; in this scene give joints as "
            f"--joint KEY=VALUE (keys: {', '.join(cf.joint_key(k) for k in range(cf.cell.dof))})"
        )
    if given:
        raise ConfigError(f"{', '.join(given)}: give either these options or --joint, not both")
    q = cell_pose(cf, args)
    names = cf.cell.pair_names
    clear = cf.cell.pair_clearances(q[None, :])[0]
    res = cf.cell.check(q[None, :])
    if not math.isfinite(float(res.clearance[0])):
        raise ConfigError("the clearance is not a finite number at this pose")
    colliding = [k for k in range(len(names)) if clear[k] <= 0.0]
    if bool(res.collide[0]) != bool(colliding):  # pragma: no cover - two exact paths disagree
        log.warning("kernel and pair-by-pair check disagree at a touching pair")
    imin = int(res.min_pair[0])
    result = {
        "scene": cf.name,
        "pose": getattr(args, "pose", None) or "[pose]",
        "joints": cf.to_edge(q),
        "collides": bool(res.collide[0]),
        "colliding_pairs": [
            {"pair": names[k], "clearance_mm": float(clear[k] / MM)} for k in colliding
        ],
        "min_clearance_mm": float(res.clearance[0] / MM),
        "min_pair": names[imin],
    }
    if getattr(args, "all_pairs", False):
        result["pairs"] = [{"pair": n, "clearance_mm": float(c / MM)} for n, c in zip(names, clear)]
    if getattr(args, "json", False):
        print(json.dumps(result, indent=2, ensure_ascii=False))  # noqa: T201
    else:
        out = [f"scene {cf.name}: pose {result['pose']}"]
        out += [f"  {k} = {v:g}" for k, v in result["joints"].items()]
        if result["collides"]:
            out.append(f"COLLISION: {len(colliding)} pair(s) intersect")
            for c in result["colliding_pairs"]:
                out.append(f"  {c['pair']:<44} clearance {c['clearance_mm']:9.3f} mm")
        else:
            out.append("no link intersection")
        out.append(
            f"minimum clearance {result['min_clearance_mm']:.3f} mm between {result['min_pair']}"
        )
        if "pairs" in result:
            out.append("all pairs:")
            out += [f"  {c['pair']:<44} {c['clearance_mm']:10.3f} mm" for c in result["pairs"]]
        print("\n".join(out))  # noqa: T201
    return 1 if result["collides"] else 0


def _gap_mm(g: float) -> float | None:
    return None if math.isnan(g) else g / MM


def cmd_pairs(args) -> int:
    """The pair table of a scene with the reason of every excluded pair."""
    cf = _load_cell(args)
    table = cf.cell.pairs
    sources = {}
    for r in cf.cell.robots:
        for c in getattr(r, "capsules", ()):
            sources[f"{r.name}/{c.link}"] = c.source
    gap, body = table.largest_gap()
    result = {
        "scene": cf.name,
        "checked": [dict(zip(("a", "b"), table.names(p)), kind=p.kind) for p in table.checked],
        "excluded": [
            dict(zip(("a", "b"), table.names(e)), reason=e.reason, detail=e.detail)
            for e in table.excluded
        ],
        "bodies": [
            {
                "name": b.name,
                "kind": b.kind,
                "robot": b.robot,
                "gap_mm": _gap_mm(b.gap),
                "capsule": sources.get(b.name, "exact" if b.kind == "capsule" else None),
            }
            for b in table.bodies
        ],  # fmt: skip
        "largest_gap_mm": gap / MM if body is not None else None,
        "largest_gap_body": body,
    }
    if args.json:
        print(json.dumps(result, indent=2, ensure_ascii=False))  # noqa: T201
        return 0
    out = [f"scene {cf.name}: {len(table.bodies)} bodies", table.text()]
    fitted = [b for b in result["bodies"] if b["capsule"] not in (None, "exact")]
    if fitted:
        out.append("capsule gaps (how far each capsule stands off its link's geometry):")
        for b in sorted(fitted, key=lambda b: -(b["gap_mm"] or 0.0)):
            g = "unknown" if b["gap_mm"] is None else f"{b['gap_mm']:.1f} mm"
            out.append(f"  {b['name']:<36} {g:>10} ({b['capsule']})")
    print("\n".join(out))  # noqa: T201
    return 0


def register(sub: argparse._SubParsersAction) -> None:
    """Add ``pairs``."""
    from .cli import add_scene_argument

    p = sub.add_parser("pairs", help="the pair table of a scene: checked and excluded pairs")
    add_scene_argument(p)
    p.add_argument("--json", action="store_true", help="machine-readable output")
    p.set_defaults(func=cmd_pairs)
