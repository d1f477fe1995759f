"""One task of a data set: load an object, draw (or plan) its grasps, label them, write its Parquet
file. Runs on a Dask worker (or in the calling process) and returns only a small summary, so the
client never holds the rows."""

from __future__ import annotations

import hashlib
import json
import os
import time
import warnings
from dataclasses import dataclass
from typing import Any, cast

import numpy as np
import pyarrow.parquet as pq

import ellipgrasp
from ellipgrasp.choices import Method
from ellipgrasp.dataset.options import DatasetOptions
from ellipgrasp.dataset.schema import grasp_table
from ellipgrasp.dataset.sources import ObjectSource, object_seed
from ellipgrasp.evaluation import evaluate
from ellipgrasp.grasp import Grasp
from ellipgrasp.mesh import MeshObject, antipodal_grasps, parallel_jaw_grasps, resolve_object, surface_grasps
from ellipgrasp.mesh.jaw_planning import plan_jaw_grasps
from ellipgrasp.mesh.planning import plan_grasps

#: The Parquet metadata key of the task's summary (JSON): what a resumed run reads instead of redoing it.
TASK_KEY = b"ellipgrasp_task"
#: Grasps evaluated per call of the ellipsoid method (bounds the memory of a task's values).
EVALUATE_BATCH = 4096


@dataclass(frozen=True)
class Task:
    """Grasps ``first`` .. ``first + count - 1`` of one object (its chunk ``chunk``), drawn with
    ``seed``, written to ``path``."""

    source: ObjectSource
    chunk: int
    first: int
    count: int
    seed: int
    path: str
    options: DatasetOptions


def mesh_hash(obj: MeshObject) -> str:
    """SHA-256 of the analysed geometry: vertices as little-endian float64, then faces as int64."""
    digest = hashlib.sha256(np.ascontiguousarray(obj.mesh.vertices, dtype="<f8").tobytes())
    digest.update(np.ascontiguousarray(obj.mesh.faces, dtype="<i8").tobytes())
    return digest.hexdigest()


def _stacked(grasps: list[Grasp]) -> Grasp:
    """Single grasps (same contact count and kinds) as one batch (len(grasps),)."""
    first = grasps[0]
    stack = lambda name: np.stack([getattr(g, name) for g in grasps])
    return Grasp(stack("points"), stack("normals"), stack("friction"), stack("max_force"), stack("min_force"),
                 stack("torque_scale"), stack("center"), contact=["soft" if s else "hard" for s in first.soft],
                 torsion=stack("torsion"))


def draw_grasps(obj: MeshObject, task: Task) -> tuple[Grasp, np.ndarray | None, str]:
    """The task's grasps (batch (n,)), the jaw widths (parallel jaw; else None) and how they were
    chosen (``"sampled"`` or ``"planned"``)."""
    o = task.options
    width = float(np.max(obj.mesh.extents)) if o.max_width is None else o.max_width
    if o.plan:
        if o.gripper == "parallel":
            result = plan_jaw_grasps(obj, max_width=width, torsion=o.torsion, friction=o.friction, max_force=o.max_force,
                                     top=task.count, rounds=o.plan_rounds, cone=o.cone or "paper", check=False,
                                     seed=task.seed)
        else:
            result = plan_grasps(obj, fingers=o.fingers, top=task.count, rounds=o.plan_rounds, friction=o.friction,
                                 max_force=o.max_force, cone=o.cone or "paper", check=False, seed=task.seed)
        if not result.grasps:
            raise ValueError(f"the planner found no grasp of {obj.name} in {o.plan_rounds} rounds.")
        widths = np.array([(p.jaw or {})["width"] for p in result.grasps]) if o.gripper == "parallel" else None
        return _stacked([p.grasp for p in result.grasps]), widths, "planned"
    if o.gripper == "parallel":
        jaws = parallel_jaw_grasps(obj, task.count, width, o.friction, o.max_force, o.torsion, task.seed)
        return jaws.grasp.with_forces(min_force=o.min_force), jaws.width, "sampled"
    sampler = antipodal_grasps if o.sampler == "antipodal" else surface_grasps
    return sampler(obj, o.fingers, task.count, o.friction, o.max_force, o.min_force, task.seed), None, "sampled"


def _ellipsoid_values(grasp: Grasp, options: dict[str, Any]) -> tuple[dict[str, Any], dict[str, Any]]:
    """The ellipsoid method's columns for a batch (in pieces of :data:`EVALUATE_BATCH`), and its
    options; a value the options do not compute (d1, d2 and distance with early rejection) is None."""
    keys = ("force_closure", "quality", "d1", "d2", "distance", "refined_quality")
    parts: dict[str, list] = {key: [] for key in keys}
    used: dict[str, Any] = {}
    for start in range(0, grasp.size, EVALUATE_BATCH):
        ev = evaluate(grasp[start:start + EVALUATE_BATCH], "ellipsoid", **options)
        used = dict(ev.options)
        for key in keys:
            value = getattr(ev, key, None)  # extras the options do not compute are None
            parts[key].append(np.full(ev.quality.shape, None, dtype=object) if value is None else np.asarray(value))
    return {key: np.concatenate(parts[key]) for key in keys}, used


def _also_values(grasp: Grasp, task: Task) -> dict[str, Any]:
    """The ``also`` methods' columns: values on the task's rows of a seeded subsample of the object's
    rows (``also_share`` of them, at least one; the same whatever the chunks), None elsewhere."""
    o = task.options
    if not o.also:
        return {}
    n = grasp.size
    total = n if o.plan else o.per_object  # the object's rows, over all its chunks
    rng = np.random.default_rng([object_seed(o.seed, task.source.object_id, 0), 1])
    picked = np.sort(rng.choice(total, max(1, int(np.ceil(o.also_share * total))), replace=False))
    chosen = picked[(picked >= task.first) & (picked < task.first + n)] - task.first
    if len(chosen) == 0:
        return {}
    out: dict[str, Any] = {}
    for method in o.also:
        ev = evaluate(grasp[chosen], cast(Method, method))
        columns = {"force_closure": ev.force_closure, "quality": ev.quality}
        if method == "exact":
            columns["epsilon_lower"] = ev.epsilon_lower
        for key, value in columns.items():
            column = np.full(n, None, dtype=object)
            column[chosen] = [v.item() for v in np.asarray(value)]
            out[f"{method}_{key}"] = column
    return out


def _write(table, path: str) -> None:
    """Write a Parquet file through a temporary name, so that a stopped run leaves no partial file."""
    partial = f"{path}.partial-{os.getpid()}"
    pq.write_table(table, partial, compression="zstd")
    os.replace(partial, path)


def run_task(task: Task) -> dict[str, Any]:
    """Do one task; returns its summary: status ``"ok"`` (rows, force-closure count, mesh hash,
    units, warnings, seconds) or ``"failed"`` with the error (bad mesh, no grasps found: ValueError)."""
    start = time.perf_counter()
    summary: dict[str, Any] = {"object_id": task.source.object_id, "source": task.source.path, "chunk": task.chunk,
                               "file": os.path.basename(task.path)}
    try:
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            obj = resolve_object(task.source.path)
            grasp, widths, selection = draw_grasps(obj, task)
            values, used = _ellipsoid_values(grasp, task.options.ellipsoid_options())
            values.update(_also_values(grasp, task))
    except ValueError as error:
        return {**summary, "status": "failed", "error": str(error), "seconds": time.perf_counter() - start}
    o, n = task.options, grasp.size
    values.update(object_id=task.source.object_id, source=task.source.path, mesh_hash=mesh_hash(obj), units=obj.units,
                  torque_scale=float(obj.torque_scale), center=obj.center, grasp_index=np.arange(task.first, task.first + n),
                  chunk=task.chunk, selection=selection, gripper=o.gripper, contacts=grasp.contact_count,
                  points=grasp.points, normals=grasp.normals, friction=o.friction, min_force=o.min_force,
                  max_force=o.max_force, contact_type="soft" if o.gripper == "parallel" else "hard",
                  torsion=o.torsion if o.gripper == "parallel" else 0.0, jaw_width=widths, method="ellipsoid",
                  options=json.dumps(used, sort_keys=True, default=str), seed=o.seed, object_seed=task.seed,
                  ellipgrasp_version=ellipgrasp.__version__)
    fc = np.asarray(values["force_closure"], dtype=bool)
    done = {**summary, "status": "ok", "rows": int(n), "force_closure": int(fc.sum()), "mesh_hash": values["mesh_hash"],
            "units": obj.units, "object_seed": task.seed, "warnings": sorted({str(w.message) for w in caught})}
    table = grasp_table(values, n)
    _write(table.replace_schema_metadata({**table.schema.metadata, TASK_KEY: json.dumps(done)}), task.path)
    return {**done, "seconds": time.perf_counter() - start}
