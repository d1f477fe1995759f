"""The data set's Parquet schema (one row per grasp; docs/dataset.md describes every column) and
the conversion of one object's arrays into a table of it."""

from __future__ import annotations

from typing import Any

import numpy as np
import pyarrow as pa

#: Written into every file's metadata; a reader refuses files of another version.
SCHEMA_VERSION = "1"

_VEC3 = pa.list_(pa.float64(), 3)
#: (name, type, description) of every column, in order.
COLUMNS: tuple[tuple[str, pa.DataType, str], ...] = (
    ("object_id", pa.string(), "the object's id in the data set (path below its source folder, no extension)"),
    ("source", pa.string(), "the mesh or URDF file as found (or a built-in shape's name)"),
    ("mesh_hash", pa.string(), "SHA-256 of the analysed geometry: vertices (float64) then faces (int64), little-endian"),
    ("units", pa.string(), "the length unit guessed from the object's size"),
    ("torque_scale", pa.float64(), "1 / (largest distance from the centre to a vertex), 1 / length units"),
    ("center", _VEC3, "the wrench reference point (centre of mass, or hull centroid), length units"),
    ("grasp_index", pa.int64(), "the grasp's index within its object, from 0"),
    ("chunk", pa.int32(), "the task (chunk of the object's grasps) that made the row"),
    ("selection", pa.string(), "'sampled' or 'planned' (the planner's top grasps)"),
    ("gripper", pa.string(), "'fingertips' or 'parallel'"),
    ("contacts", pa.int32(), "contacts m of the grasp"),
    ("points", pa.list_(_VEC3), "m contact points, length units"),
    ("normals", pa.list_(_VEC3), "m inward unit normals"),
    ("friction", pa.float64(), "every contact's friction coefficient"),
    ("min_force", pa.float64(), "every contact's smallest normal force [N]"),
    ("max_force", pa.float64(), "every contact's largest normal force [N]"),
    ("contact_type", pa.string(), "'hard' (point contacts) or 'soft' (also a torsional moment)"),
    ("torsion", pa.float64(), "soft contacts' torsional friction mu_tau, length units (0 for hard)"),
    ("jaw_width", pa.float64(), "parallel jaw: distance between the pads' contacts (null for fingertips)"),
    ("method", pa.string(), "the labelling method ('ellipsoid')"),
    ("options", pa.string(), "its options, as JSON"),
    ("force_closure", pa.bool_(), "the ellipsoid method's verdict"),
    ("quality", pa.float64(), "its quality d_min (signed, wrench units)"),
    ("d1", pa.float64(), "its d1 (Eq. 27 minimum)"),
    ("d2", pa.float64(), "its d2 (Eq. 31 minimum)"),
    ("distance", pa.float64(), "its exact distance to the boundary of the ellipsoid GWS"),
    ("refined_quality", pa.float64(), "the true-cone support quality (refine=True or preset 'accurate'; else null)"),
    ("exact_force_closure", pa.bool_(), "the exact circular-cone verdict (labelled rows only; else null)"),
    ("exact_quality", pa.float64(), "the exact epsilon (labelled rows only)"),
    ("exact_epsilon_lower", pa.float64(), "the exact epsilon's certified lower bound (labelled rows only)"),
    ("sound_force_closure", pa.bool_(), "the sound mode's verdict (never optimistic; labelled rows only)"),
    ("sound_quality", pa.float64(), "the sound mode's quality (labelled rows only)"),
    ("polyhedral_force_closure", pa.bool_(), "the polyhedral (6-sided pyramids, qhull) verdict (labelled rows only)"),
    ("polyhedral_quality", pa.float64(), "the polyhedral Ferrari-Canny epsilon (labelled rows only)"),
    ("seed", pa.int64(), "the run's seed"),
    ("object_seed", pa.int64(), "the seed the chunk's grasps were drawn with (from the run's seed and the id)"),
    ("ellipgrasp_version", pa.string(), "the version that made the row"),
)
SCHEMA = pa.schema([pa.field(name, kind) for name, kind, _ in COLUMNS], metadata={"ellipgrasp_schema": SCHEMA_VERSION})
COLUMN_NAMES = tuple(name for name, _, _ in COLUMNS)


def _vectors(array: np.ndarray) -> pa.Array:
    """(B, m, 3) floats as a list<fixed_size_list<double, 3>> array of B rows."""
    B, m = array.shape[:2]
    inner = pa.FixedSizeListArray.from_arrays(pa.array(np.ascontiguousarray(array, dtype=np.float64).reshape(-1)), 3)
    return pa.ListArray.from_arrays(pa.array(np.arange(0, B * m + 1, m, dtype=np.int32)), inner)


def _column(name: str, kind: pa.DataType, value: Any, rows: int) -> pa.Array:
    """One column: a per-row array, or one value repeated (None: all null)."""
    if name in ("points", "normals"):
        return _vectors(np.asarray(value))
    if name == "center":
        return pa.FixedSizeListArray.from_arrays(pa.array(np.tile(np.asarray(value, dtype=np.float64), rows)), 3)
    if isinstance(value, np.ndarray) and value.ndim == 1:
        if value.dtype == object:
            return pa.array(list(value), type=kind)
        return pa.array(value, type=kind)
    return pa.array([value] * rows, type=kind)


def grasp_table(values: dict[str, Any], rows: int) -> pa.Table:
    """A table of :data:`SCHEMA` from ``values``: column name -> (rows,) array (object arrays may hold
    None), (rows, m, 3) for points and normals, or one value for every row; a missing column is null."""
    unknown = sorted(set(values) - set(COLUMN_NAMES))
    if unknown:
        raise ValueError(f"column {unknown[0]!r} is not in the data set's schema.")
    arrays = [_column(name, kind, values.get(name), rows) for name, kind, _ in COLUMNS]
    return pa.Table.from_arrays(arrays, schema=SCHEMA)
