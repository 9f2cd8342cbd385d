"""Verified ``.npz`` files: arrays plus a JSON ``meta`` string carrying schema, version and a
content hash (SHA-256 over the arrays and the metadata, :func:`content_hash`), written
atomically (:func:`write_verified`) and read back by a strict reader of our own
(:func:`read_verified`: zip CRC-checked, ``.npy`` sizes checked before any allocation, no
pickle). Used by the layer files (:mod:`coverings.store`), saved voxel sets
(:meth:`coverings.voxels.VoxelSet.save`) and placement maps
(:func:`coverings.placement.save_map`).

Every problem is a :class:`CoveringFileError` naming the file and saying which of three
things is wrong: **damaged** (the bytes do not decode), **edited or damaged** (they decode
but the content hash does not match) or **stale** (intact, but written for other
parameters, by another version of the program or in an older format without a hash).
"""

from __future__ import annotations

import hashlib
import io
import json
import math
import os
import zipfile
from pathlib import Path
from typing import Any

import numpy as np

#: Metadata key of the content hash (excluded from what it hashes).
HASH_KEY = "content_sha256"
#: Largest decompressed zip member read [bytes]; a header claiming more is damage.
MAX_MEMBER_BYTES = 1 << 30


class CoveringFileError(ValueError):
    """A layer, voxel-set or placement-map file is missing, damaged (cannot be decoded),
    edited or damaged (its content hash does not match), not such a file, or stale; the
    message names the file and says which."""


def content_hash(meta: dict[str, Any], arrays: dict[str, np.ndarray]) -> str:
    """SHA-256 (hex) of a canonical serialisation of a file's content: the metadata without
    :data:`HASH_KEY` as sorted compact JSON, then each array in name order as its name,
    dtype string, shape and C-order bytes; every piece length-prefixed. (The domain prefix
    says "layer" for every kind of file: the schema name in the metadata tells them apart.)"""
    h = hashlib.sha256(b"multirobot.layer content\0")

    def put(b: bytes) -> None:
        h.update(len(b).to_bytes(8, "little"))
        h.update(b)

    body = {k: v for k, v in meta.items() if k != HASH_KEY}
    put(json.dumps(body, sort_keys=True, separators=(",", ":"), allow_nan=False).encode())
    for name in sorted(arrays):
        a = np.ascontiguousarray(arrays[name])
        put(json.dumps([name, a.dtype.str, list(a.shape)]).encode())
        put(a.tobytes())
    return h.hexdigest()


def write_verified(
    path: str | os.PathLike, meta: dict[str, Any], arrays: dict[str, np.ndarray]
) -> dict[str, Any]:
    """Write ``arrays`` and ``meta`` (JSON-serialisable, no NaN) with its content hash to
    ``path`` (exact name, compressed, via a temporary file so a half-written file never has
    the real name). Returns the metadata as written (with :data:`HASH_KEY`)."""
    arrays = {k: np.ascontiguousarray(a) for k, a in arrays.items()}
    meta = {k: v for k, v in meta.items() if k != HASH_KEY}
    meta = json.loads(json.dumps(meta, allow_nan=False))  # the form load will see
    meta[HASH_KEY] = content_hash(meta, arrays)
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(path.name + ".tmp")
    with open(tmp, "wb") as fh:
        np.savez_compressed(fh, meta=np.array(json.dumps(meta, allow_nan=False)), **arrays)  # type: ignore[arg-type]
    os.replace(tmp, path)
    return meta


class _Undecodable(Exception):
    """Internal: the bytes of a file do not decode (reported as "damaged")."""


def _parse_npy(raw: bytes, member: str) -> np.ndarray:
    """One ``.npy`` member → array, with the data size checked against the header first."""
    fp = io.BytesIO(raw)
    version = np.lib.format.read_magic(fp)
    if version == (1, 0):
        shape, fortran, dtype = np.lib.format.read_array_header_1_0(fp)
    elif version == (2, 0):
        shape, fortran, dtype = np.lib.format.read_array_header_2_0(fp)
    else:
        raise _Undecodable(f"member {member!r}: .npy format version {version}")
    if fortran or dtype.hasobject or any(n < 0 for n in shape):
        raise _Undecodable(f"member {member!r}: header {dtype}, shape {shape}, fortran {fortran}")
    nbytes = math.prod(shape) * dtype.itemsize
    if len(raw) - fp.tell() != nbytes:
        raise _Undecodable(
            f"member {member!r}: {len(raw) - fp.tell()} data bytes, header says {nbytes}"
        )
    flat = np.frombuffer(raw, dtype=dtype, count=math.prod(shape), offset=fp.tell())
    return flat.reshape(shape)


def read_members(
    path: Path, names: tuple[str, ...], remedy: str
) -> tuple[dict[str, np.ndarray], list[str]]:
    """Decode a file's zip: (``meta`` and the ``names`` members present, as arrays; names of
    any other members, not decoded). Member data are CRC-checked by zipfile and sizes checked
    before any allocation. Raises :class:`CoveringFileError` ("damaged", then ``remedy``) if
    the bytes do not decode — never another exception."""
    ours = {f"{m}.npy" for m in ("meta", *names)}
    try:
        with zipfile.ZipFile(path) as zf:
            infos = zf.infolist()
            listed = [i.filename for i in infos]
            if len(set(listed)) != len(listed):
                raise _Undecodable("duplicate zip members")
            out: dict[str, np.ndarray] = {}
            for info in infos:
                if info.filename not in ours:
                    continue
                if info.file_size > MAX_MEMBER_BYTES:
                    raise _Undecodable(f"member {info.filename!r}: {info.file_size} bytes")
                out[info.filename[:-4]] = _parse_npy(zf.read(info), info.filename)
    except Exception as exc:  # any failure to decode the bytes (zlib, zip, CRC, npy) is damage
        kind = type(exc)
        name = (
            kind.__name__ if kind.__module__ == "builtins" else f"{kind.__module__}.{kind.__name__}"
        )
        why = str(exc) if isinstance(exc, _Undecodable) else f"{name}: {exc}"
        raise CoveringFileError(f"{path}: damaged — cannot be decoded ({why}); {remedy}") from exc
    return out, sorted(set(listed) - ours)


def _reject_constant(name: str) -> Any:
    raise ValueError(f"non-finite number {name} in metadata")


def read_verified(
    path: str | os.PathLike,
    *,
    schema: str,
    version: int,
    names: tuple[str, ...],
    what: str,
    remedy: str,
) -> tuple[dict[str, Any], dict[str, np.ndarray]]:
    """Read a file written by :func:`write_verified`: (metadata, the ``names`` arrays), with
    the content hash, the members, ``schema`` and format ``version`` checked. ``what`` names
    the kind of file in messages ("layer file"), ``remedy`` says how to get a good one.
    Raises :class:`CoveringFileError` saying missing, damaged, edited or damaged, not a
    ``what``, or stale (older format)."""
    path = Path(path)
    if not path.exists():
        raise CoveringFileError(f"{path}: missing")
    data, others = read_members(path, names, remedy)
    if "meta" not in data:
        raise CoveringFileError(f"{path}: damaged — no metadata; {remedy}")
    if data["meta"].shape != () or data["meta"].dtype.kind != "U":
        raise CoveringFileError(
            f"{path}: damaged — metadata is {data['meta'].dtype} {data['meta'].shape}"
        )
    try:
        meta = json.loads(str(data["meta"][()]), parse_constant=_reject_constant)
    except (ValueError, RecursionError) as exc:
        raise CoveringFileError(f"{path}: damaged metadata ({exc}); {remedy}") from exc
    if not isinstance(meta, dict):
        raise CoveringFileError(f"{path}: damaged metadata (not a JSON object)")
    stored = meta.get(HASH_KEY)
    if stored is None:
        if meta.get("schema") != schema:
            raise CoveringFileError(
                f"{path}: not a {what} (schema {meta.get('schema')!r}, no content hash) — "
                f"another program's file, or edited or damaged"
            )
        if isinstance(meta.get("schema_version"), int) and meta["schema_version"] < version:
            raise CoveringFileError(
                f"{path}: stale — {what} format version {meta['schema_version']} (without "
                f"content hash), this program reads version {version}; {remedy}"
            )
        raise CoveringFileError(
            f"{path}: edited or damaged — no content hash in the metadata; {remedy}"
        )
    missing = [f"{k}.npy" for k in names if k not in data]
    if missing:
        raise CoveringFileError(f"{path}: damaged — zip members missing: {missing}; {remedy}")
    if others:
        raise CoveringFileError(
            f"{path}: edited or damaged — unexpected zip members {others}; {remedy}"
        )
    arrays = {k: data[k] for k in names}
    got = content_hash(meta, arrays)
    if stored != got:
        raise CoveringFileError(
            f"{path}: edited or damaged — content hash {got[:12]}… does not match the "
            f"{str(stored)[:12]}… recorded in the file; {remedy}"
        )
    if meta.get("schema") != schema:
        raise CoveringFileError(
            f"{path}: not a {what} (schema {meta.get('schema')!r}) — damaged or another "
            "program's file"
        )
    if meta.get("schema_version") != version:
        raise CoveringFileError(
            f"{path}: stale — {what} format version {meta.get('schema_version')}, this "
            f"program reads version {version}; {remedy}"
        )
    return meta, arrays
