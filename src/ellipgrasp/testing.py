"""Grasps that tests, property laws and benchmarks share: seeded random batches and reference grasps
with known answers.

Every function returns a :class:`~ellipgrasp.grasp.Grasp`; random ones take a ``seed`` so a run is
repeatable. Nothing here is used by the library itself.
"""

from __future__ import annotations

import numpy as np

from ellipgrasp.grasp import Grasp

#: Unit directions of a regular tetrahedron's vertices, (4, 3).
TETRAHEDRON = np.array([[1.0, 1.0, 1.0], [1.0, -1.0, -1.0], [-1.0, 1.0, -1.0], [-1.0, -1.0, 1.0]]) / np.sqrt(3.0)
TETRAHEDRON.setflags(write=False)


def random_grasps(count: int, contacts: int, seed: int = 0, friction: float = 0.5, max_force: float = 5.0,
                  spread: float = 0.3, torque_scale: float = 1.0) -> Grasp:
    """(count,) spatial grasps: contacts uniform on the unit sphere, inward normals tilted at random
    (each the inward radius plus ``spread`` times a standard normal vector, normalised)."""
    rng = np.random.default_rng(seed)
    points = rng.normal(size=(count, contacts, 3))
    points /= np.linalg.norm(points, axis=-1, keepdims=True)
    normals = -points + spread * rng.normal(size=points.shape)
    normals /= np.linalg.norm(normals, axis=-1, keepdims=True)
    return Grasp(points, normals, friction, max_force=max_force, torque_scale=torque_scale)


def random_rotation(rng: np.random.Generator) -> np.ndarray:
    """(3, 3) rotation drawn uniformly (QR of a Gaussian matrix with the sign fixed, det +1)."""
    q, r = np.linalg.qr(rng.normal(size=(3, 3)))
    q = q * np.sign(np.diag(r))
    if np.linalg.det(q) < 0:
        q[:, 0] = -q[:, 0]
    return q


def tetrahedral_grasp(radius: float = 1.0, friction: float = 0.5, max_force: float = 5.0,
                      torque_scale: float = 1.0) -> Grasp:
    """Four contacts at a regular tetrahedron's vertices on a sphere of ``radius``, normals radial
    inward. In force space sum_i n_i n_i^T = 4/3 I, so the single-ellipsoid GWS is a ball."""
    return Grasp(radius * TETRAHEDRON, -TETRAHEDRON, friction, max_force, torque_scale=torque_scale)


def antipodal_grasp(radius: float = 1.0, friction: float = 0.5, max_force: float = 5.0) -> Grasp:
    """Two opposed spatial contacts on the z axis at +-radius, normals inward. Not force closure in
    wrench space (no torque about the z axis); in force space the single-ellipsoid GWS is centred at
    the origin with distance 2 min(a, c) to its boundary."""
    return Grasp([[0.0, 0.0, radius], [0.0, 0.0, -radius]], [[0.0, 0.0, -1.0], [0.0, 0.0, 1.0]], friction, max_force)


def planar_pair(friction: float = 0.5, max_force: float = 5.0) -> Grasp:
    """Two opposed planar contacts on the y axis at +-1, normals inward."""
    return Grasp([[0.0, 1.0], [0.0, -1.0]], [[0.0, -1.0], [0.0, 1.0]], friction, max_force)
