"""A data set's manifest from its tasks' summaries: per object its files in chunk order, rows,
force-closure count, first failure and seconds; the totals, versions, sources and columns."""

import datetime
from importlib import metadata
from pathlib import Path

import pytest

pytest.importorskip("pyarrow")

import ellipgrasp  # noqa: E402
from ellipgrasp.dataset.manifest import build_manifest  # noqa: E402
from ellipgrasp.dataset.options import DatasetOptions  # noqa: E402
from ellipgrasp.dataset.schema import COLUMNS  # noqa: E402
from ellipgrasp.dataset.sources import ObjectSource  # noqa: E402

OBJECTS = [ObjectSource("a", "/in/a.obj"), ObjectSource("b", "/in/b.obj"), ObjectSource("c", "/in/c.obj")]


def _ok(object_id, chunk, file, rows, closing, hash_, units, warnings, **seconds):
    return {"object_id": object_id, "chunk": chunk, "file": file, "status": "ok", "rows": rows,
            "force_closure": closing, "mesh_hash": hash_, "units": units, "warnings": warnings, **seconds}


#: Summaries in the order tasks finished: b's chunk 0 was resumed (a stored summary has no seconds),
#: c failed.
SUMMARIES = [
    _ok("b", 1, "b.00001.parquet", 3, 1, "hb", "m", ["w2", "w1"], seconds=0.25),
    {"object_id": "c", "chunk": 0, "file": "c.parquet", "status": "failed", "error": "mesh c is empty.",
     "seconds": 0.0625},
    _ok("a", 0, "a.parquet", 2, 2, "ha", "mm", [], seconds=0.123456),
    _ok("b", 0, "b.00000.parquet", 4, 0, "hb", "m", ["w1"], resumed=True),
]


@pytest.fixture(scope="module")
def manifest():
    before = datetime.datetime.now(datetime.UTC).replace(microsecond=0)
    made = build_manifest(OBJECTS, SUMMARIES, DatasetOptions(per_object=7), [Path("/in"), "box"], {"engine": "local"},
                          1.23456)
    after = datetime.datetime.now(datetime.UTC)
    return made, before, after


def test_each_object_entry_sums_its_chunks_in_chunk_order(manifest):
    entries = manifest[0]["objects"]
    assert entries[0] == {"object_id": "a", "source": "/in/a.obj", "status": "ok", "files": ["objects/a.parquet"],
                          "rows": 2, "force_closure": 2, "mesh_hash": "ha", "units": "mm", "warnings": [],
                          "seconds": 0.1235}
    assert entries[1] == {"object_id": "b", "source": "/in/b.obj", "status": "ok",
                          "files": ["objects/b.00000.parquet", "objects/b.00001.parquet"], "rows": 7, "force_closure": 1,
                          "mesh_hash": "hb", "units": "m", "warnings": ["w1", "w2"], "seconds": 0.25}
    assert entries[2] == {"object_id": "c", "source": "/in/c.obj", "status": "failed", "error": "mesh c is empty.",
                          "files": [], "rows": 0, "force_closure": 0, "mesh_hash": None, "units": None, "warnings": [],
                          "seconds": 0.0625}


def test_the_manifest_names_the_run_its_totals_and_columns(manifest):
    made, before, after = manifest
    assert made["format"] == "ellipgrasp dataset" and made["schema_version"] == "1"
    created = datetime.datetime.fromisoformat(made["created"])
    assert created.utcoffset() == datetime.timedelta(0) and before <= created <= after
    assert made["versions"] == {"ellipgrasp": ellipgrasp.__version__, "numpy": metadata.version("numpy"),
                                "numba": metadata.version("numba"), "pyarrow": metadata.version("pyarrow"),
                                "distributed": _installed("distributed")}
    assert made["sources"] == ["/in", "box"] and made["engine"] == {"engine": "local"} and made["seconds"] == 1.235
    assert made["options"] == DatasetOptions(per_object=7).as_dict()
    assert made["totals"] == {"objects": 3, "ok": 2, "failed": 1, "rows": 9, "force_closure": 3}
    assert made["columns"] == [{"name": name, "type": str(kind), "description": text} for name, kind, text in COLUMNS]
    assert [entry["object_id"] for entry in made["objects"]] == ["a", "b", "c"]


def _installed(name):
    try:
        return metadata.version(name)
    except metadata.PackageNotFoundError:
        return None
