"""The surface a planner's contacts move over: a cloud of area-weighted points with inward normals near
the convex hull, k-d trees of the points and of their unit normal wrenches, and antipodal pairs on it."""

from __future__ import annotations

import numpy as np
import trimesh
from scipy.spatial import cKDTree

from ellipgrasp.mesh.objects import MeshObject
from ellipgrasp.mesh.sampling import in_both_cones, surface_contacts


class SurfaceCloud:
    """Surface points (N, 3), inward normals (N, 3), a k-d tree of the points (``tree``), each
    point's unit normal wrench ``[n, torque_scale (p - center) x n]`` (N, 6) and a k-d tree of those
    (``wrench_tree``); ``depth`` (N,) is each point's distance inside the object's convex hull."""

    def __init__(self, obj: MeshObject, size: int, rng: np.random.Generator, reach: float | None = None):
        """``size`` points; with ``reach`` (length units) only points at most that deep inside the
        hull, drawn until there are ``size`` of them or 16 x ``size`` points have been drawn (a
        band that holds less than a 16th of the surface gives fewer points)."""
        points, normals = surface_contacts(obj, size, rng)
        depth = hull_depth(obj, points)
        if reach is not None:
            limit = reach + 1e-9 * float(np.max(obj.mesh.extents))  # points on the hull, to rounding
            parts, found, drawn = [(points, normals, depth)], int(np.sum(depth <= limit)), size
            while found < size and drawn < 16 * size:
                share = max(found, 1) / drawn
                more = int(min(16 * size - drawn, 1.1 * (size - found) / share)) + 1
                p, n = surface_contacts(obj, more, rng)
                d = hull_depth(obj, p)
                parts.append((p, n, d))
                found, drawn = found + int(np.sum(d <= limit)), drawn + more
            points, normals, depth = (np.concatenate(arrays) for arrays in zip(*parts))
            keep = np.flatnonzero(depth <= limit)[:size]
            points, normals, depth = points[keep], normals[keep], depth[keep]
        self.points, self.normals, self.depth = points, normals, depth
        self.tree = cKDTree(self.points)
        arm = self.points - obj.center
        self.wrenches = np.concatenate([self.normals, obj.torque_scale * np.cross(arm, self.normals)], axis=1)
        self.wrench_tree = cKDTree(self.wrenches)

    def __len__(self) -> int:
        return len(self.points)


def hull_depth(obj: MeshObject, points: np.ndarray) -> np.ndarray:
    """(N,) distance of each point (N, 3) inside the convex hull of ``obj``'s vertices to the
    hull's boundary (length units; 0 on the hull: the nearest facet plane)."""
    hull = obj.mesh.convex_hull
    normals, offsets = hull.face_normals, np.einsum("fd,fd->f", hull.face_normals, hull.triangles[:, 0])
    depth = np.full(len(points), np.inf)
    for lo in range(0, len(points), 4096):
        chunk = points[lo:lo + 4096]
        depth[lo:lo + 4096] = np.min(offsets - chunk @ normals.T, axis=1)
    return depth


def antipodal_partners(cloud: SurfaceCloud, friction: float, trials: int, rng: np.random.Generator) -> np.ndarray:
    """(k, 2) cloud-index pairs whose connecting line lies in both friction cones.

    ``trials`` random pairs of cloud points are tested by :func:`ellipgrasp.mesh.sampling.in_both_cones`.
    The cost does not grow with the mesh (no ray casting; for the
    first exit of the normal's ray see :func:`ellipgrasp.mesh.sampling.antipodal_pairs`).
    """
    pairs = rng.integers(0, len(cloud), size=(int(trials), 2))
    p, n = cloud.points[pairs], cloud.normals[pairs]
    return pairs[in_both_cones(p[:, 0], n[:, 0], p[:, 1], n[:, 1], friction)]


def surface_normals(obj: MeshObject, points: np.ndarray, normals: np.ndarray,
                    hull: bool = False) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The mesh's own inward normals (N, 3) at contact points (N, 3), their distance to the mesh and
    the nearest points on it (N, 3) (with ``hull``: on its convex hull, what a physics engine collides).

    Each point takes the face nearest to it (trimesh's point-triangle distance); among faces within
    1e-9 of the extent of that distance (an edge or a vertex), the one whose inward normal is closest
    to the given ``normals`` (N, 3). A grasp's normals may differ from its mesh's faces (a planner's
    smoothed cloud normals); a simulation touches the faces.
    """
    mesh = obj.mesh.convex_hull if hull else obj.mesh
    triangles = np.asarray(mesh.triangles)
    inward = -np.asarray(mesh.face_normals)
    scale = float(np.max(mesh.extents))
    found, distances, nearest = np.empty((len(points), 3)), np.empty(len(points)), np.empty((len(points), 3))
    for k, (p, n) in enumerate(zip(np.asarray(points, dtype=float), np.asarray(normals, dtype=float))):
        closest = trimesh.triangles.closest_point(triangles, np.broadcast_to(p, (len(triangles), 3)))
        distance = np.linalg.norm(closest - p, axis=1)
        near = np.flatnonzero(distance <= distance.min() + 1e-9 * scale)
        best = near[np.argmax(inward[near] @ n)]
        found[k], distances[k], nearest[k] = inward[best], distance[best], closest[best]
    return found, distances, nearest
