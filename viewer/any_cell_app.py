"""``multirobot view SCENE`` for a cell that is not the paper's (:class:`AnyCellView`):
``--once`` builds everything, runs one update, prints a summary and exits."""

from __future__ import annotations

from kinematics.params import ConfigError
from kinematics.scene_file import CellFile

from .any_cell import AnyCellView


def once_summary(view: AnyCellView, note: str = "") -> str:
    """URL (and ``note``), robots, pose, colliding pairs, clearance, problems, update time."""
    s = view.last if view.last is not None else view.update()
    cf = view.cf
    robots = ", ".join(f"{r.name} ({len(r.joints)} joints)" for r in cf.cell.robots)
    lines = [
        f"multirobot view: scene {cf.name}, {view.url}{note}",
        f"robots: {robots}; {len(cf.cell.pair_names)} checked pairs",
        s.text(cf),
        "URDF visual meshes: " + (", ".join(view.urdf) or "none"),
    ]
    lines += [f"problem: {p}" for p in view.problems]
    lines.append(f"update took {s.seconds * 1e3:.2f} ms")
    return "\n".join(lines)


def run_any_cell(cf: CellFile, args, port: int | None = None) -> int:
    """``multirobot view`` for any cell (args as :func:`viewer.app.run_from_args`)."""
    from .ports import serve_or_once

    if getattr(args, "layers", None):
        raise ConfigError("--layers: covering layers are shown for the paper's cell only today")
    view = AnyCellView(cf, host=args.host, port=args.port if port is None else port,
                       pose=getattr(args, "pose", None))  # fmt: skip
    return serve_or_once(view, args, once_summary)
