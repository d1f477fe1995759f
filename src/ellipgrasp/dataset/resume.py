"""Resuming a data set: ``run.json`` (written before any work) records the options and sources; a
rerun with the same ones skips every task whose Parquet file is complete and valid (files are
written under a temporary name and renamed, and each carries its task's summary in its metadata),
so a run stopped at any moment loses at most the tasks in flight and repeats none."""

from __future__ import annotations

import json
import os
from typing import Any

import pyarrow as pa
import pyarrow.parquet as pq

from ellipgrasp.dataset.labelling import TASK_KEY, Task
from ellipgrasp.dataset.manifest import MANIFEST, OBJECTS
from ellipgrasp.dataset.options import DatasetOptions
from ellipgrasp.dataset.schema import SCHEMA_VERSION

RUN = "run.json"


def run_record(options: DatasetOptions, sources: list[str]) -> dict[str, Any]:
    """What decides a data set's rows: the schema version, the options and the sources."""
    return {"format": "ellipgrasp dataset run", "schema_version": SCHEMA_VERSION, "options": options.as_dict(),
            "sources": [os.fspath(source) for source in sources]}


def _read_run(path: str) -> Any:
    try:
        with open(path, encoding="utf-8") as handle:
            return json.load(handle)
    except (OSError, ValueError, UnicodeDecodeError):
        return None


def _differences(old: Any, new: dict[str, Any]) -> str:
    """The first setting in which a stored run record differs from ``new``, for the error message."""
    if not isinstance(old, dict):
        return "its run.json is unreadable"
    for key in ("schema_version", "sources"):
        if old.get(key) != new[key]:
            return f"{key} {old.get(key)!r} (now {new[key]!r})"
    for key, value in new["options"].items():
        if (old.get("options") or {}).get(key) != value:
            return f"option {key} {(old.get('options') or {}).get(key)!r} (now {value!r})"
    return "another record"


def _clear(out: str) -> None:
    """Remove a data set's own files from ``out`` (Parquet and partial files in objects/, the
    manifest and run.json); nothing else."""
    objects = os.path.join(out, OBJECTS)
    for name in os.listdir(objects) if os.path.isdir(objects) else []:
        if name.endswith(".parquet") or ".parquet.partial-" in name:
            os.remove(os.path.join(objects, name))
    for name in (MANIFEST, RUN):
        if os.path.exists(os.path.join(out, name)):
            os.remove(os.path.join(out, name))


def prepare_folder(out: str, record: dict[str, Any], overwrite: bool) -> bool:
    """Make ``out`` ready; True when it resumes a run of the same record. ValueError when it holds a
    data set of other options or sources, or one without its run.json (unless ``overwrite``: then that
    one is removed first)."""
    if os.path.exists(out) and not os.path.isdir(out):
        raise ValueError(f"out must be a folder for the data set; {out!r} is a file.")
    run, objects = os.path.join(out, RUN), os.path.join(out, OBJECTS)
    holds = os.path.exists(run) or os.path.exists(os.path.join(out, MANIFEST)) or (
        os.path.isdir(objects) and any(name.endswith(".parquet") for name in os.listdir(objects)))
    old = _read_run(run) if os.path.exists(run) else None
    resume = holds and old == record and not overwrite
    if holds and not resume:
        if not overwrite and not os.path.exists(run):
            raise ValueError(f"out {out!r} holds a data set without its run.json (a manifest or Parquet files), so "
                             "its settings are unknown and it cannot be resumed; overwrite it (--overwrite).")
        if not overwrite:
            raise ValueError(f"out {out!r} holds a data set made with other settings ({_differences(old, record)}); "
                             "rerun with the same ones to resume it, or overwrite it (--overwrite).")
        _clear(out)
    os.makedirs(objects, exist_ok=True)
    for name in os.listdir(objects):  # files a stopped run was writing
        if ".parquet.partial-" in name:
            os.remove(os.path.join(objects, name))
    if not resume:
        partial = f"{run}.partial-{os.getpid()}"
        with open(partial, "w", encoding="utf-8") as handle:
            json.dump(record, handle, indent=1)
        os.replace(partial, run)
    return resume


def finished_summary(task: Task) -> dict[str, Any] | None:
    """The summary a complete, valid Parquet file of ``task`` carries (same object, chunk, seed and
    schema, as many rows as it says), or None: the task is to be (re)done."""
    try:
        metadata = pq.read_metadata(task.path)
        stored = json.loads((metadata.metadata or {}).get(TASK_KEY, b"null"))
    except (OSError, ValueError, pa.ArrowException):
        return None
    schema = (metadata.metadata or {}).get(b"ellipgrasp_schema")
    if (not isinstance(stored, dict) or schema != SCHEMA_VERSION.encode() or stored.get("status") != "ok"
            or stored.get("object_id") != task.source.object_id or stored.get("chunk") != task.chunk
            or stored.get("object_seed") != task.seed or stored.get("rows") != metadata.num_rows):
        return None
    return {**stored, "resumed": True}
