"""The geometry of a grasp picture, shared by the interactive page (``view``) and the PNG (``plot``).

Everything is a triangle surface ``(vertices (V, 3), faces (F, 3) int)``:

- the object's mesh;
- each contact's friction cone, drawn outside the object where the finger pushes from: a force f
  applied at contact p is drawn as the point ``p - (length / max_force) f``, so the cone's apex is
  at the contact and it opens along the outward normal with half-angle atan(friction);
- each contact's cone-model ellipsoids (Eqs. 4, 15-16), mapped the same way;
- the grasp wrench space projected into force space (f_x, f_y, f_z) and torque space (scaled
  torques): the polyhedral GWS (hull of the projected Minkowski-sum vertices, ``sides``-sided
  pyramids) and the ellipsoid common set (hull of projected boundary points).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.spatial import ConvexHull

from ellipgrasp.cones import contact_ellipsoids, resolve_cone
from ellipgrasp.grasp import Grasp
from ellipgrasp.mesh import MeshObject
from ellipgrasp.methods.ellipsoid import evaluate_ellipsoid, gws_ellipsoids
from ellipgrasp.methods.polyhedral import gws_points, wrench_vertices
from ellipgrasp.viz.ellipsoid_sets import boundary_points

Surface = tuple  # (vertices (V, 3), faces (F, 3))


@dataclass(frozen=True)
class GraspScene:
    """Surfaces and labels of one grasp picture (see the module docstring)."""

    mesh: Surface
    points: np.ndarray  # (m, 3) contacts
    normals: np.ndarray  # (m, 3) inward normals
    cones: list  # m surfaces
    ellipsoids: list  # m lists of k surfaces
    force_space: dict  # {"polyhedral": Surface or None, "ellipsoid": Surface or None}
    torque_space: dict
    force_closure: bool
    quality: float
    title: str
    jaws: list | None = None  # parallel-jaw grasps: the two jaws (pad and finger) as surfaces


def cone_surface(apex: np.ndarray, axis: np.ndarray, half_angle: float, length: float, sections: int = 32) -> Surface:
    """A closed cone: apex (3,), unit axis (3,) it opens along, half-angle [rad], slant height."""
    e1 = np.cross(axis, [1.0, 0.0, 0.0] if abs(axis[0]) < 0.9 else [0.0, 1.0, 0.0])
    e1 /= np.linalg.norm(e1)
    e2 = np.cross(axis, e1)
    t = np.linspace(0.0, 2.0 * np.pi, sections, endpoint=False)
    h, r = length * np.cos(half_angle), length * np.sin(half_angle)
    ring = apex + h * axis + r * (np.cos(t)[:, None] * e1 + np.sin(t)[:, None] * e2)
    vertices = np.vstack([apex, ring, apex + h * axis])
    i = np.arange(sections)
    side = np.stack([np.zeros(sections, int), 1 + i, 1 + (i + 1) % sections], axis=1)
    cap = np.stack([np.full(sections, sections + 1), 1 + (i + 1) % sections, 1 + i], axis=1)
    return vertices, np.vstack([side, cap])


def ellipsoid_surface(center: np.ndarray, shape: np.ndarray, rings: int = 12, sections: int = 24) -> Surface:
    """The surface ``(x - c)^T shape^-1 (x - c) = 1`` of a 3-D ellipsoid (shape (3, 3), PSD)."""
    w, V = np.linalg.eigh(shape)
    root = V * np.sqrt(np.maximum(w, 0.0))
    theta = np.linspace(0.0, np.pi, rings + 1)[1:-1]
    phi = np.linspace(0.0, 2.0 * np.pi, sections, endpoint=False)
    unit = np.stack([np.sin(theta)[:, None] * np.cos(phi), np.sin(theta)[:, None] * np.sin(phi),
                     np.cos(theta)[:, None] * np.ones_like(phi)], axis=-1).reshape(-1, 3)
    unit = np.vstack([[0.0, 0.0, 1.0], unit, [0.0, 0.0, -1.0]])
    faces = []
    R, S = rings - 1, sections
    at = lambda r, s: 1 + r * S + s % S  # noqa: E731
    for s in range(S):
        faces.append((0, at(0, s), at(0, s + 1)))
        faces.append((len(unit) - 1, at(R - 1, s + 1), at(R - 1, s)))
        for r in range(R - 1):
            faces.append((at(r, s), at(r + 1, s), at(r + 1, s + 1)))
            faces.append((at(r, s), at(r + 1, s + 1), at(r, s + 1)))
    return center + unit @ root.T, np.array(faces)


def box_surface(center: np.ndarray, axes: np.ndarray, half: np.ndarray) -> Surface:
    """A box: centre (3,), unit axes (3, 3) as rows, half-extents (3,) along them."""
    signs = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)], dtype=float)
    vertices = center + (signs * half) @ axes
    faces = np.array([[0, 1, 3], [0, 3, 2], [4, 6, 7], [4, 7, 5], [0, 4, 5], [0, 5, 1], [2, 3, 7], [2, 7, 6],
                      [0, 2, 6], [0, 6, 4], [1, 5, 7], [1, 7, 3]])
    return vertices, faces


def jaw_surfaces(points: np.ndarray, jaw: dict, size: float) -> list:
    """The two jaws of a parallel-jaw grasp as boxes: each a pad whose inner face lies on its contact
    (points (2, 3), A then B) and a finger reaching back against the approach direction; ``jaw``
    holds the unit ``axis`` (A towards B) and ``approach``; ``size`` scales them (length units)."""
    axis, approach = np.asarray(jaw["axis"], dtype=float), np.asarray(jaw["approach"], dtype=float)
    side = np.cross(axis, approach)
    frame = np.stack([axis, approach, side])
    thickness, reach, breadth = 0.06 * size, 0.6 * size, 0.12 * size
    jaws = []
    for contact, outward in ((points[0], -1.0), (points[1], 1.0)):
        center = contact + outward * 0.5 * thickness * axis - (0.5 * reach - 0.5 * breadth) * approach
        jaws.append(box_surface(center, frame, np.array([0.5 * thickness, 0.5 * reach, 0.5 * breadth])))
    return jaws


def hull_surface(points: np.ndarray) -> Surface | None:
    """Convex hull of (N, 3) points as a surface; None when the points are flat (no volume)."""
    try:
        hull = ConvexHull(points)
    except Exception:  # qhull: flat or too few points
        return None
    return points, hull.simplices


def grasp_scene(obj: MeshObject, grasp: Grasp, cone="paper", sides: int = 6, length: float | None = None,
                samples: int = 20000, jaw: dict | None = None) -> GraspScene:
    """The picture of one spatial grasp on ``obj``.

    Parameters
    ----------
    obj : MeshObject.
    grasp : Grasp, a single spatial grasp (batch shape ()).
    cone : the ellipsoid cone model drawn and evaluated.
    sides : pyramid sides of the polyhedral GWS.
    length : slant height of the drawn cones (length units); default 15 % of the mesh's largest extent.
    samples : boundary points of the ellipsoid common set.
    jaw : a parallel-jaw grasp's jaw (``axis``, ``approach``; as ``ellipgrasp plan --gripper parallel``
        writes it) to draw the jaws as well (two contacts).
    """
    if not isinstance(grasp, Grasp) or grasp.batch_shape != () or grasp.dim != 3:
        raise ValueError("grasp must be a single spatial Grasp (batch shape (), 3-D contacts).")
    cone = resolve_cone(cone)
    length = 0.15 * float(np.max(obj.mesh.extents)) if length is None else float(length)
    mesh = (np.asarray(obj.mesh.vertices, dtype=float), np.asarray(obj.mesh.faces))
    m = grasp.contact_count
    cones, ellipsoids = [], []
    centers, shapes = contact_ellipsoids(grasp, cone)  # (m, k, 3), (m, k, 3, 3)
    for i in range(m):
        scale = length / float(grasp.max_force[i])
        p, n = grasp.points[i], grasp.normals[i]
        cones.append(cone_surface(p, -n, float(np.arctan(grasp.friction[i])), length))
        ellipsoids.append([ellipsoid_surface(p - scale * centers[i, k], scale**2 * shapes[i, k])
                           for k in range(cone.count)])
    vertices = gws_points(wrench_vertices(grasp, sides), "linf")
    gws_c, gws_inv, _ = gws_ellipsoids(grasp, cone)
    result = evaluate_ellipsoid(grasp, cone)
    spaces = []
    for rows in (slice(0, 3), slice(3, 6)):
        space = {"polyhedral": hull_surface(vertices[:, rows]), "ellipsoid": None}
        if bool(result.force_closure):
            space["ellipsoid"] = hull_surface(boundary_points(gws_c, gws_inv, float(m), samples)[:, rows])
        spaces.append(space)
    verdict = "force closure" if bool(result.force_closure) else "not force closure"
    title = f"{obj.name}: {m} contacts, {verdict}, d_min {float(result.quality):.4g} (ellipsoid, {cone.name} model)"
    if jaw is not None and m != 2:
        raise ValueError(f"jaw applies to two-contact grasps (a parallel jaw's pads); got {m} contacts.")
    jaws = None if jaw is None else jaw_surfaces(grasp.points, jaw, length)
    return GraspScene(mesh, grasp.points, grasp.normals, cones, ellipsoids, spaces[0], spaces[1],
                      bool(result.force_closure), float(result.quality), title, jaws)


__all__ = ["GraspScene", "box_surface", "cone_surface", "ellipsoid_surface", "grasp_scene", "hull_surface",
           "jaw_surfaces"]
