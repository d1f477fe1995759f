"""Grasps as JSON, both ways: :func:`read_grasps` (the command line's input) and :func:`grasp_record` /
:func:`write_grasps` (what ``ellipgrasp plan --format json`` writes, readable again).

A file holds either one grasp object or ``{"defaults": {...}, "grasps": [...]}``. A grasp object
has ``points`` and ``normals`` (lists of m [x, y, z] or [x, y] rows) and may set ``name``,
``friction``, ``max_force``, ``min_force``, ``torque_scale``, ``center``, ``tangents``, ``contact``
(``"hard"``, ``"soft"`` or a list of m of them) and ``torsion`` (soft contacts); keys it
leaves out come from ``defaults`` and then from :class:`~ellipgrasp.Grasp`'s own defaults.
The result keys that ``ellipgrasp plan --format json`` writes (``force_closure``, ``quality``,
``polyhedral_epsilon`` beside each grasp; ``mesh``, ``units``, ``settings``, ``search`` beside
``grasps``) are read and ignored, so a plan's output is itself a grasp file.

Every value of a grasp key must be a JSON number or a non-empty rectangular list (of lists) of
numbers, finite in float64: booleans, strings, null, objects, empty or ragged lists are errors
that name the grasp and the key, before :class:`~ellipgrasp.Grasp` sees them.
"""

from __future__ import annotations

import json
import math
import os
from typing import Any

import numpy as np

from ellipgrasp.grasp import Grasp

GRASP_KEYS = ("points", "normals", "friction", "max_force", "min_force", "torque_scale", "center", "tangents",
              "contact", "torsion")
#: Result keys that ``ellipgrasp plan --format json`` writes beside a grasp; read and ignored.
RESULT_KEYS = ("force_closure", "quality", "polyhedral_epsilon", "exact_epsilon", "jaw")
#: Keys that ``ellipgrasp plan --format json`` writes beside ``grasps``; read and ignored.
PLAN_KEYS = ("mesh", "units", "settings", "search")
#: Deepest list nesting of one value (batch dimensions, contacts, coordinates).
MAX_DEPTH = 32
#: Largest grasps file read (bytes); decoded, JSON numbers take about 4 times their text in memory.
MAX_FILE_BYTES = 1 << 30


def _json_kind(value: Any) -> str:
    """How JSON spells the kind of ``value``: true, false, null, string, object, ..."""
    if isinstance(value, bool):
        return "true" if value else "false"
    if value is None:
        return "null"
    names = {str: "a string", dict: "an object", list: "a list", int: "a number", float: "a number"}
    return names.get(type(value), type(value).__name__)


def _number(value: Any, where: str) -> None:
    """ValueError naming ``where`` unless ``value`` is an int or float that is finite in float64."""
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ValueError(f"{where} must be a number or a list of numbers; got {_json_kind(value)}.")
    if isinstance(value, int):
        try:
            float(value)
        except OverflowError:
            digits = int(value.bit_length() * math.log10(2)) + 1
            raise ValueError(f"{where} must fit in float64 (at most about 1.8e308); got an integer of about "
                             f"{digits} digits.") from None
    elif math.isnan(value):
        raise ValueError(f"{where} must be a finite number; got NaN.")
    elif math.isinf(value):
        raise ValueError(f"{where} must be a finite number; got {'-' if value < 0 else ''}Infinity (or a number too "
                         "large for float64, such as 1e999).")


def numeric_shape(value: Any, where: str, depth: int = 0) -> tuple[int, ...]:
    """Shape of a number or a rectangular nested list of numbers; ValueError naming ``where`` else.

    Booleans, strings, null, objects, empty lists, ragged lists, numbers beyond float64 and
    nesting deeper than :data:`MAX_DEPTH` are refused. numpy arrays and scalars are read as lists.
    """
    if isinstance(value, (np.ndarray, np.generic)):
        value = value.tolist()
    if not isinstance(value, list):
        _number(value, where)
        return ()
    if not value:
        raise ValueError(f"{where} must be a number or a non-empty list of numbers; got an empty list.")
    if depth >= MAX_DEPTH:
        raise ValueError(f"{where.split('[')[0]} must nest lists at most {MAX_DEPTH} deep; got deeper nesting.")
    first = numeric_shape(value[0], f"{where}[0]", depth + 1)
    for index in range(1, len(value)):
        shape = numeric_shape(value[index], f"{where}[{index}]", depth + 1)
        if shape != first:
            raise ValueError(f"{where} must be a rectangular list of numbers (an array); {where}[0] has shape "
                             f"{first} but {where}[{index}] has shape {shape}.")
    return (len(value),) + first


def _grasp_name(item: dict, index: int) -> str:
    """The grasp's ``name`` (a string of valid Unicode) or, without one or for "", ``grasp <index>``."""
    if "name" not in item or item["name"] == "":
        return f"grasp {index}"
    name = item["name"]
    if not isinstance(name, str):
        raise ValueError(f"grasp {index}: name must be a string; got {_json_kind(name)}.")
    try:
        name.encode("utf-8")
    except UnicodeEncodeError:
        raise ValueError(f"grasp {index}: name must be valid Unicode text; got a lone surrogate.") from None
    return name


def _check_values(values: dict, where: str) -> None:
    """ValueError naming ``where`` and the key unless every value is numeric (:func:`numeric_shape`)."""
    for key, value in values.items():
        if key == "contact":  # text: "hard", "soft" or a list of them, checked by Grasp
            continue
        try:
            numeric_shape(value, key)
        except ValueError as error:
            raise ValueError(f"{where}: {error}") from None


def _unpack(data: Any, source: str) -> tuple[dict, list]:
    """The ``defaults`` and the list of grasp items of decoded JSON."""
    if isinstance(data, dict) and "grasps" in data:
        unknown = [key for key in data if key not in ("defaults", "grasps") + PLAN_KEYS]
        if unknown:
            raise ValueError(f"{source}: unknown key {unknown[0]!r} beside 'grasps'; expected 'defaults' and 'grasps'.")
        defaults = data.get("defaults", {})
        items = data["grasps"]
        if not isinstance(defaults, dict):
            raise ValueError(f"{source}: 'defaults' must be an object; got {_json_kind(defaults)}.")
        if not isinstance(items, list) or not items:
            raise ValueError(f"{source}: 'grasps' must be a non-empty list of grasp objects.")
        return defaults, items
    if isinstance(data, dict) and "points" in data:
        return {}, [data]
    raise ValueError(f"{source}: expected a grasp object with 'points' or an object with a 'grasps' list; "
                     f"got {_json_kind(data)}{' without either key' if isinstance(data, dict) else ''}.")


def grasps_from_data(data: Any, source: str = "grasps") -> list[tuple[str, Grasp]]:
    """Parse decoded JSON into named grasps; ValueError naming the grasp and key on bad input."""
    defaults, items = _unpack(data, source)
    unknown_defaults = [key for key in defaults if key not in GRASP_KEYS]
    if unknown_defaults:
        raise ValueError(f"{source}: unknown key {unknown_defaults[0]!r} in 'defaults'; "
                         f"expected some of {', '.join(GRASP_KEYS[2:])}.")
    _check_values(defaults, f"{source}: defaults")
    grasps = []
    for index, item in enumerate(items):
        if not isinstance(item, dict):
            raise ValueError(f"{source}: grasp {index} must be an object; got {_json_kind(item)}.")
        try:
            name = _grasp_name(item, index)
        except ValueError as error:
            raise ValueError(f"{source}: {error}") from None
        unknown = [key for key in item if key not in GRASP_KEYS + RESULT_KEYS + ("name",)]
        if unknown:
            raise ValueError(f"{source}: {name}: unknown key {unknown[0]!r}; expected some of {', '.join(GRASP_KEYS)}, name.")
        own = {k: v for k, v in item.items() if k != "name" and k not in RESULT_KEYS}
        _check_values(own, f"{source}: {name}")
        values = {**defaults, **own}
        for key in ("points", "normals"):
            if key not in values:
                raise ValueError(f"{source}: {name}: missing key {key!r}.")
        if "friction" not in values:
            raise ValueError(f"{source}: {name}: missing key 'friction' (in the grasp or in 'defaults').")
        try:
            grasps.append((name, Grasp(**values)))
        except (ValueError, TypeError) as error:
            raise ValueError(f"{source}: {name}: {error}") from None
    return grasps


def _decode(raw: bytes, path: str) -> Any:
    """JSON of a file's bytes (UTF-8, a byte-order mark allowed); ValueError naming the file."""
    try:
        text = raw.decode("utf-8-sig")
    except UnicodeDecodeError as error:
        raise ValueError(f"grasps file {path!r} is not UTF-8 text: byte 0x{raw[error.start]:02x} at position "
                         f"{error.start}.") from None
    try:
        return json.loads(text)
    except json.JSONDecodeError as error:
        raise ValueError(f"grasps file {path!r} is not valid JSON: {error.msg} at line {error.lineno}, "
                         f"column {error.colno}.") from None
    except RecursionError:
        raise ValueError(f"grasps file {path!r} nests arrays or objects too deeply to read.") from None
    except ValueError as error:  # e.g. an integer of over 4300 digits
        raise ValueError(f"grasps file {path!r} is not valid JSON: {error}.") from None


def read_grasps(path: str | os.PathLike) -> list[tuple[str, Grasp]]:
    """Read named grasps from a JSON file (format in this module's docstring)."""
    return read_grasp_items(path)[0]


def read_grasp_items(path: str | os.PathLike) -> tuple[list[tuple[str, Grasp]], list[Any]]:
    """:func:`read_grasps` and the decoded grasp objects of the file, in the same order (for the
    keys beside a grasp that the reader ignores, such as a plan's ``jaw``)."""
    path = os.fspath(path)
    try:
        size = os.path.getsize(path)
        if size > MAX_FILE_BYTES:
            raise ValueError(f"grasps file {path!r} has {size:,} bytes; at most {MAX_FILE_BYTES:,} are read.")
        with open(path, "rb") as handle:
            raw = handle.read()
    except OSError as error:
        raise ValueError(f"grasps file {path!r} cannot be read: {error.strerror or error}.") from None
    data = _decode(raw, path)
    grasps = grasps_from_data(data, os.path.basename(path))
    return grasps, _unpack(data, os.path.basename(path))[1]


# ---------------------------------------------------------------------- writing


def _compact(values: np.ndarray) -> float | list:
    """One number where every entry is the same (the reader broadcasts it back), else the list."""
    flat = np.ravel(values)
    return float(flat[0]) if flat.size and np.all(flat == flat[0]) else np.asarray(values, dtype=float).tolist()


def grasp_record(grasp: Grasp, name: str | None = None, **results: Any) -> dict[str, Any]:
    """The JSON form of one grasp (batch shape ()): ``name`` (when given), points, normals, friction,
    max_force, min_force, torque_scale, center (per-contact values as one number when all equal),
    contact and torsion for grasps with soft contacts,
    then the ``results`` (keys of :data:`RESULT_KEYS`, plain numbers, booleans or None).
    :func:`grasps_from_data` reads it back to the same grasp (tangents are not written: the reader
    rebuilds the default frames, which only the polyhedral pyramids' orientation depends on)."""
    if not isinstance(grasp, Grasp) or grasp.batch_shape != ():
        raise ValueError("grasp must be one ellipgrasp.Grasp (batch shape ()); index a batch first.")
    unknown = [key for key in results if key not in RESULT_KEYS]
    if unknown:
        raise ValueError(f"result key {unknown[0]!r} is not one the reader accepts; expected some of "
                         f"{', '.join(RESULT_KEYS)}.")
    record: dict[str, Any] = {} if name is None else {"name": str(name)}
    record.update(points=grasp.points.tolist(), normals=grasp.normals.tolist(), friction=_compact(grasp.friction),
                  max_force=_compact(grasp.max_force), min_force=_compact(grasp.min_force),
                  torque_scale=float(grasp.torque_scale), center=grasp.center.tolist())
    if grasp.has_soft_contacts:
        soft = grasp.soft
        record["contact"] = "soft" if np.all(soft) else ["soft" if s else "hard" for s in soft]
        record["torsion"] = _compact(grasp.torsion)
    for key, value in results.items():
        record[key] = value if value is None or isinstance(value, (bool, dict)) else float(value)
    return record


def grasps_document(records: list[dict[str, Any]], **context: Any) -> dict[str, Any]:
    """``{**context, "grasps": records}``; ``context`` keys are those of :data:`PLAN_KEYS` (read and
    ignored by the reader)."""
    unknown = [key for key in context if key not in PLAN_KEYS]
    if unknown:
        raise ValueError(f"context key {unknown[0]!r} is not one the reader accepts; expected some of "
                         f"{', '.join(PLAN_KEYS)}.")
    return {**context, "grasps": list(records)}


def write_grasps(path: str | os.PathLike, records: list[dict[str, Any]], **context: Any) -> None:
    """Write :func:`grasps_document` as indented JSON to ``path`` (readable by :func:`read_grasps`)."""
    with open(os.fspath(path), "w", encoding="utf-8") as handle:
        json.dump(grasps_document(records, **context), handle, indent=2)
        handle.write("\n")
