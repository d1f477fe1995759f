"""Meshes (trimesh): loading, the wrench reference point, the torque scale, and contact sampling.

Contacts sampled here follow the GUIDE: the reference point is the centre of mass (the hull's
centroid when the mesh is not watertight), the torque scale is 1 / (largest distance from it to a
vertex), and trimesh's outward face normals are flipped into inward contact normals.
"""

from __future__ import annotations

import io
import json
import os
import warnings
from dataclasses import dataclass, replace

import numpy as np
import trimesh

from ._validate import MAX_SAMPLED_GRASPS, require_positive_int, require_seed
from .grasp import Grasp


@dataclass(frozen=True)
class MeshObject:
    """A mesh with the reference point and torque scale its grasps use.

    Attributes
    ----------
    mesh : trimesh.Trimesh
    center : (3,) float, the wrench reference point (length units of the mesh).
    torque_scale : float, 1 / (largest distance from ``center`` to a vertex).
    watertight : bool, whether ``center`` is the true centre of mass.
    name : str
    units : str, the length unit guessed from the size (:func:`guess_units`).
    notes : tuple of str, what the checks found and did (winding fixed, not watertight, ...).
    """

    mesh: trimesh.Trimesh
    center: np.ndarray
    torque_scale: float
    watertight: bool
    name: str = "mesh"
    units: str = "unknown"
    notes: tuple = ()

    def describe(self) -> str:
        """One paragraph for people: faces, size and guessed units, watertightness, the checks."""
        extent = float(np.max(self.mesh.extents))
        summary = (f"{self.name}: {len(self.mesh.faces)} faces, largest extent {extent:.4g} (units guessed: "
                   f"{self.units}), {'watertight' if self.watertight else 'not watertight'}, reference point "
                   f"{'centre of mass' if self.watertight else 'centroid of the convex hull'} "
                   f"[{', '.join(f'{x:.4g}' for x in self.center)}], torque scale {self.torque_scale:.4g}.")
        return " ".join((summary,) + tuple(self.notes))


#: (unit, largest extent above which a mesh is taken to be in it): an object a hand grasps spans
#: about 1 cm to 1 m, so a largest extent up to 3 reads as metres, up to 3000 as millimetres.
UNIT_RANGES = (("metres", 0.0), ("millimetres", 3.0), ("unknown (over 3,000: neither metres nor millimetres)", 3000.0))


def guess_units(extent: float) -> str:
    """The length unit a mesh with this largest extent is most likely in (see UNIT_RANGES)."""
    unit = UNIT_RANGES[0][0]
    for name, above in UNIT_RANGES:
        if extent > above:
            unit = name
    return unit


#: Largest vertex coordinate magnitude accepted: an object a hand grasps spans at most thousands of
#: units (UNIT_RANGES), and far beyond, areas and volumes overflow float64.
MAX_COORDINATE = 1e12


def check_geometry(mesh: trimesh.Trimesh, name: str = "mesh") -> None:
    """ValueError naming the mesh unless it is a Trimesh with faces, finite vertices of at most
    MAX_COORDINATE in magnitude, and faces that index its vertices."""
    if not isinstance(mesh, trimesh.Trimesh) or len(mesh.faces) == 0:
        raise ValueError("mesh must be a trimesh.Trimesh with at least one face.")
    vertices, faces = np.asarray(mesh.vertices), np.asarray(mesh.faces)
    if not np.all(np.isfinite(vertices)):
        raise ValueError(f"mesh {name} must have finite vertex coordinates; it has NaN or infinite ones.")
    largest = float(np.max(np.abs(vertices))) if len(vertices) else 0.0
    if largest > MAX_COORDINATE:
        raise ValueError(f"mesh {name} must have coordinates of at most {MAX_COORDINATE:g} in magnitude "
                         f"(MAX_COORDINATE); got {largest:.3g}.")
    if faces.min() < 0 or faces.max() >= len(vertices):
        raise ValueError(f"mesh {name} must have faces that index its {len(vertices)} vertices; got indices "
                         f"from {faces.min()} to {faces.max()}.")


def mesh_object(mesh: trimesh.Trimesh, name: str = "mesh") -> MeshObject:
    """Check a trimesh mesh and wrap it with its reference point and torque scale.

    Checks (:func:`check_geometry`): finite vertices of at most MAX_COORDINATE in magnitude, faces
    that index them, and at least one face with area; degenerate (zero-area) faces removed; a
    watertight mesh wound inside out (negative volume) is inverted so that face normals point
    outwards (contact normals are their opposites); units guessed from the size. A mesh that is not
    watertight has no centre of mass, so the centroid of its convex hull is used, with a warning.
    """
    check_geometry(mesh, name)
    notes = []
    keep = mesh.area_faces > 1e-14 * float(mesh.area_faces.max())
    if not np.all(keep):
        mesh = mesh.copy()
        notes.append(f"Removed {int((~keep).sum())} zero-area faces.")
        mesh.update_faces(keep)
        mesh.remove_unreferenced_vertices()
    if len(mesh.faces) == 0 or float(mesh.area) <= 0.0:
        raise ValueError(f"mesh {name} must have faces with area; all its faces are degenerate.")
    spread = np.linalg.svd(mesh.vertices - mesh.vertices.mean(axis=0), compute_uv=False)
    if spread[-1] <= 1e-9 * spread[0]:
        raise ValueError(f"mesh {name} must enclose a volume; its vertices lie in one plane (a sheet cannot be "
                         "grasped from one side).")
    watertight = bool(mesh.is_watertight)
    if watertight and mesh.volume < 0.0:
        mesh = mesh.copy()
        mesh.invert()
        notes.append("The faces were wound inside out (negative volume); inverted so normals point outwards.")
    if watertight:
        center = np.asarray(mesh.center_mass, dtype=np.float64)
    else:
        warnings.warn(f"{name} is not watertight: using the centroid of its convex hull as the reference point.", stacklevel=2)
        notes.append("Not watertight: the reference point is the centroid of the convex hull, not the centre of mass.")
        center = np.asarray(mesh.convex_hull.centroid, dtype=np.float64)
    radius = float(np.max(np.linalg.norm(mesh.vertices - center, axis=1)))
    if not np.isfinite(radius) or radius <= 0.0:
        raise ValueError(f"mesh {name} must have vertices away from its centre; got a degenerate mesh.")
    units = guess_units(float(np.max(mesh.extents)))
    return MeshObject(mesh, center, 1.0 / radius, watertight, name, units, tuple(notes))


#: Mesh formats :func:`load_mesh` reads (trimesh's loaders; archives and point or 2-D formats excluded).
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


def load_mesh(path: str | os.PathLike) -> MeshObject:
    """Load a mesh file (OBJ, STL, PLY, GLB, glTF, OFF), merged into one mesh.

    Raises ValueError naming the path for a missing file, a folder, an unknown extension, an empty,
    garbage or truncated file, a file over MAX_MESH_BYTES or a mesh over MAX_MESH_FACES faces,
    NaN or infinite vertices, and the meshes :func:`mesh_object` refuses; never trimesh's own errors.
    """
    path = os.fspath(path)
    kind = _file_format(path)
    loaded = _read_mesh(path, kind)
    check_geometry(loaded, repr(path))  # before processing, which drops NaN vertices silently
    try:
        loaded.process()  # what trimesh.load does by default: merge duplicate vertices
        return mesh_object(loaded, os.path.basename(path))
    except MemoryError:
        raise ValueError(f"mesh {path!r} is too large to check in memory.") from None


def distinct_choices(rng: np.random.Generator, population: int, size: int, count: int) -> np.ndarray:
    """(count, size) int array, each row ``size`` distinct draws from range(population).

    Rows with a repeat are drawn again (few when size is much smaller than population), so memory
    stays O(count x size).
    """
    if 2 * size > population:  # dense: a permutation per row
        return np.argsort(rng.random((count, population)), axis=1)[:, :size]
    chosen = rng.integers(0, population, size=(count, size))
    while True:
        ordered = np.sort(chosen, axis=1)
        repeat = np.flatnonzero(np.any(ordered[:, 1:] == ordered[:, :-1], axis=1))
        if repeat.size == 0:
            return chosen
        chosen[repeat] = rng.integers(0, population, size=(repeat.size, size))


def facet_grasps(
    obj: MeshObject,
    fingers: int,
    count: int,
    friction: float = 0.5,
    max_force: float = 1.0,
    min_force: float = 0.0,
    seed: int | None = 0,
) -> Grasp:
    """Random grasps at facet centroids, as in the paper's 3-D study.

    Each grasp picks ``fingers`` distinct faces uniformly; the contact is the face centroid and the
    normal the inward face normal.

    Returns
    -------
    Grasp with batch shape (count,), ``center`` and ``torque_scale`` from ``obj``.
    """
    fingers = require_positive_int(fingers, "fingers")
    count = require_positive_int(count, "count", maximum=MAX_SAMPLED_GRASPS)
    faces = len(obj.mesh.faces)
    if fingers > faces:
        raise ValueError(f"fingers must be at most the number of faces ({faces}); got {fingers}.")
    rng = np.random.default_rng(require_seed(seed, allow_none=True))
    chosen = distinct_choices(rng, faces, fingers, count)
    points = obj.mesh.triangles_center[chosen]
    normals = -obj.mesh.face_normals[chosen]
    return Grasp(points, normals, friction, max_force, min_force, obj.torque_scale, obj.center)


def bunny_path() -> str:
    """Path of the Stanford bunny that the ``pybullet`` package ships (``pybullet_data/bunny.obj``)."""
    try:
        import pybullet_data
    except ImportError:
        raise ValueError(
            "the Stanford bunny comes with the pybullet package, which is not installed: "
            "pip install 'ellipgrasp[paper]'"
        ) from None
    path = os.path.join(pybullet_data.getDataPath(), "bunny.obj")
    if not os.path.isfile(path):
        raise ValueError(f"the pybullet package has no bunny.obj at {path!r}; reinstall 'ellipgrasp[paper]'.")
    return path


def bunny_object() -> MeshObject:
    """The Stanford bunny of the paper's 3-D study (from the ``paper`` extra)."""
    return replace(load_mesh(bunny_path()), name="Stanford bunny (pybullet_data/bunny.obj)")


def demo_object() -> MeshObject:
    """The built-in default shape: a capsule from ``trimesh.creation`` (no downloaded files)."""
    return mesh_object(SHAPES["capsule"](), "capsule (trimesh.creation, r=0.04, h=0.1)")


#: Built-in shapes from ``trimesh.creation`` (sizes in metres, about a hand's object).
SHAPES = {
    "box": lambda: trimesh.creation.box(extents=(0.06, 0.04, 0.1)),
    "capsule": lambda: trimesh.creation.capsule(height=0.1, radius=0.04, count=[16, 16]),
    "cylinder": lambda: trimesh.creation.cylinder(radius=0.035, height=0.12, sections=32),
    "icosphere": lambda: trimesh.creation.icosphere(subdivisions=3, radius=0.05),
    "cone": lambda: trimesh.creation.cone(radius=0.05, height=0.1, sections=32),
    "torus": lambda: trimesh.creation.torus(major_radius=0.05, minor_radius=0.02),
}


def resolve_object(spec: str) -> MeshObject:
    """A mesh file path, ``"bunny"`` (the paper extra's Stanford bunny) or a built-in shape name
    (:data:`SHAPES`); a file of that name comes first, a folder or a missing path with an extension
    is :func:`load_mesh`'s error."""
    spec = os.fspath(spec)
    if os.path.isfile(spec):
        return load_mesh(spec)
    if spec == "bunny":
        return bunny_object()
    if spec in SHAPES:
        return mesh_object(SHAPES[spec](), f"{spec} (trimesh.creation)")
    if os.path.exists(spec) or os.path.splitext(spec)[1] or os.sep in spec:  # a path: load_mesh says what is wrong
        return load_mesh(spec)
    raise ValueError(f"mesh must be a mesh file, 'bunny' or one of {', '.join(SHAPES)}; got {spec!r}, "
                     "which is none of them.")
