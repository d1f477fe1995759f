"""Grasp data sets over many objects: ``build_dataset`` samples (or plans) grasps of every object,
labels them and writes one Parquet file per object plus ``manifest.json``, on a Dask cluster (an
embedded loopback ``LocalCluster`` by default); ``read`` and ``summary`` read a data set back.

Needs the ``dataset`` extra (Dask distributed, pyarrow). The schema: :data:`COLUMNS` and
docs/dataset.md.
"""

from ellipgrasp.dataset.engine import build_dataset, make_tasks
from ellipgrasp.dataset.manifest import read_manifest
from ellipgrasp.dataset.options import DatasetOptions
from ellipgrasp.dataset.reading import format_summary, read, summary
from ellipgrasp.dataset.schema import COLUMNS, SCHEMA
from ellipgrasp.dataset.sources import ObjectSource, expand_sources, object_seed

__all__ = ["COLUMNS", "SCHEMA", "DatasetOptions", "ObjectSource", "build_dataset", "expand_sources", "format_summary",
           "make_tasks", "object_seed", "read", "read_manifest", "summary"]
