"""Grasp maps against the cross product."""

import numpy as np
import pytest

from ellipgrasp import Grasp
from ellipgrasp.wrench import contact_wrenches, grasp_maps, rank_deficient, skew, torsion_wrenches, wrench_dimension


def test_skew_is_cross_product():
    """skew(p) @ f == p x f."""
    rng = np.random.default_rng(0)
    p, f = rng.normal(size=(2, 10, 3))
    np.testing.assert_allclose(np.einsum("bij,bj->bi", skew(p), f), np.cross(p, f), atol=1e-14)


def test_spatial_map_is_force_then_scaled_torque():
    """G_i f = [f, gamma (p - center) x f]."""
    rng = np.random.default_rng(1)
    p = rng.normal(size=(4, 3))
    n = rng.normal(size=(4, 3))
    n /= np.linalg.norm(n, axis=-1, keepdims=True)
    center = np.array([0.1, -0.2, 0.3])
    g = Grasp(p, n, 0.5, torque_scale=2.5, center=center)
    f = rng.normal(size=(4, 1, 3))
    w = contact_wrenches(g, f)[:, 0]
    np.testing.assert_allclose(w[:, :3], f[:, 0])
    np.testing.assert_allclose(w[:, 3:], 2.5 * np.cross(p - center, f[:, 0]), atol=1e-14)


def test_planar_map_uses_z_torque():
    """Planar wrench is [fx, fy, gamma (px fy - py fx)]."""
    g = Grasp([[2.0, 3.0]], [[0.0, -1.0]], 0.5, torque_scale=0.5)
    G = grasp_maps(g)[0]
    np.testing.assert_allclose(G @ [1.0, 2.0], [1.0, 2.0, 0.5 * (2.0 * 2.0 - 3.0 * 1.0)])


def test_force_space_is_identity():
    """The force-only space maps f to itself."""
    g = Grasp([[2.0, 3.0, 1.0]], [[0.0, 0.0, -1.0]], 0.5)
    np.testing.assert_array_equal(grasp_maps(g, "force")[0], np.eye(3))
    assert wrench_dimension(3, "wrench") == 6 and wrench_dimension(2, "wrench") == 3 and wrench_dimension(2, "force") == 2


def test_contact_wrenches_in_force_space_are_the_forces():
    """In force space G_i = I: the wrenches of given forces are the forces themselves (D = d = 3),
    whatever the contact positions; in wrench space the torque rows are gamma p x f."""
    g = Grasp([[1.0, 2.0, 3.0], [-1.0, 0.5, 0.0]], [[0.0, 0.0, 1.0], [1.0, 0.0, 0.0]], 0.5, torque_scale=0.5)
    forces = np.array([[[0.1, 0.2, 1.0]], [[1.0, -0.3, 0.2]]])  # (m, k=1, 3)
    np.testing.assert_array_equal(contact_wrenches(g, forces, "force"), forces)
    spatial = contact_wrenches(g, forces)
    np.testing.assert_allclose(spatial[..., 3:], 0.5 * np.cross(g.points[:, None], forces), rtol=1e-15)


def test_torsion_wrenches_are_the_scaled_normals_in_spatial_wrench_space_only():
    """[0, gamma n] per contact by default (spatial wrench space); zero in force space and in the
    plane, where a contact has no torsion."""
    normals = np.array([[[0.0, 0.0, 1.0], [0.6, 0.8, 0.0]]])
    spatial = Grasp(np.zeros((1, 2, 3)), normals, 0.5, torque_scale=2.0)
    expected = np.concatenate([np.zeros((1, 2, 3)), 2.0 * normals], axis=-1)
    np.testing.assert_array_equal(torsion_wrenches(spatial), expected)
    np.testing.assert_array_equal(torsion_wrenches(spatial, "force"), np.zeros((1, 2, 3)))
    planar = Grasp(np.zeros((1, 2, 2)), np.array([[[0.0, 1.0], [1.0, 0.0]]]), 0.5)
    np.testing.assert_array_equal(torsion_wrenches(planar), np.zeros((1, 2, 3)))
    with pytest.raises(ValueError, match="^space must be one of"):
        torsion_wrenches(spatial, "torque")


def test_rank_deficiency_is_the_rank_of_the_contacts_stacked_maps():
    """Forces at two points never make a moment about the line through them (wrench rank 5: flat);
    three contacts not on a line span all six wrenches, three on a line do not (rank 5 again). In
    force space any contact spans all forces. Batches of shape (2, 3) give the same per grasp."""
    rng = np.random.default_rng(7)
    points = rng.normal(size=(2, 3, 3, 3))
    normals = rng.normal(size=(2, 3, 3, 3))
    normals /= np.linalg.norm(normals, axis=-1, keepdims=True)
    line = points.copy()
    line[..., 2, :] = 0.3 * line[..., 0, :] + 0.7 * line[..., 1, :]  # the third contact on the first two's line
    assert not rank_deficient(Grasp(points, normals, 0.5)).any()
    assert rank_deficient(Grasp(line, normals, 0.5)).all()
    assert rank_deficient(Grasp(points[..., :2, :], normals[..., :2, :], 0.5), "wrench").all()
    assert not rank_deficient(Grasp(points[..., :2, :], normals[..., :2, :], 0.5), "force").any()
    single = Grasp(points[0, 0], normals[0, 0], 0.5)
    assert rank_deficient(single).shape == () and not rank_deficient(single)
