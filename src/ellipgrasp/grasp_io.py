"""Reading grasps from JSON (the command line's input format).

A file holds either one grasp object or ``{"defaults": {...}, "grasps": [...]}``. A grasp object
has ``points`` and ``normals`` (lists of m [x, y, z] or [x, y] rows) and may set ``name``,
``friction``, ``max_force``, ``min_force``, ``torque_scale``, ``center`` and ``tangents``; keys it
leaves out come from ``defaults`` and then from :class:`~ellipgrasp.Grasp`'s own defaults.
The result keys that ``ellipgrasp plan --format json`` writes (``force_closure``, ``quality``,
``polyhedral_epsilon``) are read and ignored, so a plan's output is itself a grasp file.
"""

from __future__ import annotations

import json
import os
from typing import Any

from .grasp import Grasp

GRASP_KEYS = ("points", "normals", "friction", "max_force", "min_force", "torque_scale", "center", "tangents")
#: Result keys that ``ellipgrasp plan --format json`` writes beside a grasp; read and ignored.
RESULT_KEYS = ("force_closure", "quality", "polyhedral_epsilon")


def grasps_from_data(data: Any, source: str = "grasps") -> list[tuple[str, Grasp]]:
    """Parse decoded JSON into named grasps; ValueError naming the grasp and key on bad input."""
    if isinstance(data, dict) and "grasps" in data:
        defaults = data.get("defaults", {})
        items = data["grasps"]
        if not isinstance(defaults, dict):
            raise ValueError(f"{source}: 'defaults' must be an object; got {type(defaults).__name__}.")
        if not isinstance(items, list) or not items:
            raise ValueError(f"{source}: 'grasps' must be a non-empty list of grasp objects.")
    elif isinstance(data, dict) and "points" in data:
        defaults, items = {}, [data]
    else:
        raise ValueError(f"{source}: expected a grasp object with 'points' or an object with a 'grasps' list.")
    unknown_defaults = sorted(set(defaults) - set(GRASP_KEYS))
    if unknown_defaults:
        raise ValueError(f"{source}: unknown key {unknown_defaults[0]!r} in 'defaults'; expected some of {', '.join(GRASP_KEYS[2:])}.")
    grasps = []
    for index, item in enumerate(items):
        if not isinstance(item, dict):
            raise ValueError(f"{source}: grasp {index} must be an object; got {type(item).__name__}.")
        name = str(item.get("name", f"grasp {index}"))
        unknown = sorted(set(item) - set(GRASP_KEYS) - set(RESULT_KEYS) - {"name"})
        if unknown:
            raise ValueError(f"{source}: {name}: unknown key {unknown[0]!r}; expected some of {', '.join(GRASP_KEYS)}, name.")
        values = {**defaults, **{k: v for k, v in item.items() if k != "name" and k not in RESULT_KEYS}}
        for key in ("points", "normals"):
            if key not in values:
                raise ValueError(f"{source}: {name}: missing key {key!r}.")
        if "friction" not in values:
            raise ValueError(f"{source}: {name}: missing key 'friction' (in the grasp or in 'defaults').")
        try:
            grasps.append((name, Grasp(**values)))
        except ValueError as error:
            raise ValueError(f"{source}: {name}: {error}") from None
    return grasps


def read_grasps(path: str | os.PathLike) -> list[tuple[str, Grasp]]:
    """Read named grasps from a JSON file (format in this module's docstring)."""
    path = os.fspath(path)
    try:
        with open(path, encoding="utf-8") as handle:
            data = json.load(handle)
    except OSError as error:
        raise ValueError(f"grasps file {path!r} cannot be read: {error.strerror}.") from None
    except json.JSONDecodeError as error:
        raise ValueError(f"grasps file {path!r} is not valid JSON: {error.msg} at line {error.lineno}, column {error.colno}.") from None
    return grasps_from_data(data, os.path.basename(path))
