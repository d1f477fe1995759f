"""Parallel-jaw grasps on a mesh: two pads closing along an axis onto the first surface each meets.

A parallel-jaw grasp is a closing axis u, an opening (the jaws start ``max_width`` apart), the two
contacts where the pads touch the surface, their centre and width, and an approach direction
orthogonal to u. The pads are soft contacts (rubber: a torsional moment about the normal, torsion
mu_tau in length units; docs/conventions.md#soft-contacts).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ellipgrasp._validate import MAX_SAMPLED_GRASPS, require_positive_float, require_positive_int, require_seed
from ellipgrasp.grasp import Grasp
from ellipgrasp.mesh.objects import MeshObject
from ellipgrasp.mesh.sampling import first_hits, surface_contacts


@dataclass(frozen=True)
class JawGrasps:
    """A batch of parallel-jaw grasps: ``grasp`` (batch (B,), 2 soft contacts: the pad of jaw A,
    then jaw B), ``center`` (B, 3) midpoint of the contacts, ``axis`` (B, 3) unit closing direction
    of jaw A (from A towards B), ``width`` (B,) distance between the contacts, ``approach`` (B, 3)
    unit direction the gripper comes from, orthogonal to ``axis``."""

    grasp: Grasp
    center: np.ndarray
    axis: np.ndarray
    width: np.ndarray
    approach: np.ndarray

    def __getitem__(self, index) -> JawGrasps:
        return JawGrasps(self.grasp[index], self.center[index], self.axis[index], self.width[index],
                         self.approach[index])

    @property
    def size(self) -> int:
        return self.grasp.size


def close_jaws(obj: MeshObject, starts: np.ndarray, axes: np.ndarray, max_width: float):
    """Close jaws that start at ``starts`` (B, 3) (jaw A) and ``starts + max_width axes`` (jaw B),
    moving towards each other along ``axes`` (B, 3, unit). Returns the indices (k,) of the closings
    that grip, contacts (k, 2, 3), inward normals (k, 2, 3) and widths (k,).

    A closing grips when each pad's first hit enters the surface (a pad that starts inside the
    mesh meets an exit first), the pads end at least 0.1 % of the object's size apart (no grazing
    an edge), and the closing line between the
    contacts stays inside the object (its first exit from contact A is contact B: no gap, no second
    part of the mesh between the jaws).
    """
    mesh = obj.mesh
    eps = 1e-7 * float(np.max(mesh.extents))
    ends = starts + max_width * axes
    ray_a, face_a, t_a = first_hits(mesh, starts, axes)
    ray_b, face_b, t_b = first_hits(mesh, ends, -axes)
    hit_a, hit_b = np.full(len(starts), -1), np.full(len(starts), -1)
    hit_a[ray_a], hit_b[ray_b] = np.arange(len(ray_a)), np.arange(len(ray_b))
    both = np.flatnonzero((hit_a >= 0) & (hit_b >= 0))
    ia, ib = hit_a[both], hit_b[both]
    width = max_width - t_a[ia] - t_b[ib]
    outward_a, outward_b = mesh.face_normals[face_a[ia]], mesh.face_normals[face_b[ib]]
    entering = (np.einsum("kd,kd->k", outward_a, axes[both]) < 0.0) & (np.einsum("kd,kd->k", outward_b, -axes[both]) < 0.0)
    keep = entering & (width > 1e-3 * float(np.max(mesh.extents)))  # a grazing edge is no grip
    both, ia, ib, width = both[keep], ia[keep], ib[keep], width[keep]
    p_a = starts[both] + t_a[ia][:, None] * axes[both]
    p_b = ends[both] - t_b[ib][:, None] * axes[both]
    exit_ray, _, t_exit = first_hits(mesh, p_a + eps * axes[both], axes[both])  # the closing line's first exit
    exit_t = np.full(len(both), np.inf)
    exit_t[exit_ray] = t_exit
    solid = np.abs(exit_t + eps - width) <= 1e-6 * float(np.max(mesh.extents)) + 1e-9 * width
    both, ia, ib, width = both[solid], ia[solid], ib[solid], width[solid]
    points = np.stack([p_a[solid], p_b[solid]], axis=1)
    normals = np.stack([-mesh.face_normals[face_a[ia]], -mesh.face_normals[face_b[ib]]], axis=1)
    return both, points, normals, width


def _perpendicular(axes: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    """(B, 3) random unit vectors orthogonal to ``axes`` (B, 3)."""
    v = rng.normal(size=axes.shape)
    v -= np.einsum("bd,bd->b", v, axes)[:, None] * axes
    return v / np.linalg.norm(v, axis=1, keepdims=True)


def parallel_jaw_grasps(obj: MeshObject, count: int, max_width: float, friction: float = 0.5, max_force: float = 5.0,
                        torsion: float = 0.005, seed: int | np.random.Generator | None = 0, spread: float = 0.3,
                        max_rounds: int = 50) -> JawGrasps:
    """``count`` parallel-jaw grasps of ``obj`` whose jaws open at most ``max_width`` (length units).

    Each candidate closes along a surface point's inward normal tilted by up to ``spread`` (a share
    of the normal, Gaussian) from just outside that point; candidates that do not grip
    (:func:`close_jaws`) are dropped and more are drawn, at most ``max_rounds`` times. The pads are
    soft contacts with the given friction, max force and ``torsion``. ``seed``: an integer, None or a
    numpy Generator (drawn from, for a caller's stream).
    """
    count = require_positive_int(count, "count", maximum=MAX_SAMPLED_GRASPS)
    max_width = require_positive_float(max_width, "max_width", "length")
    friction = require_positive_float(friction, "friction")
    max_force = require_positive_float(max_force, "max_force")
    if not np.isfinite(torsion) or torsion < 0.0:
        raise ValueError(f"torsion must be a finite number >= 0 (length units); got {torsion!r}.")
    rng = seed if isinstance(seed, np.random.Generator) else np.random.default_rng(require_seed(seed, allow_none=True))
    parts: list[tuple] = []
    have = 0
    offset = 1e-3 * float(np.max(obj.mesh.extents))
    for _ in range(max_rounds):
        batch = max(64, 2 * (count - have))
        p, n = surface_contacts(obj, batch, rng)
        u = n + spread * rng.normal(size=n.shape)
        u /= np.linalg.norm(u, axis=1, keepdims=True)
        starts = p - offset * u
        rows, points, normals, width = close_jaws(obj, starts, u, max_width)
        if len(rows):
            parts.append((points, normals, width, u[rows]))
            have += len(rows)
        if have >= count:
            break
    if have < count:
        raise ValueError(f"found only {have} parallel-jaw grasps of {count} on {obj.name} with max_width {max_width:g}; "
                         f"the object may be wider than the jaws open ({float(np.max(obj.mesh.extents)):.3g} across).")
    points, normals, width, axes = (np.concatenate(arrays)[:count] for arrays in zip(*parts))
    grasp = Grasp(points, normals, friction, max_force, 0.0, obj.torque_scale, obj.center, contact="soft",
                  torsion=torsion)
    return JawGrasps(grasp, points.mean(axis=1), axes, width, _perpendicular(axes, rng))
