"""``multirobot view``: the CLI edge of the viewer (see :class:`viewer.cell_view.CellView`).

Defaults come from the class and the scene file; ``--once`` builds everything, runs one
interference update, prints a summary and exits (for tests and scripts).
"""

from __future__ import annotations

import logging

from kinematics.params import ConfigError

from .cell_view import CellView

log = logging.getLogger(__name__)


def once_summary(view: CellView, note: str = "") -> str:
    """URL (and ``note`` after it), pose, colliding pairs, clearance, limits, layers
    loaded / missing."""
    s = view.last if view.last is not None else view.update()
    lines = [f"multirobot view: scene {view.scene.name}, {view.url}{note}", s.text()]
    lay = view.layers
    lines.append("layers loaded: " + (", ".join(sorted(lay.layers)) or "none"))
    if lay.problems:
        from .layers_view import problem_kind

        lines.append(
            "layers not shown: "
            + ", ".join(f"{n} ({problem_kind(r)})" for n, r in sorted(lay.problems.items()))
        )
    lines.append(f"update took {s.seconds * 1e3:.2f} ms")
    return "\n".join(lines)


def run_from_args(args, port: int | None = None) -> int:
    """Entry point of ``multirobot view`` (args: scene, host, port, layers, pose, once,
    range_check); ``port``: the one :func:`commands.subcommands.server_port` checked."""
    from kinematics.scene_file import load_cell

    from .ports import serve_or_once

    pose = getattr(args, "pose", None)
    cf = load_cell(args.scene, range_check=getattr(args, "range_check", True))
    if cf.scene is None:  # not the paper's cell: the viewer of any cell
        from .any_cell_app import run_any_cell

        return run_any_cell(cf, args, port)
    try:
        view = CellView(
            cf.scene,
            host=args.host,
            port=args.port if port is None else port,
            pose=pose,
            layers_dir=args.layers,
            background_layers=not args.once,
            range_check=getattr(args, "range_check", True),
        )
    except KeyError as exc:  # unknown --pose name
        raise ConfigError(str(exc.args[0])) from None
    return serve_or_once(view, args, once_summary)
