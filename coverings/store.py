"""Covering layers on disk: one ``.npz`` per layer, with schema, units, δ, the hash of the
scene parameters it was computed from and a content hash (SHA-256 over the arrays and the
metadata, :func:`content_hash`). Loading checks all of them and raises
:class:`CoveringFileError` naming the file and saying which of three things is wrong:

* **damaged** — the bytes cannot be decoded (truncated, flipped bytes in the compressed data,
  zip members missing, a malformed array header or metadata);
* **edited or damaged** — the file decodes but its content hash does not match (a hand-edited
  field, shifted runs, an array or member replaced or added);
* **stale** — the file is intact but was computed for other scene parameters, by another
  version of the covering algorithm, or in an older file format (no content hash).

The hash, the atomic writer and the strict reader are :mod:`coverings.npz_file`'s (zip and
``.npy`` members decoded by our own code: CRC-checked, sizes checked before any allocation, no
pickle), so no corruption reaches the caller as another exception.

A layer is a pair of voxel sets: *inner* voxels contain a point proven reachable (by a
configuration from an inner box of the covering), *boundary* voxels contain only points of
configurations whose feasibility the interval test left undecided (see
:mod:`coverings.workspace`). Frames: ``frame1`` (tripod base frame, moves with φ),
``frame0`` (the cell; φ-swept layers), ``serial`` (the arm's plane frame: x along the
arm's horizontal direction, z up, origin at A').
"""

from __future__ import annotations

import logging
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from kinematics.config import ASSETS
from kinematics.params import Scene

from .npz_file import HASH_KEY as HASH_KEY  # re-exported: the layer API names them
from .npz_file import CoveringFileError as CoveringFileError
from .npz_file import content_hash as content_hash
from .npz_file import read_verified, write_verified
from .voxels import VoxelSet

log = logging.getLogger(__name__)

SCHEMA = "multirobot.layer"
#: Version of the file format. 2: metadata carry ``content_sha256`` (version 1 had none).
SCHEMA_VERSION = 2
#: Version of the computation (covering, lattice, mapping). Bump it whenever a change of the
#: code changes the voxels a layer would get, so shipped files are recognised as stale: the
#: parameter hash alone cannot see code changes.
ALGORITHM_VERSION = 9

#: Every layer the tool computes: name -> (frame, scene parameter groups it depends on).
#: Every tripod layer depends on the turntable: the link check at the lattice nodes includes
#: the link–plate pairs (``CellModel.from_scene(scene, pairs="tripod")``), so a node whose
#: platform edge or tool axis touches the plate leaves the certain workspace and area for
#: ``tripod_link_collisions`` (at the paper's parameters every colliding node is a plate
#: contact), and the certified possible area leaves out the cells proven to put a platform
#: joint on the plate (:func:`coverings.workspace.certified_tripod_area`); the swept layers
#: move those sets. The serial layers never read the turntable (the arm's plane coverings).
LAYERS: dict[str, tuple[str, tuple[str, ...]]] = {
    "tripod_workspace": ("frame1", ("tripod", "turntable", "covering")),
    "tripod_area": ("frame1", ("tripod", "turntable", "covering")),
    "tripod_link_collisions": ("frame1", ("tripod", "turntable", "covering")),
    "tripod_workspace_swept": ("frame0", ("tripod", "turntable", "covering")),
    "tripod_area_swept": ("frame0", ("tripod", "turntable", "covering")),
    "serial_workspace": ("serial", ("serial", "covering")),
    "serial_area": ("serial", ("serial", "covering")),
}

_KEYS = ("xs", "x_ptr", "ys", "y_ptr", "runs")
#: The arrays of a layer file besides ``meta``: ``inner_xs``, ..., ``boundary_runs`` (int64).
_ARRAYS = tuple(f"{part}_{k}" for part in ("inner", "boundary") for k in _KEYS)
_REGENERATE = "regenerate it with `multirobot covering`"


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
    if layer.frame != LAYERS[layer.name][0]:
        raise ValueError(f"layer {layer.name!r} is in {LAYERS[layer.name][0]}, not {layer.frame}")
    meta = {
        **layer.meta,  # first: a loaded layer's old schema/hash/counts never survive a save
        **extra,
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
    }
    arrays: dict[str, np.ndarray] = {}
    for part, vox in (("inner", layer.inner), ("boundary", layer.boundary)):
        for k in _KEYS:
            arrays[f"{part}_{k}"] = np.ascontiguousarray(getattr(vox, k), dtype="<i8")
    meta = write_verified(path, meta, arrays)
    log.info("wrote %s (%d inner, %d boundary voxels)", path, *meta["counts"])


def load_layer(
    path: str | os.PathLike, scene: Scene | None = None, *, name: str | None = None
) -> Layer:
    """Read a layer; with ``scene``, also check it was computed from the scene's current
    parameters; with ``name``, that it holds that layer. Raises :class:`CoveringFileError`
    naming the file and saying it is missing, damaged, edited or damaged, or stale."""
    path = Path(path)
    meta, arrays = read_verified(
        path,
        schema=SCHEMA,
        version=SCHEMA_VERSION,
        names=_ARRAYS,
        what="layer file",
        remedy=_REGENERATE,
    )
    for k, a in arrays.items():
        if a.dtype != np.dtype("<i8"):
            raise CoveringFileError(f"{path}: damaged — array {k!r} has dtype {a.dtype}, not <i8")
    got_name = meta.get("layer")
    if (
        not isinstance(got_name, str)
        or got_name not in LAYERS
        or meta.get("frame") != LAYERS[got_name][0]
    ):
        raise CoveringFileError(
            f"{path}: damaged — unknown layer {got_name!r} / frame {meta.get('frame')!r}"
        )
    if name is not None and got_name != name:
        raise CoveringFileError(
            f"{path}: edited — holds layer {got_name!r}, expected {name!r}; {_REGENERATE}"
        )
    if meta.get("units") != "m":
        raise CoveringFileError(f"{path}: damaged — units {meta.get('units')!r}, expected 'm'")
    parts = {}
    for part in ("inner", "boundary"):
        try:
            xs, x_ptr, ys, y_ptr, runs = (arrays[f"{part}_{k}"] for k in _KEYS)
            parts[part] = VoxelSet.from_arrays(
                xs, x_ptr, ys, y_ptr, runs, meta["delta"], frame=meta["frame"]
            )
        except (KeyError, ValueError, TypeError, OverflowError) as exc:
            raise CoveringFileError(f"{path}: damaged {part} voxels ({exc})") from exc
    if [parts["inner"].count, parts["boundary"].count] != meta.get("counts"):
        raise CoveringFileError(f"{path}: damaged (voxel counts disagree with metadata)")
    if meta.get("algorithm") != ALGORITHM_VERSION:
        raise CoveringFileError(
            f"{path}: stale — computed by covering algorithm version {meta.get('algorithm')}, "
            f"this program is version {ALGORITHM_VERSION}; {_REGENERATE}"
        )
    if scene is not None:
        want = layer_hash(scene, got_name)
        if meta.get("params_hash") != want:
            groups = "/".join(LAYERS[got_name][1])
            raise CoveringFileError(
                f"{path}: stale — computed from other {groups} parameters (hash "
                f"{meta.get('params_hash')} != {want} of scene {scene.name!r}); {_REGENERATE}"
            )
        if meta.get("phi_sweep", "interval") != "interval":
            # a sampled sweep has the scene's hash but is no outer set: proofs, the viewer and
            # sweeps must not take it for the certified layer
            raise CoveringFileError(
                f"{path}: not the certified layer — its φ sweep is {meta.get('phi_sweep')!r} "
                "(written by `multirobot covering --phi-step-deg` for comparison; the possible "
                f"set can miss points between the sampled tilts); {_REGENERATE}"
            )
    return Layer(got_name, meta["frame"], parts["inner"], parts["boundary"], meta)


def layer_path(scene: Scene, name: str, directory: str | os.PathLike | None = None) -> Path:
    base = Path(directory) if directory is not None else default_directory(scene)
    return base / f"{name}.npz"


def load_layers(
    scene: Scene, directory: str | os.PathLike | None = None, names=None
) -> tuple[dict[str, Layer], dict[str, str]]:
    """Load every (or the named) layer of a scene. Returns (layers, problems) where
    problems maps a layer name to why it could not be used (missing / damaged / edited or
    damaged / stale, see :func:`load_layer`)."""
    layers: dict[str, Layer] = {}
    problems: dict[str, str] = {}
    for name in names or LAYERS:
        try:
            layers[name] = load_layer(layer_path(scene, name, directory), scene, name=name)
        except CoveringFileError as exc:
            problems[name] = str(exc)
            log.warning("%s", exc)
    return layers, problems
