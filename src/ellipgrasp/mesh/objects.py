"""Mesh objects: a trimesh mesh with the wrench reference point and the torque scale.

The reference point is the centre of mass (the hull's centroid when the mesh is not watertight) and
the torque scale is 1 / (largest distance from it to a vertex); see docs/conventions.md.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass

import numpy as np
import trimesh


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
    watertight has no centre of mass, so the centroid of its convex hull (as a uniform solid) is used,
    with a warning.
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
        # the hull as a uniform solid (trimesh's ``centroid`` is the centroid of its surface)
        center = np.asarray(mesh.convex_hull.center_mass, dtype=np.float64)
    radius = float(np.max(np.linalg.norm(mesh.vertices - center, axis=1)))
    if not np.isfinite(radius) or radius <= 0.0:
        raise ValueError(f"mesh {name} must have vertices away from its centre; got a degenerate mesh.")
    units = guess_units(float(np.max(mesh.extents)))
    return MeshObject(mesh, center, 1.0 / radius, watertight, name, units, tuple(notes))


#: Mesh formats :func:`load_mesh` reads (trimesh's loaders; archives and point or 2-D formats excluded).
