"""A data set's manifest, ``manifest.json``: what was made with what (options, sources, engine,
versions, the schema), and per object its files, rows, force-closure count and status. JSON only:
nothing in a data set is ever unpickled."""

from __future__ import annotations

import datetime
import json
import os
from importlib import metadata
from typing import Any

from ellipgrasp.dataset.options import DatasetOptions
from ellipgrasp.dataset.schema import COLUMNS, SCHEMA_VERSION
from ellipgrasp.dataset.sources import ObjectSource

MANIFEST = "manifest.json"
OBJECTS = "objects"
#: Largest manifest read (bytes): a million objects' entries.
MAX_MANIFEST_BYTES = 1 << 30


def _version(package: str) -> str | None:
    try:
        return metadata.version(package)
    except metadata.PackageNotFoundError:
        return None


def _object_entry(source: ObjectSource, parts: list[dict[str, Any]]) -> dict[str, Any]:
    """One object's entry from its tasks' summaries (chunk order)."""
    parts = sorted(parts, key=lambda part: part["chunk"])
    failed = [part for part in parts if part["status"] != "ok"]
    entry: dict[str, Any] = {"object_id": source.object_id, "source": source.path,
                             "status": failed[0]["status"] if failed else "ok"}
    if failed:
        entry["error"] = failed[0]["error"]
    ok = [part for part in parts if part["status"] == "ok"]
    entry.update(files=[f"{OBJECTS}/{part['file']}" for part in ok], rows=sum(part["rows"] for part in ok),
                 force_closure=sum(part["force_closure"] for part in ok),
                 mesh_hash=ok[0]["mesh_hash"] if ok else None, units=ok[0]["units"] if ok else None,
                 warnings=sorted({w for part in ok for w in part["warnings"]}),
                 seconds=round(sum(part.get("seconds", 0.0) for part in parts), 4))
    return entry


def build_manifest(objects: list[ObjectSource], summaries: list[dict[str, Any]], options: DatasetOptions,
                   sources: list[str], engine: dict[str, Any], seconds: float) -> dict[str, Any]:
    """The manifest of a finished run (objects in the sources' order, whatever order tasks finished in)."""
    by_object: dict[str, list[dict[str, Any]]] = {}
    for summary in summaries:
        by_object.setdefault(summary["object_id"], []).append(summary)
    entries = [_object_entry(source, by_object.get(source.object_id, [])) for source in objects]
    rows = sum(entry["rows"] for entry in entries)
    return {
        "format": "ellipgrasp dataset", "schema_version": SCHEMA_VERSION,
        "created": datetime.datetime.now(datetime.UTC).isoformat(timespec="seconds"),
        "versions": {name: _version(name) for name in ("ellipgrasp", "numpy", "numba", "pyarrow", "distributed")},
        "sources": [os.fspath(s) for s in sources], "options": options.as_dict(), "engine": engine,
        "seconds": round(seconds, 3),
        "totals": {"objects": len(entries), "ok": sum(e["status"] == "ok" for e in entries),
                   "failed": sum(e["status"] != "ok" for e in entries), "rows": rows,
                   "force_closure": sum(entry["force_closure"] for entry in entries)},
        "columns": [{"name": name, "type": str(kind), "description": text} for name, kind, text in COLUMNS],
        "objects": entries,
    }


def write_manifest(folder: str, manifest: dict[str, Any]) -> None:
    """Write ``manifest.json`` through a temporary name (a stopped run leaves none or a whole one)."""
    path = os.path.join(folder, MANIFEST)
    partial = f"{path}.partial-{os.getpid()}"
    with open(partial, "w", encoding="utf-8") as handle:
        json.dump(manifest, handle, indent=1)
        handle.write("\n")
    os.replace(partial, path)


def read_manifest(folder: str) -> dict[str, Any]:
    """The manifest of a data set folder; ValueError naming the folder when it is missing or not one."""
    path = os.path.join(os.fspath(folder), MANIFEST)
    if not os.path.isfile(path):
        unfinished = os.path.isfile(os.path.join(os.fspath(folder), "run.json"))
        raise ValueError(f"dataset must be a folder made by 'ellipgrasp dataset'; {os.fspath(folder)!r} has no {MANIFEST}"
                         + (" (its run did not finish: rerun the same command to complete it)." if unfinished else "."))
    if os.path.getsize(path) > MAX_MANIFEST_BYTES:
        raise ValueError(f"dataset manifest {path!r} is over {MAX_MANIFEST_BYTES:,} bytes.")
    try:
        with open(path, encoding="utf-8") as handle:
            manifest = json.load(handle)
    except (ValueError, UnicodeDecodeError) as error:
        raise ValueError(f"dataset manifest {path!r} is not JSON: {error}.") from None
    if not isinstance(manifest, dict) or manifest.get("format") != "ellipgrasp dataset":
        raise ValueError(f"dataset manifest {path!r} is not an ellipgrasp data set's manifest.")
    if manifest.get("schema_version") != SCHEMA_VERSION:
        raise ValueError(f"dataset {os.fspath(folder)!r} has schema version {manifest.get('schema_version')!r}; this "
                         f"ellipgrasp reads version {SCHEMA_VERSION}.")
    objects = manifest.get("objects")
    if not isinstance(objects, list) or not all(isinstance(o, dict) and isinstance(o.get("files"), list) for o in objects):
        raise ValueError(f"dataset manifest {path!r} has no valid 'objects' list.")
    return manifest
