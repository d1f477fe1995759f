"""The data-set engine: build_dataset's defaults, argument messages, progress bar and errors, the
cluster loop and branch (with a stand-in client that runs the tasks here, so mutants reach them: a
real Dask cluster is tested in test_dataset.py), a task that raises, and peak memory."""

import contextlib
import os
import re
import time

import pytest

pytest.importorskip("pyarrow")

import ellipgrasp.dataset.engine as engine  # noqa: E402
from ellipgrasp.dataset.labelling import Task  # noqa: E402
from ellipgrasp.dataset.manifest import read_manifest  # noqa: E402
from ellipgrasp.dataset.options import DatasetOptions  # noqa: E402
from ellipgrasp.dataset.sources import ObjectSource  # noqa: E402


def test_a_task_that_raises_is_recorded_as_an_error_with_its_place(tmp_path, monkeypatch):
    """What the Dask engine runs on a worker: run_task's result as it is, or, where it raises
    anything (a bug), the task's record with status "error" and the exception's type and text."""
    task = Task(ObjectSource("shelf/mug", "/data/mug.obj"), 2, 40, 20, 7, str(tmp_path / "objects" / "mug.2.parquet"),
                DatasetOptions())

    def boom(given):
        assert given is task
        raise RuntimeError("no grasp map")

    monkeypatch.setattr(engine, "run_task", boom)
    assert engine._guarded(task) == {"object_id": "shelf/mug", "source": "/data/mug.obj", "chunk": 2,
                                     "file": "mug.2.parquet", "status": "error", "error": "RuntimeError: no grasp map"}
    monkeypatch.setattr(engine, "run_task", lambda given: {"status": "ok", "task": given})
    assert engine._guarded(task) == {"status": "ok", "task": task}


class _Future:
    """A finished task's stand-in for a Dask future: ``result`` calls ``outcome``."""

    def __init__(self, key, outcome):
        self.key, self.outcome, self.released = key, outcome, False

    def result(self):
        return self.outcome()

    def release(self):
        self.released = True


class KilledWorker(Exception):
    """What Dask raises for a task whose workers died."""


class _StandInClient:
    """A Dask client's stand-in: each mapped task runs here when its result is asked for, except
    that the tasks of the chunks in ``dies`` raise KilledWorker (their workers died); ``run`` gives
    each worker's peak memory, by address."""

    def __init__(self, dies=()):
        self.dies, self.pure, self.futures = set(dies), None, []

    def map(self, function, tasks, pure=True):
        self.pure = pure
        self.futures = [_Future(f"key{k}", lambda task=task: self._outcome(function, task)) for k, task in enumerate(tasks)]
        return self.futures

    def _outcome(self, function, task):
        if task.chunk in self.dies:
            raise KilledWorker("its workers died")
        return function(task)

    def run(self, function):
        assert function is engine.peak_memory_mib
        return {"tcp://w2": 2.5, "tcp://w1": 1.5}


def test_the_cluster_loop_records_each_result_and_a_task_whose_worker_died(monkeypatch):
    """_run_dask maps _guarded over the tasks (not pure: every task runs), hands each result to
    ``done`` as it completes, records a task whose future raises as "failed" with the exception, and
    releases every future (the loop only, with a stand-in client)."""
    distributed = pytest.importorskip("distributed")
    monkeypatch.setattr(distributed, "as_completed", lambda futures: reversed(list(futures)))
    monkeypatch.setattr(engine, "run_task", lambda task: {"status": "ok", "object_id": task.source.object_id})
    tasks = [Task(ObjectSource(f"o{k}", f"/data/o{k}.obj"), k, 0, 2, k, f"/out/o{k}.parquet", DatasetOptions())
             for k in range(3)]
    client, results = _StandInClient(dies={1}), []
    engine._run_dask(tasks, client, results.append)
    assert client.pure is False and all(future.released for future in client.futures)
    assert results == [{"status": "ok", "object_id": "o2"},
                       {"object_id": "o1", "source": "/data/o1.obj", "chunk": 1, "file": "o1.parquet", "status": "failed",
                        "error": "KilledWorker: its workers died"},
                       {"status": "ok", "object_id": "o0"}]


@pytest.mark.skipif(not os.path.exists("/proc/self/status"), reason="reads Linux's /proc")
def test_peak_memory_is_the_processes_high_water_mark_in_mib():
    """The peak resident memory in MiB to 0.1 (a float), as Linux's VmHWM (KiB) in /proc/self/status
    says to 2 % (getrusage and /proc count the high-water mark a little differently: 0.1 % here)."""
    def high_water_kib():
        with open("/proc/self/status") as status:
            return next(int(line.split()[1]) for line in status if line.startswith("VmHWM:"))

    before = high_water_kib()
    peak = engine.peak_memory_mib()
    after = high_water_kib()
    assert 0.98 * before / 1024 <= peak <= 1.02 * after / 1024
    assert isinstance(peak, float) and peak == round(peak, 1)


def test_build_dataset_shows_progress_and_keeps_another_runs_folder_by_default(tmp_path, capsys):
    """By default the progress is drawn (on stderr) and a folder of other settings is refused, not
    overwritten; show=False draws nothing."""
    out = str(tmp_path / "set")
    engine.build_dataset(["box"], out, workers=0, per_object=2, seed=1)
    assert "tasks" in capsys.readouterr().err
    with pytest.raises(ValueError, match=r"other settings \(option seed 1 \(now 2\)\)"):
        engine.build_dataset(["box"], out, workers=0, per_object=2, seed=2, show=False)
    engine.build_dataset(["box"], out, workers=0, per_object=2, seed=1, show=False)  # the same settings: resumed
    assert capsys.readouterr().err == ""


@pytest.mark.parametrize("workers", [True, "2", -1, 1.5])
def test_workers_must_be_a_whole_number_of_processes(tmp_path, workers):
    with pytest.raises(ValueError) as raised:
        engine.build_dataset(["box"], str(tmp_path / "set"), workers=workers, show=False)
    assert str(raised.value) == f"workers must be an integer >= 0 (0: this process); got {workers!r}."


def _last_line(err):
    """The progress bar's final state: the last redraw before its newline."""
    return err.rstrip("\n").split("\r")[-1].rstrip()


def test_the_progress_bar_counts_tasks_failures_grasps_and_resumed_tasks(tmp_path, capsys):
    """The bar ends full at tasks done / tasks with the failures and a grasp rate; a rerun with
    every task done before says so."""
    broken = tmp_path / "broken.obj"
    broken.write_text("this is not a mesh\n")
    out = str(tmp_path / "set")
    engine.build_dataset(["box", "cylinder", str(broken)], out, workers=0, per_object=200)  # the failure last
    assert re.fullmatch(r"tasks \[#{30}\] 3/3 1 failed, [1-9][\d,]* grasps/s \d+\.\d s", _last_line(capsys.readouterr().err))
    engine.build_dataset(["box", "cylinder"], str(tmp_path / "two"), workers=0, per_object=2, show=False)
    engine.build_dataset(["box", "cylinder"], str(tmp_path / "two"), workers=0, per_object=2)
    assert re.fullmatch(r"tasks \[#{30}\] 2/2 \(2 done before\) \d+\.\d s", _last_line(capsys.readouterr().err))


def test_workers_with_a_scheduler_is_refused_with_the_whole_message(tmp_path):
    with pytest.raises(ValueError) as raised:
        engine.build_dataset(["box"], str(tmp_path / "set"), workers=2, scheduler="tcp://localhost:8786", show=False)
    assert str(raised.value) == "workers is an option of the embedded cluster; an existing scheduler has its own workers."


def test_with_workers_the_tasks_go_to_the_cluster_and_a_full_resume_starts_none(tmp_path, monkeypatch):
    """workers=2: the cluster of (workers, scheduler) gets every task (a stand-in client that runs
    them here), and the manifest records its engine and each worker's peak memory, by address; a
    rerun with every task done starts no cluster and records this process."""
    distributed = pytest.importorskip("distributed")
    monkeypatch.setattr(distributed, "as_completed", lambda futures: list(futures))
    opened = []

    @contextlib.contextmanager
    def cluster(workers, scheduler):
        opened.append((workers, scheduler))
        yield _StandInClient(), {"engine": "dask", "workers": workers}

    monkeypatch.setattr(engine, "dask_client", cluster)
    out = str(tmp_path / "set")
    made = engine.build_dataset(["box", "cylinder"], out, workers=2, per_object=3, show=False)
    assert opened == [(2, None)] and made["totals"]["rows"] == 6
    assert {key: value for key, value in made["engine"].items() if key != "client_peak_memory_mib"} == {
        "engine": "dask", "workers": 2, "worker_peak_memory_mib": {"tcp://w1": 1.5, "tcp://w2": 2.5}, "resumed_tasks": 0}
    assert list(made["engine"]["worker_peak_memory_mib"]) == ["tcp://w1", "tcp://w2"]
    again = engine.build_dataset(["box", "cylinder"], out, workers=2, per_object=3, show=False)
    assert opened == [(2, None)] and again["totals"]["rows"] == 6
    assert {key: value for key, value in again["engine"].items() if key != "client_peak_memory_mib"} == {
        "engine": "this process", "workers": 0, "resumed_tasks": 2}
    engine.build_dataset(["box"], str(tmp_path / "other"), scheduler="tcp://localhost:8786", per_object=2, show=False)
    assert opened[-1] == (None, "tcp://localhost:8786")


def test_tasks_that_raise_are_listed_then_raised_after_the_manifest(tmp_path, monkeypatch):
    """Two tasks that raise (a bug, not bad input): the manifest is written with both as status
    "error", then a RuntimeError names how many and the first; the manifest's seconds and this
    process's peak memory are recorded."""
    real = engine.run_task

    def run_task(task):
        if task.source.object_id in ("box", "cone"):
            raise RuntimeError(f"boom {task.source.object_id}")
        return real(task)

    monkeypatch.setattr(engine, "run_task", run_task)
    out = str(tmp_path / "set")
    before = time.perf_counter()
    with pytest.raises(RuntimeError) as raised:
        engine.build_dataset(["box", "cylinder", "cone"], out, workers=0, per_object=2, show=False)
    elapsed = time.perf_counter() - before
    assert str(raised.value) == "2 tasks failed with an error (a bug; listed in the manifest): box: RuntimeError: boom box"
    manifest = read_manifest(out)
    assert [(o["object_id"], o["status"]) for o in manifest["objects"]] == [("box", "error"), ("cylinder", "ok"),
                                                                           ("cone", "error")]
    assert manifest["objects"][2]["error"] == "RuntimeError: boom cone"
    assert 0.0 <= manifest["seconds"] <= elapsed
    assert manifest["engine"]["client_peak_memory_mib"] == pytest.approx(engine.peak_memory_mib(), rel=0.5)
