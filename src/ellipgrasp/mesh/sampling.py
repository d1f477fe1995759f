"""Contact sampling on meshes: facet centroids, area-weighted surface points, antipodal candidates.

- :func:`facet_grasps`: contacts at distinct face centroids with inward face normals (the paper's);
- :func:`surface_contacts` / :func:`surface_grasps`: points uniform over the surface area, normals
  interpolated from the vertex normals (barycentric weights; a corner across a sharp edge, over 30
  deg, keeps the face's normal), flipped inward;
- :func:`antipodal_grasps`: a contact, the point where the inward normal's line leaves the object,
  kept when the line lies in both friction cones (the classic two-finger antipodal test); for more
  fingers the others are surface points.

All seeded (``seed``), all batched: results are Grasps with batch shape (count,).
"""

from __future__ import annotations

import numpy as np
import trimesh

from ellipgrasp._validate import MAX_SAMPLED_GRASPS, require_positive_float, require_positive_int, require_seed
from ellipgrasp.grasp import Grasp
from ellipgrasp.mesh.objects import MeshObject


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


def surface_contacts(obj: MeshObject, count: int, rng: np.random.Generator):
    """``count`` area-weighted surface points (count, 3) with interpolated inward normals (count, 3)."""
    mesh = obj.mesh
    points, faces = trimesh.sample.sample_surface(mesh, count, seed=rng)
    corners = mesh.faces[faces]  # (count, 3) vertex indices
    weights = trimesh.triangles.points_to_barycentric(mesh.triangles[faces], points)
    face_normals = mesh.face_normals[faces]
    corner_normals = mesh.vertex_normals[corners]  # (count, 3, 3)
    # across a sharp edge (vertex normal over 30 deg from the face's) the face's own normal is used
    sharp = np.einsum("nkd,nd->nk", corner_normals, face_normals) < np.cos(np.radians(30.0))
    corner_normals = np.where(sharp[..., None], face_normals[:, None, :], corner_normals)
    normals = np.einsum("nk,nkd->nd", weights, corner_normals)
    length = np.linalg.norm(normals, axis=1, keepdims=True)
    # a vertex normal average that cancels (a sharp edge) falls back to the face's normal
    normals = np.where(length > 1e-9, normals / np.where(length > 1e-9, length, 1.0), face_normals)
    return np.asarray(points, dtype=np.float64), -normals


def surface_grasps(obj: MeshObject, fingers: int, count: int, friction: float = 0.5, max_force: float = 1.0,
                   min_force: float = 0.0, seed: int | None = 0) -> Grasp:
    """Random grasps of ``fingers`` area-weighted surface contacts (batch shape (count,))."""
    fingers = require_positive_int(fingers, "fingers")
    count = require_positive_int(count, "count", maximum=MAX_SAMPLED_GRASPS)
    rng = np.random.default_rng(require_seed(seed, allow_none=True))
    points, normals = surface_contacts(obj, fingers * count, rng)
    shape = (count, fingers, 3)
    return Grasp(points.reshape(shape), normals.reshape(shape), friction, max_force, min_force, obj.torque_scale,
                 obj.center)


def embree_available(mesh: trimesh.Trimesh) -> bool:
    """Whether trimesh casts rays on ``mesh`` with Intel Embree (the ``rays`` extra: embreex)."""
    try:
        return type(mesh.ray).__module__.endswith("ray_pyembree")
    except Exception:  # trimesh's fallback intersector needs rtree, which we do not require
        return False


def first_hits(mesh: trimesh.Trimesh, origins: np.ndarray, directions: np.ndarray, chunk: int = 4_000_000,
               embree: bool | None = None):
    """Nearest ray-triangle hits: by Embree where it is installed (the ``rays`` extra; about 0.3 us a
    ray), else by Moller-Trumbore vectorised over rays and faces (no spatial index; about 0.5 ms a
    ray on a 900-face mesh). ``embree``: force one or the other (None: Embree where available).

    Returns ray indices (k,), face indices (k,) and distances (k,) of the rays that hit.
    """
    if embree or (embree is None and embree_available(mesh)):
        face = np.asarray(mesh.ray.intersects_first(origins, directions))
        rays = np.flatnonzero(face >= 0)
        # the distance in float64 from the face's plane (Embree's own is float32)
        normal = mesh.face_normals[face[rays]]
        along = np.einsum("kd,kd->k", directions[rays], normal)
        t = np.einsum("kd,kd->k", mesh.triangles[face[rays], 0] - origins[rays], normal) / along
        ok = np.isfinite(t) & (t > 0.0)
        return rays[ok], face[rays][ok], t[ok]
    tri = mesh.triangles  # (F, 3, 3)
    v0, e1, e2 = tri[:, 0], tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0]
    rows = max(1, chunk // len(tri))
    best_t = np.full(len(origins), np.inf)
    best_f = np.full(len(origins), -1)
    for lo in range(0, len(origins), rows):
        o, d = origins[lo:lo + rows, None, :], directions[lo:lo + rows, None, :]
        pv = np.cross(d, e2[None])
        det = np.sum(e1[None] * pv, axis=-1)
        ok = np.abs(det) > 1e-15
        inv = np.where(ok, 1.0 / np.where(ok, det, 1.0), 0.0)
        tv = o - v0[None]
        u = np.sum(tv * pv, axis=-1) * inv
        qv = np.cross(tv, e1[None])
        v = np.sum(d * qv, axis=-1) * inv
        t = np.sum(e2[None] * qv, axis=-1) * inv
        hit = ok & (u >= 0.0) & (v >= 0.0) & (u + v <= 1.0) & (t > 0.0)
        t = np.where(hit, t, np.inf)
        face = np.argmin(t, axis=1)
        best_t[lo:lo + rows] = t[np.arange(len(face)), face]
        best_f[lo:lo + rows] = face
    rays = np.flatnonzero(np.isfinite(best_t))
    return rays, best_f[rays], best_t[rays]


def in_both_cones(p1: np.ndarray, n1: np.ndarray, p2: np.ndarray, n2: np.ndarray, friction: float) -> np.ndarray:
    """(k,) bool: the line p1 -> p2 makes at most atan(friction) with the inward normal n1 and
    p2 -> p1 with n2 (so equal and opposite forces along it lie in both friction cones); points
    (k, 3), unit normals (k, 3). Coincident points are False."""
    line = p2 - p1
    length = np.linalg.norm(line, axis=1)
    ok = length > 1e-12 * max(float(np.max(np.abs(p1), initial=0.0)), 1.0)
    d = line / np.where(ok, length, 1.0)[:, None]
    cos_limit = 1.0 / np.sqrt(1.0 + float(friction) ** 2)
    return ok & (np.einsum("kd,kd->k", d, n1) >= cos_limit) & (np.einsum("kd,kd->k", -d, n2) >= cos_limit)


def antipodal_pairs(obj: MeshObject, count: int, friction: float, rng: np.random.Generator,
                    max_rounds: int = 50):
    """``count`` antipodal contact pairs: points (count, 2, 3) and inward normals (count, 2, 3).

    A surface point p1 with inward normal n1 is paired with the first exit of the ray from p1 along
    n1; the pair is kept when the line p1 -> p2 makes an angle of at most atan(friction) with both
    inward normals (so equal and opposite forces along it lie in both cones).
    """
    mesh = obj.mesh
    found_p, found_n = [], []
    have = 0
    scale = float(np.max(mesh.extents))
    for _ in range(max_rounds):
        batch = max(64, 4 * (count - have))
        p1, n1 = surface_contacts(obj, batch, rng)
        origins = p1 + 1e-6 * scale * n1
        rays, faces, distance = first_hits(mesh, origins, n1)
        if len(rays) == 0:
            continue
        p2 = origins[rays] + distance[:, None] * n1[rays]
        n2 = -mesh.face_normals[faces]
        ok = in_both_cones(p1[rays], n1[rays], p2, n2, friction)
        if ok.any():
            found_p.append(np.stack([p1[rays][ok], p2[ok]], axis=1))
            found_n.append(np.stack([n1[rays][ok], n2[ok]], axis=1))
            have += int(ok.sum())
        if have >= count:
            break
    if have < count:
        raise ValueError(f"found only {have} antipodal pairs of {count} on {obj.name} with friction {friction}; "
                         "raise the friction or sample surface grasps instead.")
    return np.concatenate(found_p)[:count], np.concatenate(found_n)[:count]


def antipodal_grasps(obj: MeshObject, fingers: int, count: int, friction: float = 0.5, max_force: float = 1.0,
                     min_force: float = 0.0, seed: int | None = 0) -> Grasp:
    """Antipodal-style grasps: an antipodal pair (:func:`antipodal_pairs`) plus ``fingers - 2``
    area-weighted surface contacts (batch shape (count,))."""
    fingers = require_positive_int(fingers, "fingers", minimum=2)
    count = require_positive_int(count, "count", maximum=MAX_SAMPLED_GRASPS)
    friction = require_positive_float(friction, "friction")
    rng = np.random.default_rng(require_seed(seed, allow_none=True))
    points, normals = antipodal_pairs(obj, count, friction, rng)
    if fingers > 2:
        extra_p, extra_n = surface_contacts(obj, (fingers - 2) * count, rng)
        points = np.concatenate([points, extra_p.reshape(count, fingers - 2, 3)], axis=1)
        normals = np.concatenate([normals, extra_n.reshape(count, fingers - 2, 3)], axis=1)
    return Grasp(points, normals, friction, max_force, min_force, obj.torque_scale, obj.center)


__all__ = ["antipodal_grasps", "antipodal_pairs", "surface_contacts", "surface_grasps"]
