"""Hypothesis strategies for grasps: valid ones of every kind (degenerate included, magnitudes far
from 1) and broken arguments. Arrays are drawn by numpy from a drawn seed, so examples are cheap and
the structural choices (dimension, contact count, configuration, scales) still shrink."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from hypothesis import strategies as st

from ellipgrasp import Grasp

#: Configurations of the contact points (degenerate ones included on purpose).
LAYOUTS = ("sphere", "random", "collinear", "coincident", "coplanar", "antipodal")


@dataclass(frozen=True)
class GraspSpec:
    """The arguments of one drawn Grasp (kept so that a law can rebuild it transformed)."""

    points: np.ndarray
    normals: np.ndarray
    friction: np.ndarray
    max_force: np.ndarray
    min_force: np.ndarray
    torque_scale: float
    layout: str
    torsion: np.ndarray | None = None  # soft contacts' mu_tau (0 for the hard ones), None: all hard

    def grasp(self, **changes) -> Grasp:
        args = dict(points=self.points, normals=self.normals, friction=self.friction, max_force=self.max_force,
                    min_force=self.min_force, torque_scale=self.torque_scale)
        if self.torsion is not None:
            args.update(contact="soft", torsion=self.torsion)
        args.update(changes)
        return Grasp(**args)


def _layout_points(rng, layout, batch, m, dim):
    p = rng.normal(size=batch + (m, dim))
    if layout == "sphere":
        p /= np.linalg.norm(p, axis=-1, keepdims=True)
    elif layout == "collinear":
        p = p[..., :1, :] * rng.normal(size=batch + (m, 1))
    elif layout == "coincident":
        p = np.broadcast_to(p[..., :1, :], p.shape).copy()
    elif layout == "coplanar" and dim == 3:
        p[..., 2] = 0.0
    return p


@st.composite
def grasp_specs(draw, max_contacts=5, spatial_only=False, max_batch=3, force_exponent=(-100, 100),
                length_exponent=(-30, 30), layouts=LAYOUTS, min_contacts=1, soft=True):
    """Valid grasp arguments: 1 to ``max_contacts`` contacts, a batch of 0 to ``max_batch`` leading
    grasps, forces scaled by 10^k and lengths by 10^j (with torque_scale 10^-j); with ``soft``, a
    quarter of the spatial grasps have soft contacts (some of them hard, torsion 0)."""
    seed = draw(st.integers(0, 2**32 - 1))
    rng = np.random.default_rng(seed)
    dim = 3 if spatial_only else draw(st.sampled_from((3, 3, 3, 2)))
    layout = draw(st.sampled_from(layouts))
    m = 2 if layout == "antipodal" else draw(st.integers(min_contacts, max_contacts))
    batch = () if draw(st.booleans()) else (draw(st.integers(1, max_batch)),)
    force = 10.0 ** draw(st.integers(*force_exponent)) * draw(st.sampled_from((1.0, 0.37, 3.1)))
    length = 10.0 ** draw(st.integers(*length_exponent))
    if layout == "antipodal":
        axis = rng.normal(size=batch + (1, dim))
        axis /= np.linalg.norm(axis, axis=-1, keepdims=True)
        p = np.concatenate([-axis, axis], axis=-2) * 0.05
        n = -p / 0.05
    else:
        p = _layout_points(rng, layout, batch, m, dim)
        inward = -p / np.maximum(np.linalg.norm(p, axis=-1, keepdims=True), 1e-12)
        n = inward + draw(st.sampled_from((0.0, 0.3, 1.0))) * rng.normal(size=p.shape)
        bad = np.linalg.norm(n, axis=-1) < 1e-3
        n[bad] = rng.normal(size=(int(bad.sum()), dim)) + 1.0
        n /= np.linalg.norm(n, axis=-1, keepdims=True)
    friction = rng.uniform(0.05, 1.5, size=batch + (m,))
    max_force = force * rng.uniform(0.5, 2.0, size=batch + (m,))
    share = draw(st.sampled_from((0.0, 0.0, 0.2, 0.9)))
    min_force = max_force * share * rng.uniform(0.0, 1.0, size=batch + (m,))
    torsion = None
    if soft and dim == 3 and draw(st.integers(0, 3)) == 0:
        torsion = length * rng.uniform(0.0, 0.1, size=batch + (m,)) * (rng.random(batch + (m,)) < 0.7)
    return GraspSpec(p * length, n, friction, max_force, min_force, 1.0 / length, layout, torsion)
