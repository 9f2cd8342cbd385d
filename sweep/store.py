"""A sweep's results on disk: a directory holding ``sweep.json`` (the spec, its hash, the
scene file, the program version, the columns) and ``parts/*.parquet`` (one file per
completed task, rows keyed by the point's parameter hash).

Each part is written to a temporary name and renamed, so an interrupted run leaves only
whole parts; a rerun reads the keys present and computes the other points (resumable).
Parts carry the spec hash in their Parquet metadata; reading checks it.

One run at a time: a run holds ``sweep.lock`` (created with ``O_CREAT | O_EXCL``, holding
its pid and host) from before it reads the store to its end (:class:`StoreLock`). A second
run on the same store is refused with a message naming the first; a lock left by a run
that died (its pid gone on this host) is stale and taken over.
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


def _pid_alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:  # exists, owned by someone else
        return True
    return True


class StoreLock:
    """``with StoreLock(store_dir):`` — this process is the only run on the store.

    The lock file ``<store>/sweep.lock`` is created atomically (``O_CREAT | O_EXCL``) with
    JSON ``{"pid", "host", "since_utc"}`` and removed on exit. If it exists, its run is
    asked after: a pid that is gone on this host makes it stale (taken over, with a
    warning); otherwise :class:`StoreError` names the other run (a lock from another host
    cannot be checked: delete it by hand if no run is left)."""

    def __init__(self, path: str | os.PathLike):
        self.path = Path(path)
        self.file = self.path / LOCK_NAME
        self._held = False

    def __enter__(self) -> StoreLock:
        self.path.mkdir(parents=True, exist_ok=True)
        host = socket.gethostname()
        me = {
            "pid": os.getpid(),
            "host": host,
            "since_utc": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()),
        }
        for _ in range(3):
            try:
                fd = os.open(self.file, os.O_CREAT | os.O_EXCL | os.O_WRONLY, 0o644)
            except FileExistsError:
                self._check_other(host)
                continue  # a stale lock was removed: try again
            with os.fdopen(fd, "w", encoding="utf-8") as f:
                json.dump(me, f)
            self._held = True
            return self
        raise StoreError(f"{self.path}: cannot take the lock {self.file} (it keeps reappearing)")

    def _check_other(self, host: str) -> None:
        """Raise StoreError if the lock's run may be alive; remove a stale lock."""
        try:
            text = self.file.read_text(encoding="utf-8")
        except FileNotFoundError:  # released meanwhile
            return
        try:
            other = json.loads(text)
            pid = int(other["pid"])
            other_host = str(other.get("host", ""))
        except (ValueError, KeyError, TypeError):
            other, pid, other_host = {}, -1, host  # unreadable: half written, or damaged
            if time.time() - self.file.stat().st_mtime < 10.0:  # being written right now
                raise StoreError(
                    f"{self.path}: another `multirobot sweep` is starting on this store "
                    f"(lock {self.file}); wait for it to finish"
                ) from None
        if other_host == host and pid > 0 and not _pid_alive(pid):
            pass  # stale: its run is gone
        elif other_host == host and pid < 0:
            pass  # damaged and old: stale
        else:
            where = f"pid {pid}" + (f" on {other_host}" if other_host != host else "")
            raise StoreError(
                f"{self.path}: in use by another `multirobot sweep` ({where}, since "
                f"{other.get('since_utc', '?')}); two runs on one store would compute the "
                f"same points twice. Wait for it, use another --out, or delete {self.file} "
                "if that run is gone"
            )
        try:  # remove it only if it is still the stale one we read
            if self.file.read_text(encoding="utf-8") == text:
                self.file.unlink()
                log.warning("%s: removed the stale lock of pid %s (gone)", self.path, pid)
        except FileNotFoundError:
            pass

    def __exit__(self, *exc) -> None:
        if self._held:
            self._held = False
            try:
                self.file.unlink()
            except FileNotFoundError:  # pragma: no cover - removed by hand
                pass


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
