"""A data set's manifest from its tasks' summaries: per object its files in chunk order, rows,
force-closure count, first failure and seconds; the totals, versions, sources and columns; and
reading one back, with the messages for a folder or file that is not a data set's."""

import datetime
import os
from importlib import metadata
from pathlib import Path

import pytest

pytest.importorskip("pyarrow")

import ellipgrasp  # noqa: E402
import ellipgrasp.dataset.manifest as manifest_module  # noqa: E402
from ellipgrasp.dataset.manifest import build_manifest, read_manifest  # noqa: E402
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
                                "distributed": manifest_module._version("distributed")}
    assert made["sources"] == ["/in", "box"] and made["engine"] == {"engine": "local"} and made["seconds"] == 1.235
    assert made["options"] == DatasetOptions(per_object=7).as_dict()
    assert made["totals"] == {"objects": 3, "ok": 2, "failed": 1, "rows": 9, "force_closure": 3}
    assert made["columns"] == [{"name": name, "type": str(kind), "description": text} for name, kind, text in COLUMNS]
    assert [entry["object_id"] for entry in made["objects"]] == ["a", "b", "c"]


def _folder(tmp_path, manifest=None, run=False):
    """A folder with ``manifest.json`` holding ``manifest`` (text) and maybe a run.json."""
    folder = tmp_path / "set"
    folder.mkdir()
    if manifest is not None:
        (folder / "manifest.json").write_text(manifest, encoding="utf-8")
    if run:
        (folder / "run.json").write_text("{}")
    return str(folder)


@pytest.mark.parametrize("run, tail", [(False, "."), (True, " (its run did not finish: rerun the same command to "
                                                           "complete it).")])
def test_a_folder_without_a_manifest_says_whether_its_run_was_stopped(tmp_path, monkeypatch, run, tail):
    monkeypatch.chdir(tmp_path)  # a run.json here must not count
    folder = _folder(tmp_path, run=run)
    with pytest.raises(ValueError) as raised:
        read_manifest(folder)
    assert str(raised.value) == f"dataset must be a folder made by 'ellipgrasp dataset'; {folder!r} has no manifest.json{tail}"


GOOD = '{"format": "ellipgrasp dataset", "schema_version": "1", "objects": [{"object_id": "a", "files": []}]}'


@pytest.mark.parametrize("text, message", [
    ("[1, 2]", "dataset manifest {path!r} is not an ellipgrasp data set's manifest."),
    ('{"format": "other"}', "dataset manifest {path!r} is not an ellipgrasp data set's manifest."),
    ('{"format": "ellipgrasp dataset", "schema_version": "0"}',
     "dataset {folder!r} has schema version '0'; this ellipgrasp reads version 1."),
    ('{"format": "ellipgrasp dataset", "schema_version": "1"}', "dataset manifest {path!r} has no valid 'objects' list."),
    ('{"format": "ellipgrasp dataset", "schema_version": "1", "objects": [{"files": "a.parquet"}]}',
     "dataset manifest {path!r} has no valid 'objects' list."),
    ('{"format": "ellipgrasp dataset", "schema_version": "1", "objects": [["a.parquet"]]}',
     "dataset manifest {path!r} has no valid 'objects' list."),
], ids=["list", "format", "schema", "no-objects", "files-not-a-list", "entry-not-a-dict"])
def test_a_manifest_that_is_not_a_data_sets_is_named(tmp_path, text, message):
    folder = _folder(tmp_path, text)
    with pytest.raises(ValueError) as raised:
        read_manifest(folder)
    assert str(raised.value) == message.format(path=os.path.join(folder, "manifest.json"), folder=folder)


def test_a_manifest_is_read_up_to_its_size_cap_and_must_be_json(tmp_path, monkeypatch):
    folder = _folder(tmp_path, GOOD)
    path = os.path.join(folder, "manifest.json")
    monkeypatch.setattr(manifest_module, "MAX_MANIFEST_BYTES", len(GOOD))
    assert read_manifest(folder)["objects"] == [{"object_id": "a", "files": []}]
    monkeypatch.setattr(manifest_module, "MAX_MANIFEST_BYTES", len(GOOD) - 1)
    with pytest.raises(ValueError) as raised:
        read_manifest(folder)
    assert str(raised.value) == f"dataset manifest {path!r} is over {len(GOOD) - 1:,} bytes."
    with open(path, "w", encoding="utf-8") as handle:
        handle.write("{not json")
    with pytest.raises(ValueError) as raised:
        read_manifest(folder)
    assert str(raised.value).startswith(f"dataset manifest {path!r} is not JSON: ")
