"""A data set's tasks: how an object's grasps split into chunks, and when a task's file on disk
counts as done (so that a resumed run keeps it) or is redone."""

import json
import os
from dataclasses import replace

import pytest

pq = pytest.importorskip("pyarrow.parquet")

from ellipgrasp.dataset.engine import make_tasks  # noqa: E402
from ellipgrasp.dataset.labelling import TASK_KEY, Task, run_task  # noqa: E402
from ellipgrasp.dataset.options import DatasetOptions  # noqa: E402
from ellipgrasp.dataset.resume import finished_summary  # noqa: E402
from ellipgrasp.dataset.sources import ObjectSource, object_seed  # noqa: E402

BOX = ObjectSource("shelf/box", "box")


def _layout(tasks):
    return [(t.chunk, t.first, t.count, t.seed, os.path.basename(t.path)) for t in tasks]


def test_sampled_grasps_split_into_chunks_of_their_own_seeds():
    """130 grasps in chunks of 64: rows 0-63, 64-127 and 128-129, chunk k drawing with the seed of
    (run seed, id, k), in files numbered by chunk."""
    tasks = make_tasks([BOX], DatasetOptions(per_object=130, chunk=64, seed=5), "/out")
    assert _layout(tasks) == [(k, 64 * k, count, object_seed(5, "shelf/box", k), f"shelf__box.{k:05d}.parquet")
                              for k, count in enumerate((64, 64, 2))]
    assert len({t.seed for t in tasks}) == 3 and {t.path for t in tasks} == {
        os.path.join("/out", "objects", f"shelf__box.{k:05d}.parquet") for k in range(3)}


@pytest.mark.parametrize("settings", [dict(per_object=64, chunk=64), dict(per_object=100, chunk=64, plan=True)])
def test_an_object_within_one_chunk_or_planned_is_one_task(settings):
    """Grasps that fit one chunk, and a planner's top list of any length, are one task of all the
    object's rows in a file named by the id alone."""
    tasks = make_tasks([BOX], DatasetOptions(seed=5, **settings), "/out")
    assert _layout(tasks) == [(0, 0, settings["per_object"], object_seed(5, "shelf/box", 0), "shelf__box.parquet")]
    assert tasks[0].seed == object_seed(5, "shelf/box")  # an object's seed is its chunk 0's


@pytest.fixture(scope="module")
def done_task(tmp_path_factory):
    """A finished task of 4 box grasps (its file written by run_task) and its summary."""
    folder = tmp_path_factory.mktemp("done")
    task = Task(BOX, 0, 0, 4, 9, str(folder / "shelf__box.parquet"), DatasetOptions(per_object=4, fingers=3))
    summary = run_task(task)
    assert summary["status"] == "ok"
    return task, summary


def test_a_complete_file_of_the_same_task_is_kept(done_task):
    """The file's stored summary (what run_task returned, less its seconds), marked resumed."""
    task, summary = done_task
    expected = {key: value for key, value in summary.items() if key != "seconds"}
    assert finished_summary(task) == {**expected, "resumed": True}


@pytest.mark.parametrize("change", [dict(chunk=1), dict(seed=10), dict(source=ObjectSource("shelf/can", "box"))])
def test_a_file_of_another_chunk_seed_or_object_is_redone(done_task, change):
    assert finished_summary(replace(done_task[0], **change)) is None


def _rewritten(done_task, tmp_path, metadata):
    """The done task pointed at a copy of its file whose metadata is ``metadata(old)``."""
    task, _ = done_task
    table = pq.read_table(task.path)
    path = str(tmp_path / "copy.parquet")
    pq.write_table(table.replace_schema_metadata(metadata(dict(table.schema.metadata))), path)
    return replace(task, path=path)


def _stored(change):
    """Metadata with the stored summary changed by ``change`` (a dict of its fields)."""
    return lambda old: {**old, TASK_KEY: json.dumps({**json.loads(old[TASK_KEY]), **change})}


@pytest.mark.parametrize("metadata", [
    _stored({"status": "failed"}),
    _stored({"rows": 5}),
    lambda old: {**old, b"ellipgrasp_schema": b"0"},
    lambda old: {key: value for key, value in old.items() if key != TASK_KEY},
    lambda old: {**old, TASK_KEY: b"[1, 2]"},
    lambda old: {**old, TASK_KEY: b"{not json"},
], ids=["failed", "rows", "schema", "no-summary", "not-a-dict", "not-json"])
def test_a_file_whose_summary_does_not_match_is_redone(done_task, tmp_path, metadata):
    """A stored status other than "ok", a row count the file does not have, another schema version,
    and a missing, non-dict or unreadable summary: the task is redone."""
    task = _rewritten(done_task, tmp_path, metadata)
    assert finished_summary(task) is None
    assert finished_summary(_rewritten(done_task, tmp_path, dict)) is not None  # the copy itself is kept


@pytest.mark.parametrize("content", [None, b"", b"PAR1 not really parquet"])
def test_a_missing_or_unreadable_file_is_redone(done_task, tmp_path, content):
    path = tmp_path / "bad.parquet"
    if content is not None:
        path.write_bytes(content)
    assert finished_summary(replace(done_task[0], path=str(path))) is None
