"""Reading a data set: :func:`read` (a pyarrow table, or a pandas or Dask dataframe) of the files its
manifest lists, and :func:`summary` (counts, force-closure share, quality quantiles per object)."""

from __future__ import annotations

import os
import re
from typing import Any, Literal

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq

from ellipgrasp.dataset.manifest import OBJECTS, read_manifest
from ellipgrasp.dataset.schema import SCHEMA, SCHEMA_VERSION

#: How the manifest names a file: a plain name in objects/ (nothing outside the folder is read).
_LISTED = re.compile(rf"{OBJECTS}/[A-Za-z0-9_-][A-Za-z0-9._~-]*\.parquet")
#: Quantiles of the quality that :func:`summary` reports.
QUANTILES = (0.1, 0.5, 0.9)


def dataset_files(folder: str) -> list[str]:
    """Paths of the Parquet files a data set's manifest lists, in its order; ValueError for a listed
    file that is not a plain name in ``objects/`` or is missing."""
    folder = os.fspath(folder)
    files = []
    for entry in read_manifest(folder)["objects"]:
        for name in entry["files"]:
            if not isinstance(name, str) or not _LISTED.fullmatch(name):
                raise ValueError(f"dataset {folder!r}: its manifest lists {name!r}, not a file in {OBJECTS}/.")
            path = os.path.join(folder, *name.split("/"))
            if not os.path.isfile(path):
                raise ValueError(f"dataset {folder!r}: {name} is listed in the manifest but missing.")
            files.append(path)
    return files


def _checked(path: str) -> None:
    """ValueError unless the Parquet file was written with this schema version."""
    try:
        metadata = pq.read_schema(path).metadata or {}
    except (OSError, pa.ArrowInvalid) as error:
        raise ValueError(f"dataset file {path!r} is not readable Parquet: {error}.") from None
    if metadata.get(b"ellipgrasp_schema") != SCHEMA_VERSION.encode():
        raise ValueError(f"dataset file {path!r} was not written with schema version {SCHEMA_VERSION}.")


def read(folder: str, to: Literal["arrow", "pandas", "dask"] = "arrow", columns: list[str] | None = None) -> Any:
    """The rows of a data set: a ``pyarrow.Table`` (default), a pandas DataFrame (``to="pandas"``)
    or a lazy Dask DataFrame of one partition per file (``to="dask"``); ``columns`` selects columns."""
    files = dataset_files(folder)
    for path in files:
        _checked(path)
    if columns is not None:
        unknown = sorted(set(columns) - set(SCHEMA.names))
        if unknown:
            raise ValueError(f"columns: {unknown[0]!r} is not a column of the data set; expected some of "
                             f"{', '.join(SCHEMA.names)}.")
    if to == "dask":
        import dask.dataframe as dd

        if not files:
            raise ValueError(f"dataset {os.fspath(folder)!r} has no rows (every object failed); nothing to read.")
        return dd.read_parquet(files, columns=columns)
    if to not in ("arrow", "pandas"):
        raise ValueError(f"to must be 'arrow', 'pandas' or 'dask'; got {to!r}.")
    schema = SCHEMA if columns is None else pa.schema([SCHEMA.field(name) for name in columns])
    tables = [pq.read_table(path, columns=columns) for path in files]
    table = pa.concat_tables(tables) if tables else schema.empty_table()
    return table.to_pandas() if to == "pandas" else table


def _stats(force_closure: np.ndarray, quality: np.ndarray) -> dict[str, Any]:
    """Rows, force-closure share and quality quantiles of some rows."""
    out: dict[str, Any] = {"rows": int(len(quality)),
                           "force_closure_share": float(force_closure.mean()) if len(quality) else None}
    for q in QUANTILES:
        out[f"quality_q{round(100 * q)}"] = float(np.quantile(quality, q)) if len(quality) else None
    return out


def summary(folder: str) -> dict[str, Any]:
    """Per object (manifest order) and overall: rows, force-closure share, quality quantiles
    (:data:`QUANTILES`), and the objects that failed with their errors."""
    manifest = read_manifest(folder)
    table = read(folder, columns=["object_id", "force_closure", "quality"])
    ids = np.asarray(table.column("object_id").to_pylist(), dtype=object)
    fc = np.asarray(table.column("force_closure").to_numpy(zero_copy_only=False), dtype=bool)
    quality = np.asarray(table.column("quality").to_numpy(zero_copy_only=False), dtype=float)
    objects = []
    for entry in manifest["objects"]:
        if entry.get("status") != "ok":
            objects.append({"object_id": entry["object_id"], "status": entry.get("status"), "error": entry.get("error")})
            continue
        rows = ids == entry["object_id"]
        objects.append({"object_id": entry["object_id"], "status": "ok", **_stats(fc[rows], quality[rows])})
    return {"folder": os.fspath(folder), "objects": objects, "overall": _stats(fc, quality),
            "failed": sum(o["status"] != "ok" for o in objects), "options": manifest.get("options", {})}


def format_summary(result: dict[str, Any], limit: int = 50) -> str:
    """The summary as text: one line per object (the first ``limit``), then the overall line."""
    from ellipgrasp.studies.tables import text_table

    head = ["object", "rows", "force closure", *(f"quality q{round(100 * q)}" for q in QUANTILES)]

    def row(name: str, stats: dict[str, Any]) -> list:
        share = stats["force_closure_share"]
        return [name, stats["rows"], "-" if share is None else f"{100 * share:.1f} %",
                *("-" if stats[f"quality_q{round(100 * q)}"] is None else f"{stats[f'quality_q{round(100 * q)}']:.4g}"
                  for q in QUANTILES)]

    ok = [o for o in result["objects"] if o["status"] == "ok"]
    rows = [row(o["object_id"], o) for o in ok[:limit]]
    if len(ok) > limit:
        rows.append([f"... {len(ok) - limit} more objects", "", "", *([""] * len(QUANTILES))])
    rows.append([f"all {len(ok)} objects", *row("", result["overall"])[1:]])
    lines = [text_table(head, rows)]
    for o in result["objects"]:
        if o["status"] != "ok":
            lines.append(f"failed: {o['object_id']}: {o['error']}")
    return "\n".join(lines)
