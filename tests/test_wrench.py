"""Grasp maps against the cross product."""

import numpy as np
import pytest

from ellipgrasp import Grasp
from ellipgrasp.wrench import (
    circular_frames,
    circular_maps,
    contact_wrenches,
    grasp_maps,
    rank_deficient,
    skew,
    torsion_wrenches,
    wrench_dimension,
)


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


def test_soft_contacts_add_their_torsion_to_the_rank():
    """Two hard contacts never make a moment about their line (rank 5). Soft ones add torsion about
    their normals: normals along the line give that moment (rank 6), normals square to it do not
    (still flat). In force space torsion adds nothing and two contacts span all forces."""
    points = np.array([[-1.0, 0.0, 0.0], [1.0, 0.0, 0.0]])
    along = np.array([[1.0, 0.0, 0.0], [-1.0, 0.0, 0.0]])
    square = np.array([[0.0, 1.0, 0.0], [0.0, 0.0, 1.0]])
    assert rank_deficient(Grasp(points, along, 0.5))
    assert not rank_deficient(Grasp(points, along, 0.5, contact="soft", torsion=0.1))
    assert rank_deficient(Grasp(points, square, 0.5, contact="soft", torsion=0.1))
    assert not rank_deficient(Grasp(points, square, 0.5, contact="soft", torsion=0.1), "force")


def test_too_few_columns_are_flat_as_a_bool_array():
    """One 3-D contact has 3 force columns for 6 wrench rows: flat, answered as bools of the batch
    shape (the shortcut taken before any singular value is compared)."""
    single = rank_deficient(Grasp(np.zeros((4, 1, 3)), np.tile([0.0, 0.0, 1.0], (4, 1, 1)), 0.5))
    assert single.dtype == np.bool_ and single.shape == (4,) and single.all()


def test_the_rank_tolerance_is_relative_to_the_largest_singular_value():
    """Planar contacts at (-1, 0) and (1, 0) stack to rows [1 0 1 0], [0 1 0 1], gamma [0 -1 0 1]:
    orthogonal, with singular values sqrt(2) (twice) and sqrt(2) gamma. The grasp is flat when the
    least is at most RANK_TOLERANCE times the largest: gamma <= 1e-9 when gamma is small, and
    gamma >= 1e9 when it is large (the force rows are then the negligible ones)."""
    points, normals = np.array([[-1.0, 0.0], [1.0, 0.0]]), np.array([[1.0, 0.0], [-1.0, 0.0]])
    flat = lambda gamma: bool(rank_deficient(Grasp(points, normals, 0.5, torque_scale=gamma)))
    assert [flat(g) for g in (0.8e-9, 1.2e-9, 1.0, 0.8e9, 2e9)] == [True, False, False, False, True]


def test_wrench_dimension_names_the_space_it_refuses():
    """D is d in force space, 6 for 3-D and 3 for planar contacts in wrench space; another space is
    refused by name."""
    assert [wrench_dimension(3, "force"), wrench_dimension(2, "force"), wrench_dimension(3, "wrench"),
            wrench_dimension(2, "wrench")] == [3, 2, 6, 3]
    with pytest.raises(ValueError, match="^space must be one of 'wrench' \\| 'force'; got 'torque'"):
        wrench_dimension(3, "torque")


def _soft_pair(torsion=(0.2, 0.0)):
    """A soft contact on +x (normal -x, first tangent y) and a hard one on -x (first tangent z)."""
    return Grasp([[1.0, 0.0, 0.0], [-1.0, 0.0, 0.0]], [[-1.0, 0.0, 0.0], [1.0, 0.0, 0.0]], 0.5, 2.0,
                 torque_scale=0.5, tangents=[[0.0, 1.0, 0.0], [0.0, 0.0, 1.0]], contact="soft", torsion=list(torsion))


def test_circular_coordinates_of_soft_contacts_add_the_scaled_torsion():
    """With a soft contact the circular maps gain a fourth column (torsion / friction) gamma [0, n]
    (0 for the hard contact), the normals a zero fourth entry and the tangent rows [t1, 0], [t2, 0]
    and e_tau = (0, 0, 0, 1). In force space, or with every contact hard, they are the plain maps,
    normals and tangent rows [t1; t2] (t2 = n x t1)."""
    grasp = _soft_pair()
    maps = circular_maps(grasp)
    assert maps.shape == (2, 6, 4)
    np.testing.assert_array_equal(maps[..., :3], grasp_maps(grasp))
    np.testing.assert_allclose(maps[0, :, 3], [0, 0, 0, -0.5 * 0.2 / 0.5, 0, 0])
    np.testing.assert_array_equal(maps[1, :, 3], np.zeros(6))
    normals, rows = circular_frames(grasp)
    np.testing.assert_array_equal(normals, [[-1.0, 0, 0, 0], [1.0, 0, 0, 0]])
    np.testing.assert_allclose(rows[0], [[0, 1, 0, 0], [0, 0, -1, 0], [0, 0, 0, 1]], atol=1e-15)
    np.testing.assert_allclose(rows[1], [[0, 0, 1, 0], [0, -1, 0, 0], [0, 0, 0, 1]], atol=1e-15)
    for plain in ((grasp, "force"), (_soft_pair((0.0, 0.0)), "wrench")):
        np.testing.assert_array_equal(circular_maps(*plain), grasp_maps(*plain))
        normals, rows = circular_frames(*plain)
        np.testing.assert_array_equal(normals, plain[0].normals)
        np.testing.assert_allclose(rows, [[[0, 1, 0], [0, 0, -1]], [[0, 0, 1], [0, -1, 0]]], atol=1e-15)


def test_contact_wrenches_are_force_and_scaled_moment():
    """Forces (..., m, k, d) map to [f, gamma (p - c) x f] (spatial), [f, gamma (p - c) x f] with the
    z moment only (planar), and f alone in force space."""
    grasp = _soft_pair()
    forces = np.array([[[1.0, 2.0, 3.0]], [[0.0, 1.0, 0.0]]])  # (m=2, k=1, 3); centre (0, 0, 0)
    np.testing.assert_allclose(contact_wrenches(grasp, forces),
                               [[[1, 2, 3, 0, -0.5 * 3, 0.5 * 2]], [[0, 1, 0, 0, 0, -0.5]]])
    np.testing.assert_array_equal(contact_wrenches(grasp, forces, "force"), forces)
    planar = Grasp([[1.0, 2.0], [-1.0, 0.0]], [[-1.0, 0.0], [1.0, 0.0]], 0.5, torque_scale=2.0, center=[0.0, 1.0])
    np.testing.assert_allclose(contact_wrenches(planar, np.array([[[0.0, 1.0]], [[1.0, 0.0]]])),
                               [[[0, 1, 2.0 * 1.0]], [[1, 0, 2.0 * 1.0]]])


@pytest.mark.parametrize("function", [grasp_maps, torsion_wrenches, circular_maps, rank_deficient])
def test_every_map_names_the_space_it_refuses(function):
    with pytest.raises(ValueError, match=r"^space must be one of 'wrench' \| 'force'; got 'torque'\.$"):
        function(_soft_pair(), "torque")
