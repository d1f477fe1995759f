r"""Reading mesh files (trimesh) into checked :class:`MeshObject`\ s: formats, size limits, one-line errors."""

from __future__ import annotations

import io
import json
import os

import trimesh

from ellipgrasp.mesh.objects import MeshObject, check_geometry, mesh_object

MESH_FORMATS = ("obj", "stl", "ply", "glb", "gltf", "off")
#: Formats that may be text (trimesh decodes non-UTF-8 text with charset_normalizer, which is not a
#: dependency: such files are read as Latin-1 instead).
TEXT_FORMATS = ("obj", "stl", "off")
#: Largest mesh file read (bytes), checked before loading.
MAX_MESH_BYTES = 1 << 30
#: Most faces a mesh may have (checked from a binary STL or PLY header before loading, else after).
MAX_MESH_FACES = 5_000_000


def _too_many_faces(count: int, path: str) -> None:
    """ValueError when ``count`` faces exceed MAX_MESH_FACES."""
    if count > MAX_MESH_FACES:
        raise ValueError(f"mesh {path!r} has {count:,} faces; at most {MAX_MESH_FACES:,} are read (MAX_MESH_FACES).")


def _check_stl(path: str, size: int) -> None:
    """ValueError unless the STL is binary (84 + 50 n bytes for the n triangles its header counts) or
    starts as ASCII STL (``solid``); the face count of a binary one is checked."""
    with open(path, "rb") as handle:
        head = handle.read(84)
    if size >= 84:
        count = int.from_bytes(head[80:84], "little")
        if size == 84 + 50 * count:
            return _too_many_faces(count, path)
    if head.lstrip()[:5].lower() != b"solid":
        counted = f", its header counts {int.from_bytes(head[80:84], 'little'):,}" if size >= 84 else ""
        raise ValueError(f"mesh must be a readable mesh file; {path!r} is neither a binary STL (84 + 50 bytes per "
                         f"triangle; it has {size:,} bytes{counted}) nor an ASCII STL (starting 'solid').")


def _check_ply(path: str) -> None:
    """ValueError when a PLY header counts more than MAX_MESH_FACES faces."""
    with open(path, "rb") as handle:
        head = handle.read(4096)
    for line in head.split(b"end_header")[0].splitlines():
        words = line.split()
        if len(words) == 3 and words[:2] == [b"element", b"face"] and words[2].isdigit():
            _too_many_faces(int(words[2]), path)


def _check_gltf(path: str) -> None:
    """ValueError unless a glTF file is a JSON object (trimesh reports other text as a missing file)."""
    try:
        with open(path, "rb") as handle:
            data = json.loads(handle.read().decode("utf-8-sig"))
    except (ValueError, RecursionError) as error:
        raise ValueError(f"mesh must be a readable mesh file; {path!r} is not glTF (JSON text): "
                         f"{_first_line(error)}") from None
    if not isinstance(data, dict):
        raise ValueError(f"mesh must be a readable mesh file; {path!r} is not glTF (a JSON object).")


def _file_format(path: str) -> str:
    """The format of a mesh file from its extension, after checks of the file (exists, a file, not
    too large, a consistent STL or PLY header); ValueError naming the path otherwise."""
    if not os.path.exists(path):
        raise ValueError(f"mesh must be a readable mesh file; got {path!r}, which does not exist.")
    if not os.path.isfile(path):
        raise ValueError(f"mesh must be a readable mesh file; got {path!r}, which is a folder or not a regular file.")
    kind = os.path.splitext(path)[1].lower().lstrip(".")
    if kind not in MESH_FORMATS:
        raise ValueError(f"mesh must be a readable mesh file ({', '.join(f'.{f}' for f in MESH_FORMATS)}); {path!r} "
                         f"has {'the extension .' + kind if kind else 'no extension'}.")
    size = os.path.getsize(path)
    if size == 0:
        raise ValueError(f"mesh must be a readable mesh file; {path!r} is empty.")
    if size > MAX_MESH_BYTES:
        raise ValueError(f"mesh {path!r} has {size:,} bytes; at most {MAX_MESH_BYTES:,} are read (MAX_MESH_BYTES).")
    if kind == "stl":
        _check_stl(path, size)
    elif kind == "ply":
        _check_ply(path)
    elif kind == "gltf":
        _check_gltf(path)
    return kind


def _trimesh_load(path: str, kind: str):
    """trimesh.load without processing (NaN vertices stay visible); non-UTF-8 text is read as
    Latin-1; None when a binary format's loader wanted text."""
    try:
        return trimesh.load(path, file_type=kind, force="mesh", process=False)
    except ImportError:  # trimesh's fallback for non-UTF-8 text imports charset_normalizer
        if kind not in TEXT_FORMATS:
            return None
        with open(path, "rb") as handle:
            text = handle.read().decode("latin-1").encode("utf-8")
        return trimesh.load(io.BytesIO(text), file_type=kind, force="mesh", process=False)


def _read_mesh(path: str, kind: str) -> trimesh.Trimesh:
    """The mesh of a file, unprocessed; every failure is a ValueError naming the path."""
    try:
        loaded = _trimesh_load(path, kind)
    except MemoryError:
        raise ValueError(f"mesh {path!r} is too large to load into memory.") from None
    except Exception as error:  # trimesh's loaders raise many kinds
        raise ValueError(f"mesh must be a readable mesh file; could not read {path!r} as {kind.upper()}: "
                         f"{_first_line(error)}") from None
    if loaded is None:
        raise ValueError(f"mesh must be a readable mesh file; {path!r} is neither {kind.upper()} data nor UTF-8 text.")
    if not isinstance(loaded, trimesh.Trimesh) or len(loaded.faces) == 0:
        raise ValueError(f"mesh must be a readable mesh file with faces; {path!r} holds none.")
    _too_many_faces(len(loaded.faces), path)
    return loaded


def _first_line(error: BaseException, limit: int = 160) -> str:
    """The first line of an exception's message (or its type), cut to ``limit`` characters."""
    lines = str(error).strip().splitlines()
    text = lines[0] if lines else ""
    if not isinstance(error, ValueError) or not text:  # e.g. KeyError('x'): the type says more
        text = f"{type(error).__name__}{': ' + text if text else ''}"
    return text if len(text) <= limit else text[:limit] + "..."


def read_mesh_file(path: str | os.PathLike) -> trimesh.Trimesh:
    """The checked mesh of a file (OBJ, STL, PLY, GLB, glTF, OFF), merged into one and processed
    (duplicate vertices merged); ValueError naming the path for every failure :func:`load_mesh` lists."""
    path = os.fspath(path)
    kind = _file_format(path)
    loaded = _read_mesh(path, kind)
    check_geometry(loaded, repr(path))  # before processing, which drops NaN vertices silently
    try:
        loaded.process()  # what trimesh.load does by default: merge duplicate vertices
    except MemoryError:
        raise ValueError(f"mesh {path!r} is too large to check in memory.") from None
    return loaded


def load_mesh(path: str | os.PathLike) -> MeshObject:
    """Load a mesh file (OBJ, STL, PLY, GLB, glTF, OFF), merged into one mesh.

    Raises ValueError naming the path for a missing file, a folder, an unknown extension, an empty,
    garbage or truncated file, a file over MAX_MESH_BYTES or a mesh over MAX_MESH_FACES faces,
    NaN or infinite vertices, and the meshes :func:`mesh_object` refuses; never trimesh's own errors.
    """
    path = os.fspath(path)
    loaded = read_mesh_file(path)
    try:
        return mesh_object(loaded, os.path.basename(path))
    except MemoryError:
        raise ValueError(f"mesh {path!r} is too large to check in memory.") from None
