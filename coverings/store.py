"""Covering layers on disk: one ``.npz`` per layer, with schema, units, δ and the hash of the
scene parameters it was computed from. Loading checks all of them and says what is stale
or damaged. Never pickled (``allow_pickle=False``).

A layer is a pair of voxel sets: *inner* voxels contain a point proven reachable (by a
configuration from an inner box of the covering), *boundary* voxels contain only points of
configurations whose feasibility the interval test left undecided (see
:mod:`coverings.workspace`). Frames: ``frame1`` (tripod base frame, moves with φ),
``frame0`` (the cell; φ-swept layers), ``serial`` (the arm's plane frame: x along the
arm's horizontal direction, z up, origin at A').
"""

from __future__ import annotations

import json
import logging
import os
import zipfile
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from kinematics.config import ASSETS
from kinematics.params import Scene

from .voxels import VoxelSet

log = logging.getLogger(__name__)

SCHEMA = "multirobot.layer"
SCHEMA_VERSION = 1
#: Version of the computation (covering, lattice, mapping). Bump it whenever a change of the
#: code changes the voxels a layer would get, so shipped files are recognised as stale: the
#: parameter hash alone cannot see code changes.
ALGORITHM_VERSION = 8
FRAMES = ("frame0", "frame1", "serial")

#: Every layer the tool computes: name -> (frame, scene parameter groups it depends on).
LAYERS: dict[str, tuple[str, tuple[str, ...]]] = {
    "tripod_workspace": ("frame1", ("tripod", "covering")),
    "tripod_area": ("frame1", ("tripod", "covering")),
    "tripod_link_collisions": ("frame1", ("tripod", "covering")),
    "tripod_workspace_swept": ("frame0", ("tripod", "covering")),
    "tripod_area_swept": ("frame0", ("tripod", "covering")),
    "serial_workspace": ("serial", ("serial", "covering")),
    "serial_area": ("serial", ("serial", "covering")),
}

_KEYS = ("xs", "x_ptr", "ys", "y_ptr", "runs")


class CoveringFileError(ValueError):
    """A layer file is missing, damaged, of another schema, or stale for the scene."""


@dataclass(frozen=True)
class Layer:
    """A computed covering layer (voxel sets in metres, in ``frame``)."""

    name: str
    frame: str
    inner: VoxelSet
    boundary: VoxelSet
    meta: dict[str, Any] = field(default_factory=dict)

    @property
    def delta(self) -> float:
        return self.inner.delta

    @property
    def possible(self) -> VoxelSet:
        """inner ∪ boundary: every voxel that may contain a reachable point."""
        return self.inner | self.boundary

    def figures(self) -> dict[str, float]:
        """Voxel counts and volumes [m³] (certain = inner, possible = inner ∪ boundary)."""
        d3 = self.delta**3
        ni, nb = self.inner.count, self.boundary.count
        return {
            "inner_voxels": ni,
            "boundary_voxels": nb,
            "volume_certain_m3": ni * d3,
            "volume_possible_m3": (ni + nb) * d3,
        }


def default_directory(scene: Scene) -> Path:
    """Where a scene's layers live: assets/coverings/<scene name>/."""
    return ASSETS / "coverings" / scene.name


def layer_hash(scene: Scene, name: str) -> str:
    """Hash of the scene parameter groups the layer depends on."""
    return scene.geometry_hash(*LAYERS[name][1])


def save_layer(layer: Layer, path: str | os.PathLike, scene: Scene, **extra: Any) -> None:
    """Write ``layer`` to ``path`` (compressed npz + JSON metadata)."""
    if layer.name not in LAYERS:
        raise ValueError(f"unknown layer {layer.name!r}; known: {sorted(LAYERS)}")
    if layer.inner.delta != layer.boundary.delta:
        raise ValueError("inner and boundary voxel sets must share δ")
    meta = {
        "schema": SCHEMA,
        "schema_version": SCHEMA_VERSION,
        "layer": layer.name,
        "frame": layer.frame,
        "units": "m",
        "delta": layer.delta,
        "scene": scene.name,
        "params_hash": layer_hash(scene, layer.name),
        "algorithm": ALGORITHM_VERSION,
        "counts": [layer.inner.count, layer.boundary.count],
        **layer.meta,
        **extra,
    }
    arrays: dict[str, np.ndarray] = {}
    for part, vox in (("inner", layer.inner), ("boundary", layer.boundary)):
        for k in _KEYS:
            arrays[f"{part}_{k}"] = getattr(vox, k)
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_suffix(path.suffix + ".tmp")
    with open(tmp, "wb") as fh:
        np.savez_compressed(fh, meta=np.array(json.dumps(meta, allow_nan=False)), **arrays)  # type: ignore[arg-type]
    os.replace(tmp, path)  # never leave a half-written file under the real name
    log.info("wrote %s (%d inner, %d boundary voxels)", path, *meta["counts"])


def load_layer(path: str | os.PathLike, scene: Scene | None = None) -> Layer:
    """Read a layer; with ``scene``, also check it was computed from the scene's current
    parameters. Raises :class:`CoveringFileError` saying what is missing/damaged/stale."""
    path = Path(path)
    if not path.exists():
        raise CoveringFileError(f"{path}: missing")
    try:
        with np.load(path, allow_pickle=False) as z:
            data = {k: z[k] for k in z.files}
    except (OSError, ValueError, zipfile.BadZipFile, EOFError) as exc:
        raise CoveringFileError(f"{path}: damaged ({exc})") from exc
    if "meta" not in data:
        raise CoveringFileError(f"{path}: damaged (no metadata)")
    try:
        meta = json.loads(str(data["meta"]))
    except json.JSONDecodeError as exc:
        raise CoveringFileError(f"{path}: damaged metadata ({exc})") from exc
    if meta.get("schema") != SCHEMA:
        raise CoveringFileError(f"{path}: not a layer file (schema {meta.get('schema')!r})")
    if meta.get("schema_version") != SCHEMA_VERSION:
        raise CoveringFileError(
            f"{path}: schema version {meta.get('schema_version')} != {SCHEMA_VERSION}; "
            "recompute it (multirobot covering)"
        )
    name = meta.get("layer")
    if name not in LAYERS or meta.get("frame") not in FRAMES:
        raise CoveringFileError(f"{path}: unknown layer {name!r} / frame {meta.get('frame')!r}")
    if meta.get("units") != "m":
        raise CoveringFileError(f"{path}: units {meta.get('units')!r}, expected 'm'")
    parts = {}
    for part in ("inner", "boundary"):
        try:
            arrs = [data[f"{part}_{k}"] for k in _KEYS]
            parts[part] = VoxelSet.from_arrays(*arrs, meta["delta"], frame=meta["frame"])  # type: ignore[misc]
        except (KeyError, ValueError, TypeError) as exc:
            raise CoveringFileError(f"{path}: damaged {part} voxels ({exc})") from exc
    if [parts["inner"].count, parts["boundary"].count] != meta.get("counts"):
        raise CoveringFileError(f"{path}: damaged (voxel counts disagree with metadata)")
    if meta.get("algorithm") != ALGORITHM_VERSION:
        raise CoveringFileError(
            f"{path}: stale — computed by covering algorithm version {meta.get('algorithm')}, "
            f"this program is version {ALGORITHM_VERSION}; recompute it (multirobot covering)"
        )
    if scene is not None:
        want = layer_hash(scene, name)
        if meta.get("params_hash") != want:
            groups = "/".join(LAYERS[name][1])
            raise CoveringFileError(
                f"{path}: stale — computed from other {groups} parameters (hash "
                f"{meta.get('params_hash')} != {want} of scene {scene.name!r}); recompute it"
            )
    return Layer(name, meta["frame"], parts["inner"], parts["boundary"], meta)


def layer_path(scene: Scene, name: str, directory: str | os.PathLike | None = None) -> Path:
    base = Path(directory) if directory is not None else default_directory(scene)
    return base / f"{name}.npz"


def load_layers(
    scene: Scene, directory: str | os.PathLike | None = None, names=None
) -> tuple[dict[str, Layer], dict[str, str]]:
    """Load every (or the named) layer of a scene. Returns (layers, problems) where
    problems maps a layer name to why it could not be used (missing / damaged / stale)."""
    layers: dict[str, Layer] = {}
    problems: dict[str, str] = {}
    for name in names or LAYERS:
        try:
            layers[name] = load_layer(layer_path(scene, name, directory), scene)
        except CoveringFileError as exc:
            problems[name] = str(exc)
            log.warning("%s", exc)
    return layers, problems
