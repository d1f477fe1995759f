"""Shared helpers: seeded random grasps."""

import numpy as np
import pytest

from ellipgrasp import Grasp


def random_grasps(count, contacts, seed=0, friction=0.5, max_force=5.0, spread=0.3, torque_scale=1.0):
    """Contacts on the unit sphere with inward normals tilted at random (spatial)."""
    rng = np.random.default_rng(seed)
    p = rng.normal(size=(count, contacts, 3))
    p /= np.linalg.norm(p, axis=-1, keepdims=True)
    n = -p + spread * rng.normal(size=p.shape)
    n /= np.linalg.norm(n, axis=-1, keepdims=True)
    return Grasp(p, n, friction, max_force=max_force, torque_scale=torque_scale)


def random_rotation(rng):
    q, r = np.linalg.qr(rng.normal(size=(3, 3)))
    q = q * np.sign(np.diag(r))
    if np.linalg.det(q) < 0:
        q[:, 0] = -q[:, 0]
    return q


@pytest.fixture
def rng():
    return np.random.default_rng(1234)
