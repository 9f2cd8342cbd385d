"""Registrars of the subcommands other than ``check``: each adds its parser and imports the
code it runs only when it runs (so ``multirobot check`` does not import viser)."""

from __future__ import annotations

import argparse


def _view(sub: argparse._SubParsersAction) -> None:
    from .cli import add_scene_argument

    p = sub.add_parser("view", help="interactive 3-D viewer in the browser (viser)")
    add_scene_argument(p)
    p.add_argument("--host", default="127.0.0.1", help="bind address (default 127.0.0.1)")
    p.add_argument("--port", type=int, default=8080, help="port (default 8080; 0 = any free)")
    p.add_argument("--layers", default=None, help="directory of covering layers")
    p.add_argument("--pose", default=None, help="start at a named pose of the scene file")
    p.add_argument(
        "--once",
        action="store_true",
        help="build the scene, run one interference update, print a summary and exit",
    )

    def run(args):
        from .app import run_from_args

        return run_from_args(args)

    p.set_defaults(func=run)


REGISTRARS = [_view]
