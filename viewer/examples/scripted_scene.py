"""Scripted scene: set up the cell from Python, check a pose, export it, then serve it.

Features shown:
- ``CellView`` on the paper's scene (or a scene file given on the command line)
- a named pose of the scene, then single fields changed in SI units (metres, radians)
- the update summary (colliding pairs, minimum clearance, tripod limits)
- layers loaded from a directory, one made visible
- GLB (m) / STL (mm) export of the current pose
- serving the interactive viewer (sliders start at the scripted pose)

Run: ``python viewer/examples/scripted_scene.py [scene.toml] [--once]``
"""

from __future__ import annotations

import argparse
import logging
import math

from viewer.cell_view import CellView


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("scene", nargs="?", default=None)
    ap.add_argument("--port", type=int, default=8080)
    ap.add_argument("--out", default="out", help="export directory (default ./out)")
    ap.add_argument("--once", action="store_true", help="do not serve, just print and exit")
    args = ap.parse_args()
    logging.basicConfig(level=logging.INFO, format="%(levelname)s %(name)s: %(message)s")

    view = CellView(args.scene, port=args.port, out_dir=args.out, background_layers=False)
    view.set_named_pose("Fig. 12b: no intersection")  # Section 8: nothing collides
    summary = view.set_pose(theta1=math.radians(30), theta2=math.radians(35))  # SI units
    print(summary.text())  # noqa: T201
    if "tripod_workspace" in view.layers.layers:
        view.layers.set_visible("tripod_workspace", True)
    print("wrote", view.export_glb(), view.export_stl())  # noqa: T201
    if args.once:
        view.close()
        return
    print("open", view.url)  # noqa: T201
    view.serve()


if __name__ == "__main__":
    main()
