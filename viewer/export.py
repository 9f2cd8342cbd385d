"""Files of the current view: GLB (metres), STL (millimetres), PNG screenshots.

The meshes are the viewer's own manifold3d solids placed where the viewer shows them, so a
file shows exactly what the browser shows (current colours included in the GLB; STL has no
colours and no units — CAD tools assume millimetres, hence mm).
"""

from __future__ import annotations

import io
import logging
from pathlib import Path

import numpy as np
import trimesh

from .meshes import to_trimesh

log = logging.getLogger(__name__)


def cell_scene(placed) -> trimesh.Scene:
    """trimesh Scene [m] from (name, solid, 4x4 world transform, rgb) tuples; a solid is a
    manifold3d solid or a trimesh (a layer's voxel surface)."""
    scene = trimesh.Scene()
    for name, solid, matrix, color in placed:
        if isinstance(solid, trimesh.Trimesh):  # a layer's voxel surface (metres)
            mesh = solid.copy()
            mesh.apply_transform(matrix)
            rgba = np.tile(np.array([*color[:3], 255], dtype=np.uint8), (len(mesh.faces), 1))
            mesh.visual = trimesh.visual.ColorVisuals(mesh, face_colors=rgba)
        else:
            mesh = to_trimesh(solid, matrix, color)
        scene.add_geometry(mesh, geom_name=name.replace("/", "_"))
    scene.units = "m"
    return scene


def glb_bytes(scene: trimesh.Scene) -> bytes:
    return scene.export(file_type="glb")


def stl_mm_bytes(scene: trimesh.Scene) -> bytes:
    """All geometry as one binary STL in millimetres."""
    mesh = trimesh.util.concatenate(list(scene.dump()))
    mesh.apply_scale(1000.0)
    return trimesh.exchange.stl.export_stl(mesh)


def png_bytes(image: np.ndarray) -> bytes:
    import imageio.v3 as iio

    with io.BytesIO() as buf:
        iio.imwrite(buf, np.asarray(image, dtype=np.uint8), extension=".png")
        return buf.getvalue()


def _write(data: bytes, path: str | Path, what: str) -> Path:
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_bytes(data)
    log.info("wrote %s %s (%d bytes)", what, path.resolve(), len(data))
    return path


def write_glb(scene: trimesh.Scene, path: str | Path) -> Path:
    return _write(glb_bytes(scene), path, "GLB [m]")


def write_stl_mm(scene: trimesh.Scene, path: str | Path) -> Path:
    return _write(stl_mm_bytes(scene), path, "STL [mm]")


def write_png(image: np.ndarray, path: str | Path) -> Path:
    return _write(png_bytes(image), path, "screenshot")
