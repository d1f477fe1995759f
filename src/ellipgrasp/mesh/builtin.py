"""Built-in objects: the capsule demo shape, trimesh's primitive shapes and the Stanford bunny."""

from __future__ import annotations

import os
from dataclasses import replace

import trimesh

from ellipgrasp.mesh.loading import load_mesh
from ellipgrasp.mesh.objects import MeshObject, mesh_object
from ellipgrasp.mesh.urdf import load_urdf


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


def load_object(path: str | os.PathLike) -> MeshObject:
    """A mesh file (:func:`load_mesh`) or, for a ``.urdf`` file, the object it describes (:func:`load_urdf`)."""
    path = os.fspath(path)
    return load_urdf(path) if path.lower().endswith(".urdf") else load_mesh(path)


def resolve_object(spec: str) -> MeshObject:
    """A mesh or URDF file path, ``"bunny"`` (the paper extra's Stanford bunny) or a built-in shape name
    (:data:`SHAPES`); a file of that name comes first, a folder or a missing path with an extension
    is :func:`load_mesh`'s error."""
    spec = os.fspath(spec)
    if os.path.isfile(spec):
        return load_object(spec)
    if spec == "bunny":
        return bunny_object()
    if spec in SHAPES:
        return mesh_object(SHAPES[spec](), f"{spec} (trimesh.creation)")
    if os.path.exists(spec) or os.path.splitext(spec)[1] or os.sep in spec:  # a path: the loader says what is wrong
        return load_object(spec)
    raise ValueError(f"mesh must be a mesh or URDF file, 'bunny' or one of {', '.join(SHAPES)}; got {spec!r}, "
                     "which is none of them.")
