"""The objects of a data set: sources (mesh and URDF files, folders searched recursively, globs,
built-in shape names) expanded into a sorted list of objects, each with a stable id and its own seed.

A folder's URDFs come with the meshes they use; those meshes are not objects of their own. Ids are
the path below the folder a file was found in (with the folder's name in front), without the
extension: ``random_urdfs/000/000`` for ``random_urdfs/000/000.urdf``; a file given directly is
its name without the extension. An object's seed depends on the run's seed and its id only, so the
same sources give the same rows on any engine, in any order, with any number of workers.
"""

from __future__ import annotations

import glob
import hashlib
import os
import re
from dataclasses import dataclass

from ellipgrasp.mesh import MESH_FORMATS, SHAPES
from ellipgrasp.mesh.urdf import referenced_meshes

#: File extensions read as objects: the mesh formats and URDF.
OBJECT_EXTENSIONS = tuple(f".{kind}" for kind in MESH_FORMATS) + (".urdf",)
#: Names that are objects without a file: the bunny (``paper`` extra) and the built-in shapes.
BUILT_IN = ("bunny", *SHAPES)


@dataclass(frozen=True)
class ObjectSource:
    """One object of a data set: ``object_id`` (unique in the data set), ``path`` (the file as found,
    or a built-in name) and ``partition`` (the Parquet file name of its rows)."""

    object_id: str
    path: str

    @property
    def partition(self) -> str:
        name = re.sub(r"[^A-Za-z0-9._-]", "_", self.object_id.replace("/", "__"))
        return ("_" + name[1:] if name.startswith(".") else name) + ".parquet"  # no hidden file


def object_seed(seed: int, object_id: str, chunk: int = 0) -> int:
    """A seed in [0, 2^63) from the run's ``seed``, the object's id and the chunk's index (SHA-256)."""
    digest = hashlib.sha256(f"{seed}:{object_id}:{chunk}".encode()).digest()
    return int.from_bytes(digest[:8], "little") >> 1


def _is_object_file(path: str) -> bool:
    return path.lower().endswith(OBJECT_EXTENSIONS)


def _folder_objects(folder: str) -> list[tuple[str, str]]:
    """(id, path) of every object file below ``folder`` (sorted), leaving out the meshes its URDFs use."""
    found = []
    for here, dirs, files in os.walk(folder):
        dirs.sort()
        found += [os.path.join(here, name) for name in sorted(files) if _is_object_file(name)]
    used = {mesh for path in found if path.lower().endswith(".urdf") for mesh in referenced_meshes(path)}
    base = os.path.basename(os.path.abspath(folder)) or "objects"  # "." and ".." by their own names
    return [(f"{base}/{os.path.splitext(os.path.relpath(path, folder))[0]}".replace(os.sep, "/"), path)
            for path in found if os.path.abspath(path) not in used]


def _expand(source: str) -> list[tuple[str, str]]:
    """(id, path) pairs of one source; ValueError naming a source that holds no object."""
    if source in BUILT_IN and not os.path.exists(source):
        return [(source, source)]
    if os.path.isdir(source):
        objects = _folder_objects(source)
        if not objects:
            raise ValueError(f"source {source!r} is a folder without mesh or URDF files "
                             f"({', '.join(OBJECT_EXTENSIONS)}).")
        return objects
    if os.path.isfile(source):
        if not _is_object_file(source):
            raise ValueError(f"source {source!r} is not a mesh or URDF file (expected one of "
                             f"{', '.join(OBJECT_EXTENSIONS)}).")
        return [(os.path.splitext(os.path.basename(source))[0], source)]
    if glob.has_magic(source):
        matches = sorted(glob.glob(source, recursive=True))
        objects = [pair for match in matches if os.path.isdir(match) or _is_object_file(match) for pair in _expand(match)]
        if not objects:
            raise ValueError(f"source {source!r} matches no mesh or URDF file.")
        return objects
    raise ValueError(f"source {source!r} does not exist (expected a mesh or URDF file, a folder, a glob or one of "
                     f"{', '.join(BUILT_IN)}).")


def expand_sources(sources: list[str] | tuple[str, ...]) -> list[ObjectSource]:
    """The objects of ``sources`` in the order given (each folder's and glob's sorted), each file once;
    an id (or partition file name) met twice gets ``~2``, ``~3``, ... in that order. ValueError when there is no source or a
    source holds no object."""
    if isinstance(sources, str) or not sources:
        raise ValueError("sources must be a non-empty list of mesh or URDF files, folders, globs or built-in names.")
    objects: list[ObjectSource] = []
    seen_paths: set[str] = set()
    taken: set[str] = set()  # ids and partition file names (lower case: case-insensitive file systems)
    for source in sources:
        for object_id, path in _expand(os.fspath(source)):
            key = path if path in BUILT_IN and not os.path.exists(path) else os.path.abspath(path)
            if key in seen_paths:
                continue
            seen_paths.add(key)
            candidate, count = ObjectSource(object_id, path), 1
            while candidate.object_id in taken or candidate.partition.lower() in taken:
                count += 1
                candidate = ObjectSource(f"{object_id}~{count}", path)
            taken.update((candidate.object_id, candidate.partition.lower()))
            objects.append(candidate)
    return objects
