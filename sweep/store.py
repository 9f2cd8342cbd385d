"""A sweep's results on disk: a directory holding ``sweep.json`` (the spec, its hash, the
scene file, the program version, the columns) and ``parts/*.parquet`` (one file per
completed task, rows keyed by the point's parameter hash).

Each part is written to a temporary name and renamed, so an interrupted run leaves only
whole parts; a rerun reads the keys present and computes the other points (resumable).
Parts carry the spec hash in their Parquet metadata; reading checks it.

One run at a time: a run holds an exclusive ``flock`` on ``sweep.lock`` from before it
reads the store to its end (:class:`StoreLock`); the operating system releases it when the
run ends, however it ends, so a lock is never stale. A second run on the same store is
refused with a message naming the first (its pid and host, written into the file).
"""

from __future__ import annotations

import json
import logging
import os
import socket
import time
from pathlib import Path
from typing import Any

import pyarrow as pa
import pyarrow.parquet as pq

from . import SCHEMA_VERSION, program_version
from .spec import SpecError, SweepSpec
from .tasks import result_columns

log = logging.getLogger(__name__)

SCHEMA = "multirobot.sweep"
_TYPES = {"str": pa.string(), "int": pa.int64(), "float": pa.float64(), "bool": pa.bool_()}


class StoreError(SpecError):
    """The store belongs to another spec or program version, or is damaged."""


LOCK_NAME = "sweep.lock"


class StoreLock:
    """``with StoreLock(store_dir):`` — this process is the only run on the store.

    An exclusive, non-blocking ``fcntl.flock`` on ``<store>/sweep.lock`` (created if
    missing, never deleted: removing it would let a run lock a file that another run
    has just replaced). The holder writes JSON ``{"pid", "host", "since_utc"}`` into it
    for the message another run gives, and empties it on exit. The kernel drops the lock
    when the holder's process dies (killed, crashed): the next run takes it, with a warning
    naming the run whose record it finds. A second ``StoreLock`` in the same process is
    refused too (flock locks belong to the open file, not the process)."""

    def __init__(self, path: str | os.PathLike):
        self.path = Path(path)
        self.file = self.path / LOCK_NAME
        self._fd: int | None = None

    def __enter__(self) -> StoreLock:
        import fcntl

        self.path.mkdir(parents=True, exist_ok=True)
        fd = os.open(self.file, os.O_RDWR | os.O_CREAT, 0o644)
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            os.close(fd)
            other = _read_record(self.file)
            host = socket.gethostname()
            where = f"pid {other.get('pid', '?')}"
            if other.get("host", host) != host:
                where += f" on {other['host']}"
            raise StoreError(
                f"{self.path}: in use by another `multirobot sweep` ({where}, since "
                f"{other.get('since_utc', '?')}); two runs on one store would compute the "
                "same points twice. Wait for it or use another --out"
            ) from None
        except BaseException:
            os.close(fd)
            raise
        left = _read_record(self.file)
        if left:
            log.warning(
                "%s: took over the stale lock of pid %s on %s (since %s): that run ended "
                "without finishing",
                self.path, left.get("pid", "?"), left.get("host", "?"), left.get("since_utc", "?"),
            )  # fmt: skip
        me = {
            "pid": os.getpid(),
            "host": socket.gethostname(),
            "since_utc": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()),
        }
        os.ftruncate(fd, 0)
        os.pwrite(fd, json.dumps(me).encode(), 0)
        self._fd = fd
        return self

    def __exit__(self, *exc) -> None:
        if self._fd is not None:
            fd, self._fd = self._fd, None
            try:
                os.ftruncate(fd, 0)  # released normally: nothing stale left
            finally:
                os.close(fd)  # drops the flock


def _read_record(file: Path) -> dict:
    """The holder's record in a lock file ({} if empty or unreadable)."""
    try:
        text = file.read_text(encoding="utf-8")
        out = json.loads(text) if text.strip() else {}
    except (OSError, ValueError):
        return {}
    return out if isinstance(out, dict) else {}


def arrow_schema(spec: SweepSpec) -> pa.Schema:
    fields = [pa.field(n, _TYPES[t]) for n, t in result_columns(spec)]
    return pa.schema(fields, metadata={"spec_hash": spec.hash, "schema": SCHEMA})


class ResultStore:
    """Results of one spec in directory ``path`` (created on first use)."""

    def __init__(self, path: str | os.PathLike, spec: SweepSpec, *, spec_text: str = ""):
        self.path = Path(path)
        self.spec = spec
        self.schema = arrow_schema(spec)
        self.parts = self.path / "parts"
        meta_path = self.path / "sweep.json"
        if meta_path.exists():
            meta = read_meta(self.path)
            if meta.get("spec_hash") != spec.hash:
                raise StoreError(
                    f"{self.path}: holds results of another sweep (spec hash "
                    f"{meta.get('spec_hash')} != {spec.hash} of {spec.source}); give another "
                    "store directory or delete this one"
                )
            if meta.get("program_version") != program_version():
                raise StoreError(
                    f"{self.path}: written by {meta.get('program_version')!r}, this is "
                    f"{program_version()!r}; its results may differ: use another store"
                )
        else:
            self.path.mkdir(parents=True, exist_ok=True)
            meta = {
                "schema": SCHEMA,
                "schema_version": SCHEMA_VERSION,
                "name": spec.name,
                "spec_hash": spec.hash,
                "spec": spec.to_json(),
                "spec_file": spec.source,
                "spec_text": spec_text,
                "scene_file": spec.scene_source,
                "scene_text": spec.scene_text,
                "program_version": program_version(),
                "columns": [list(c) for c in result_columns(spec)],
                "created_utc": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()),
            }
            tmp = meta_path.with_suffix(".json.tmp")
            tmp.write_text(json.dumps(meta, indent=1, ensure_ascii=False), encoding="utf-8")
            os.replace(tmp, meta_path)
        self.parts.mkdir(parents=True, exist_ok=True)
        self.meta = meta

    def _files(self) -> list[Path]:
        return sorted(self.parts.glob("part-*.parquet")) if self.parts.exists() else []

    def done_keys(self) -> set[str]:
        keys: set[str] = set()
        for f in self._files():
            keys.update(pq.read_table(f, columns=["key"]).column("key").to_pylist())
        return keys

    def write(self, rows: list[dict[str, Any]]) -> Path:
        """Append one part (atomically)."""
        cols = {f.name: [r.get(f.name) for r in rows] for f in self.schema}
        table = pa.Table.from_pydict(cols, schema=self.schema)
        first = min(r["index"] for r in rows)
        name = f"part-{first:09d}-{rows[0]['key'][:8]}-{len(rows)}.parquet"
        path = self.parts / name
        tmp = self.parts / (name + ".tmp")
        pq.write_table(table, tmp)
        os.replace(tmp, path)
        return path

    def read(self) -> pa.Table:
        """Every result row, one per key, sorted by design index."""
        return read_table(self.path, self.schema)


def read_meta(path: str | os.PathLike) -> dict:
    p = Path(path) / "sweep.json"
    try:
        meta = json.loads(p.read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise StoreError(f"{path}: not a sweep store (no sweep.json)") from None
    except (OSError, json.JSONDecodeError) as exc:
        raise StoreError(f"{p}: damaged ({exc})") from exc
    if meta.get("schema") != SCHEMA or meta.get("schema_version") != SCHEMA_VERSION:
        raise StoreError(f"{p}: not a sweep store of schema version {SCHEMA_VERSION}")
    return meta


def read_table(path: str | os.PathLike, schema: pa.Schema | None = None) -> pa.Table:
    """The results of a store (any spec): one row per key, sorted by design index."""
    meta = read_meta(path)
    if schema is None:
        schema = pa.schema([pa.field(n, _TYPES[t]) for n, t in meta["columns"]])
    files = sorted((Path(path) / "parts").glob("part-*.parquet"))
    tables = []
    for f in files:
        t = pq.read_table(f)
        got = (t.schema.metadata or {}).get(b"spec_hash", b"").decode()
        if got != meta["spec_hash"]:
            raise StoreError(f"{f}: written for spec {got}, the store is {meta['spec_hash']}")
        tables.append(t.select(schema.names).cast(schema))
    if not tables:
        return schema.empty_table()
    table = pa.concat_tables(tables)
    # one row per key (a part written twice after a resubmission holds equal rows)
    keys = table.column("key").to_pylist()
    first: dict[str, int] = {}
    for i, k in enumerate(keys):
        first.setdefault(k, i)
    table = table.take(sorted(first.values()))
    return table.sort_by("index")
