"""Running a data set's tasks: on an embedded Dask ``LocalCluster`` (one worker process per core,
listening on the loopback address only), on an existing Dask cluster (``scheduler=``), or in this
process (``workers=0``). Workers write the rows; the client gathers only the tasks' summaries."""

from __future__ import annotations

import logging
import math
import os
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from dataclasses import replace
from typing import Any

from ellipgrasp.dataset.labelling import Task, run_task
from ellipgrasp.dataset.manifest import OBJECTS, build_manifest, write_manifest
from ellipgrasp.dataset.options import DatasetOptions
from ellipgrasp.dataset.resume import finished_summary, prepare_folder, run_record
from ellipgrasp.dataset.sources import ObjectSource, expand_sources, object_seed
from ellipgrasp.studies.progress import Progress

#: Cores this process may use: the embedded cluster's default worker count.
CORES = max(1, len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count() or 1)


def make_tasks(objects: list[ObjectSource], options: DatasetOptions, folder: str) -> list[Task]:
    """One task per object, or per ``chunk`` grasps of an object that keeps more (sampled grasps
    only: a planner's top list is one task); chunk k of an object draws with its own seed."""
    tasks = []
    for source in objects:
        chunks = 1 if options.plan else math.ceil(options.per_object / options.chunk)
        size = options.per_object if chunks == 1 else options.chunk
        for k in range(chunks):
            count = min(size, options.per_object - k * size)
            name = source.partition if chunks == 1 else source.partition.replace(".parquet", f".{k:05d}.parquet")
            tasks.append(Task(source, k, k * size, count, object_seed(options.seed, source.object_id, k),
                              os.path.join(folder, OBJECTS, name), options))
    return tasks


@contextmanager
def dask_client(workers: int | None, scheduler: str | None) -> Iterator[tuple[Any, dict[str, Any]]]:
    """A Dask client of ``scheduler``, or of an embedded loopback LocalCluster of ``workers``
    processes (each numba kernel batch then runs on cores / workers threads)."""
    from distributed import Client, LocalCluster

    if scheduler is not None:
        with Client(scheduler, timeout="30s") as client:
            yield client, {"engine": "dask", "scheduler": scheduler,
                           "workers": len(client.scheduler_info().get("workers", {}))}
        return
    count = CORES if workers is None else workers
    threads = str(max(1, CORES // count))
    env = {"NUMBA_NUM_THREADS": threads, "OMP_NUM_THREADS": "1", "OPENBLAS_NUM_THREADS": "1", "MKL_NUM_THREADS": "1"}
    with LocalCluster(n_workers=count, threads_per_worker=1, processes=True, host="127.0.0.1",
                      dashboard_address="127.0.0.1:0",
                      silence_logs=logging.ERROR, env=env) as cluster, Client(cluster) as client:
        yield client, {"engine": "dask LocalCluster (loopback)", "scheduler": cluster.scheduler_address,
                       "workers": count, "worker_addresses": sorted(client.scheduler_info()["workers"])}


def _failed(task: Task, status: str, error: str) -> dict[str, Any]:
    return {"object_id": task.source.object_id, "source": task.source.path, "chunk": task.chunk,
            "file": os.path.basename(task.path), "status": status, "error": error}


def _guarded(task: Task) -> dict[str, Any]:
    """run_task, with any other exception than its bad-input ValueError recorded as status ``"error"``."""
    try:
        return run_task(task)
    except Exception as error:  # a bug: recorded, and raised once the manifest is written
        return _failed(task, "error", f"{type(error).__name__}: {error}")


def _run_dask(tasks: list[Task], client: Any, done: Callable[[dict], None]) -> None:
    """The tasks on the cluster, results as they finish; a task whose workers died (Dask retries it
    on others first) is recorded as failed, and the next run does it again."""
    from distributed import as_completed

    futures = client.map(_guarded, tasks, pure=False)
    task_of = {future.key: task for future, task in zip(futures, tasks)}
    for future in as_completed(futures):
        try:
            done(future.result())
        except Exception as error:  # KilledWorker, a cancelled future: the worker, not the object
            done(_failed(task_of[future.key], "failed", f"{type(error).__name__}: {error}"))
        future.release()


def peak_memory_mib() -> float:
    """This process's peak resident memory (MiB; Linux reports KiB, macOS bytes)."""
    import resource
    import sys

    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    return round(peak / (2**20 if sys.platform == "darwin" else 2**10), 1)


def build_dataset(sources: list[str], out: str, options: DatasetOptions | None = None, *, workers: int | None = None,
                  scheduler: str | None = None, overwrite: bool = False, show: bool = True,
                  **settings: Any) -> dict[str, Any]:
    """Make a grasp data set of ``sources`` in the folder ``out`` and return its manifest.

    Parameters
    ----------
    sources : mesh or URDF files, folders (searched recursively), globs, built-in shape names
        (:func:`ellipgrasp.dataset.sources.expand_sources`).
    out : the folder: ``objects/*.parquet`` (one file per object, or per chunk), ``manifest.json``
        and ``run.json`` (the settings, for resuming).
    options : DatasetOptions; ``settings`` are its fields, replacing its values.
    workers : processes of the embedded Dask cluster (default: one per core); 0: run in this process.
    scheduler : ``tcp://HOST:PORT`` of an existing Dask scheduler (its workers must import
        ellipgrasp and read the sources and write ``out`` at the same paths).
    overwrite : replace a data set of other settings in ``out`` (one of the same settings is resumed:
        its complete files are kept, the rest is done).

    An object that cannot be read or yields no grasps, or whose workers died, is listed in the
    manifest as failed; the others are written. Any other error is raised once the manifest is written.
    Length: the engines' set-up and the progress note, in one place.
    """
    opts = replace(options or DatasetOptions(), **settings) if settings else (options or DatasetOptions())
    if workers is not None and (not isinstance(workers, int) or isinstance(workers, bool) or workers < 0):
        raise ValueError(f"workers must be an integer >= 0 (0: this process); got {workers!r}.")
    if scheduler is not None and (not isinstance(scheduler, str) or "://" not in scheduler):
        raise ValueError(f"scheduler must be a Dask scheduler address such as 'tcp://HOST:8786'; got {scheduler!r}.")
    if scheduler is not None and workers is not None:
        raise ValueError("workers is an option of the embedded cluster; an existing scheduler has its own workers.")
    objects = expand_sources(list(sources))
    prepare_folder(out, run_record(opts, list(sources)), overwrite)
    tasks = make_tasks(objects, opts, out)
    finished = [finished_summary(task) for task in tasks]
    summaries = [summary for summary in finished if summary is not None]
    todo = [task for task, summary in zip(tasks, finished) if summary is None]
    start = time.perf_counter()
    counts = {"grasps": 0, "failed": 0}
    with Progress("tasks", len(tasks), enabled=show, time_left=True) as bar:
        bar.update(len(summaries), note=f"({len(summaries)} done before)" if summaries else None)

        def done(summary: dict[str, Any]) -> None:
            summaries.append(summary)
            counts["grasps"] += summary.get("rows", 0)
            counts["failed"] += summary["status"] != "ok"
            rate = counts["grasps"] / max(time.perf_counter() - start, 1e-9)
            bar.update(note=f"{counts['failed']} failed, {rate:,.0f} grasps/s")

        engine: dict[str, Any] = {"engine": "this process", "workers": 0}
        if workers == 0 or not todo:
            _run_inline(todo, done)
        else:
            with dask_client(workers, scheduler) as (client, engine):
                _run_dask(todo, client, done)
                engine["worker_peak_memory_mib"] = dict(sorted(client.run(peak_memory_mib).items()))
    engine["resumed_tasks"] = len(tasks) - len(todo)
    engine["client_peak_memory_mib"] = peak_memory_mib()
    manifest = build_manifest(objects, summaries, opts, list(sources), engine, time.perf_counter() - start)
    write_manifest(out, manifest)
    errors = [s for s in summaries if s["status"] == "error"]
    if errors:
        raise RuntimeError(f"{len(errors)} tasks failed with an error (a bug; listed in the manifest): "
                           f"{errors[0]['object_id']}: {errors[0]['error']}")
    return manifest


def _run_inline(tasks: list[Task], done: Callable[[dict], None]) -> None:
    for task in tasks:
        done(_guarded(task))
