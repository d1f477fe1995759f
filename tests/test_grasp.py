"""Grasp validation, broadcasting and frames."""

import re

import numpy as np
import pytest

from ellipgrasp import Grasp
from ellipgrasp.grasp import default_tangents

P3 = [[1.0, 0, 0], [-1.0, 0, 0], [0, 1.0, 0]]
N3 = [[-1.0, 0, 0], [1.0, 0, 0], [0, -1.0, 0]]


def test_broadcasts_scalars_to_batch_and_contacts():
    """Scalars and per-grasp arrays broadcast to (..., m)."""
    points = np.tile(np.array(P3), (5, 1, 1))
    g = Grasp(points, N3, friction=0.5, max_force=[1.0, 2.0, 3.0], torque_scale=np.arange(1, 6))
    assert g.batch_shape == (5,) and g.contact_count == 3 and g.dim == 3
    assert g.friction.shape == (5, 3) and g.max_force[0].tolist() == [1.0, 2.0, 3.0]
    assert g.torque_scale.tolist() == [1, 2, 3, 4, 5]
    assert not g.points.flags.writeable


def test_renormalises_nearly_unit_normals():
    """Normals within 1e-6 of unit length are rescaled to unit length."""
    g = Grasp(P3, np.array(N3) * (1 + 5e-7), 0.5)
    np.testing.assert_allclose(np.linalg.norm(g.normals, axis=-1), 1.0, rtol=0, atol=1e-15)


def test_frames_are_right_handed_with_normal_last():
    """U = [t1 t2 n] is a rotation whose last column is the normal."""
    rng = np.random.default_rng(0)
    n = rng.normal(size=(20, 4, 3))
    n /= np.linalg.norm(n, axis=-1, keepdims=True)
    g = Grasp(rng.normal(size=(20, 4, 3)), n, 0.3)
    U = g.frames
    np.testing.assert_allclose(U @ np.swapaxes(U, -1, -2), np.broadcast_to(np.eye(3), U.shape), atol=1e-12)
    np.testing.assert_allclose(np.linalg.det(U), 1.0, atol=1e-12)
    np.testing.assert_allclose(U[..., :, 2], n, atol=1e-15)


def test_default_tangent_rule_uses_least_aligned_axis():
    """n = z gives t1 = x; n = x gives t1 = y (first least-aligned axis)."""
    t = default_tangents(np.array([[0.0, 0.0, 1.0], [1.0, 0.0, 0.0]]))
    np.testing.assert_allclose(t, [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0]])


def test_given_tangents_are_projected_and_normalised():
    """A tangent with a normal component is projected onto the tangent plane."""
    g = Grasp([[0.0, 0, 0]], [[0.0, 0, 1.0]], 0.5, tangents=[[2.0, 2.0, 5.0]])
    np.testing.assert_allclose(g.tangents, [[2 ** -0.5, 2 ** -0.5, 0.0]])


def test_planar_frames_rotate_normal():
    """A planar contact's tangent is the normal turned by +90 degrees."""
    g = Grasp([[0.0, 1.0], [0.0, -1.0]], [[0.0, -1.0], [0.0, 1.0]], 0.5)
    np.testing.assert_allclose(g.tangents, [[1.0, 0.0], [-1.0, 0.0]])
    assert g.frames.shape == (2, 2, 2)


def test_center_is_subtracted():
    """relative_points = points - center."""
    g = Grasp(P3, N3, 0.5, center=[1.0, 2.0, 3.0])
    np.testing.assert_allclose(g.relative_points, np.array(P3) - [1.0, 2.0, 3.0])


def test_indexing_and_reshape_keep_values():
    """grasp[i] and reshape give the same contacts."""
    rng = np.random.default_rng(1)
    n = rng.normal(size=(6, 3, 3))
    n /= np.linalg.norm(n, axis=-1, keepdims=True)
    g = Grasp(rng.normal(size=(6, 3, 3)), n, rng.uniform(0.2, 1.0, size=(6, 3)))
    np.testing.assert_array_equal(g[4].points, g.points[4])
    np.testing.assert_array_equal(g[4].friction, g.friction[4])
    np.testing.assert_array_equal(g.reshape(2, 3).normals[1, 2], g.normals[5])
    for shaped in (g.reshape((2, 3)), g.reshape(-1, 3), g.reshape(3, 2).reshape([2, 3])):
        assert shaped.batch_shape == (2, 3)
        np.testing.assert_array_equal(shaped.friction[1, 0], g.friction[3])
        np.testing.assert_array_equal(shaped.torque_scale, np.ones((2, 3)))
    assert g.reshape(6) is g and g[:1].reshape().batch_shape == () and g[:1].reshape(()).batch_shape == ()
    np.testing.assert_array_equal(g[2:3].reshape().points, g.points[2])
    with pytest.raises(IndexError, match="^a single grasp has no batch dimension to index\\.$"):
        g[0][0]


@pytest.mark.parametrize(
    "kwargs, message",
    [
        (dict(points=[[0.0, 0, 0, 0]] * 3),
         "points must have shape (..., m, 3) or (..., m, 2); got (3, 4)."),
        (dict(points=[1.0, 2.0, 3.0]),
         "points must have shape (..., m, 3) or (..., m, 2); got (3,)."),
        (dict(normals=[[0.0, 0.0, 1.0]] * 2),
         "normals must have the same number of contacts m as points (3); got (2, 3)."),
        (dict(normals=[[0.0, 1.0]] * 3),
         "normals must have shape (..., m, 3) like points; got (3, 2)."),
        (dict(points=[[np.nan, 0, 0]] + P3[1:]),
         "points must be finite; got NaN or inf."),
        (dict(normals=[[np.inf, 0, 0]] + N3[1:]),
         "normals must be finite; got NaN or inf."),
        (dict(normals=[[0.0, 0, 0]] + N3[1:]),
         "normals must be non-zero vectors; got a zero vector."),
        (dict(normals=[[0.0, 0, 2.0]] + N3[1:]),
         "normals must be unit vectors (within 1e-06); got a length off by 1."),
        (dict(friction=0.0),
         "friction must be > 0; got a value <= 0."),
        (dict(friction=-0.5),
         "friction must be > 0; got a value <= 0."),
        (dict(friction=np.nan),
         "friction must be finite; got NaN or inf."),
        (dict(friction="abc"),
         "friction must be an array of real numbers; got strings."),
        (dict(friction=[0.5, 0.5]),
         "friction must be broadcastable to shape (..., m) = (3,); got (2,)."),
        (dict(max_force=1.0, min_force=1.0),
         "max_force must be > min_force; got max_force <= min_force."),
        (dict(min_force=-1.0),
         "min_force must be >= 0; got a negative value."),
        (dict(torque_scale=0.0),
         "torque_scale must be > 0; got a value <= 0."),
        (dict(center=[0.0, 0.0]),
         "center must have shape (..., 3); got (2,)."),
        (dict(tangents=[[1.0, 0, 0]]),
         "tangents must have shape (..., 3, 3); got (1, 3)."),
        (dict(tangents=[[-1.0, 0, 0], [1.0, 0, 0], [0, 0, 1.0]]),
         "tangents must not be parallel to normals; got a tangent along its normal."),
        (dict(points=[[[0.0, 0, 0]] * 3] * 2, normals=[[N3] * 3]),
         "normals must have a batch shape broadcastable with the others' (2,); got (1, 3) "
         "(its full shape: per-contact values end in m = 3)."),
        (dict(contact="soft"), "torsion must be given for soft contacts (mu_tau, torque per unit normal force, in length "
                               "units); got contact='soft' without torsion."),
        (dict(contact="gel"), "contact must be 'hard', 'soft' or a list of 3 of them (one per contact); got 'gel'."),
        (dict(contact=["soft", "hard"]), "contact must be 'hard', 'soft' or a list of 3 of them (one per contact); "
                                         "got ['soft', 'hard']."),
        (dict(contact=3), "contact must be 'hard', 'soft' or a list of 3 of them (one per contact); got 3."),
        (dict(torsion=0.01),
         "torsion applies to soft contacts only; got torsion > 0 with contact='hard' (use contact='soft')."),
        (dict(contact="soft", torsion=-0.1), "torsion must be >= 0 (length units); got a negative value."),
        (dict(contact="soft", torsion=np.nan), "torsion must be finite; got NaN or inf."),
        (dict(friction=2e6), "friction must be <= 1e+06 (a cone of half-angle 90 degrees to within 1e-6 rad); got 2e+06."),
        (dict(torque_scale=1e300, points=[[1e10, 0, 0], [-1.0, 0, 0], [0, 1.0, 0]]),
         "points, center and torque_scale must keep torque_scale * (points - center) within float64's range "
         "(|x| < 1.8e308); got an overflow."),
        (dict(torque_scale=1e300, contact="soft", torsion=1e10),
         "torsion and torque_scale must keep torque_scale * torsion within float64's range; got an overflow."),
        (dict(normals=[[-1.0 - 1.2e-6, 0, 0]] + N3[1:]),
         "normals must be unit vectors (within 1e-06); got a length off by 1.2e-06."),
    ],
)
def test_bad_input_names_the_argument(kwargs, message):
    """Every bad argument raises ValueError naming it and what was expected (the whole message)."""
    args = dict(points=P3, normals=N3, friction=0.5)
    args.update(kwargs)
    with pytest.raises(ValueError, match="^" + re.escape(message) + "$"):
        Grasp(**args)


def test_planar_grasp_rejects_tangents():
    """Planar contacts have one tangent; giving tangents is an error."""
    with pytest.raises(ValueError, match="^tangents must be None for planar grasps; a planar contact has one tangent\\.$"):
        Grasp([[0.0, 1.0]], [[0.0, -1.0]], 0.5, tangents=[[1.0, 0.0, 0.0]])


def test_zero_contacts_rejected():
    """A grasp needs at least one contact."""
    with pytest.raises(ValueError, match=r"^points must hold at least one contact; got shape \(0, 3\)\.$"):
        Grasp(np.zeros((0, 3)), np.zeros((0, 3)), 0.5)


@pytest.mark.parametrize("value, kind", [
    (np.array([[True, False, True]]), "booleans"),
    (np.array([[1j, 0, 0]]), "complex numbers"),
    (np.array([["a", "b", "c"]]), "strings"),
    (np.array([[b"a", b"b", b"c"]]), "bytes"),
    (np.array([["2026-01-01"] * 3], dtype="datetime64[D]"), "datetimes"),
    (np.array([[1, 2, 3]], dtype="timedelta64[s]"), "time deltas"),
    (np.zeros((1, 3), dtype=[("x", "f8")]), "raw records"),
])
def test_non_numeric_points_name_their_kind(value, kind):
    """Each non-numeric dtype is named in words (the user sees the kind, not numpy's code)."""
    with pytest.raises(ValueError, match=rf"^points must be an array of real numbers; got {kind}\.$"):
        Grasp(value, [[0.0, 0.0, 1.0]], 0.5)


def test_object_arrays_of_python_numbers_are_read_exactly():
    """An object array of Python numbers (an int beyond int64, a Fraction) becomes float64 values
    one by one; a non-number element is named by its type."""
    from fractions import Fraction

    g = Grasp(np.array([[2**70, Fraction(1, 4), 0]], dtype=object), [[0.0, 0.0, 1.0]], 0.5)
    assert g.points.dtype == np.float64 and g.points.tolist() == [[2.0**70, 0.25, 0.0]]
    with pytest.raises(ValueError, match=r"^points must be an array of real numbers; got an element of type str\.$"):
        Grasp(np.array([[1, "x", 0]], dtype=object), [[0.0, 0.0, 1.0]], 0.5)


def test_repr_names_kind_contacts_batch_and_soft_contacts():
    """repr: spatial or planar, the contact count, the batch shape and, where there are any, how many
    contacts of the batch are soft."""
    spatial = Grasp(np.zeros((3, 4, 3)) + np.arange(4)[:, None], np.tile([0.0, 0.0, 1.0], (3, 4, 1)), 0.5)
    assert repr(spatial) == "Grasp(spatial, contacts=4, batch_shape=(3,))"
    soft = Grasp([[0, 0, 1.0], [0, 0, -1.0]], [[0, 0, -1.0], [0, 0, 1.0]], 0.5, contact=["soft", "hard"],
                 torsion=[0.01, 0.0])
    assert repr(soft) == "Grasp(spatial, contacts=2, batch_shape=(), soft contacts=1)"
    planar = Grasp([[0, 1.0], [0, -1.0]], [[0, -1.0], [0, 1.0]], 0.5)
    assert repr(planar) == "Grasp(planar, contacts=2, batch_shape=())"


@pytest.mark.parametrize("soft", [False, True])
def test_with_forces_keeps_everything_but_the_force_bounds(soft):
    """Only the bounds change: points, normals, friction, torque scale, an explicit centre, explicit
    tangents (spatial) or the derived ones (planar), the contact kind and torsion stay."""
    spatial = Grasp([[1.0, 0.0, 0.0], [-1.0, 0.0, 0.0], [0.0, 1.0, 0.5]], [[-1.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, -1.0, 0.0]],
                    [0.4, 0.5, 0.6], 3.0, 0.5, torque_scale=0.7, center=[0.1, 0.2, 0.3],
                    tangents=[[0.0, 0.6, 0.8], [0.0, 0.0, 1.0], [1.0, 0.0, 0.0]],
                    contact="soft" if soft else "hard", torsion=[0.1, 0.0, 0.2] if soft else None)
    planar = Grasp([[1.0, 0.0], [-1.0, 0.0]], [[-1.0, 0.0], [1.0, 0.0]], 0.5, 2.0, center=[0.0, 0.5], torque_scale=2.0)
    for grasp in (spatial, planar):
        changed = grasp.with_forces(max_force=[4.0] * len(grasp.friction), min_force=1.0)
        np.testing.assert_array_equal(changed.max_force, 4.0)
        np.testing.assert_array_equal(changed.min_force, 1.0)
        for name in ("points", "normals", "friction", "torque_scale", "center", "tangents", "torsion"):
            np.testing.assert_array_equal(getattr(changed, name), getattr(grasp, name), err_msg=name)
        assert changed.has_soft_contacts == grasp.has_soft_contacts
        kept = grasp.with_forces()
        np.testing.assert_array_equal(kept.max_force, grasp.max_force)
        np.testing.assert_array_equal(kept.min_force, grasp.min_force)


@pytest.mark.parametrize("tangents, message", [
    ([[0.0, 1.0], [0.0, 1.0]], r"^tangents must have shape \(\.\.\., 2, 3\); got \(2, 2\)\.$"),
    ([[0.0, 1.0, 0.0]], r"^tangents must have shape \(\.\.\., 2, 3\); got \(1, 3\)\.$"),
    ([[0.0, "a", 0.0], [0.0, 1.0, 0.0]], r"^tangents must be an array of real numbers"),
    ([[0.0, np.nan, 0.0], [0.0, 1.0, 0.0]], r"^tangents must be finite"),
])
def test_bad_tangents_are_named(tangents, message):
    with pytest.raises(ValueError, match=message):
        Grasp([[0.0, 0.0, 1.0], [0.0, 0.0, -1.0]], [[0.0, 0.0, -1.0], [0.0, 0.0, 1.0]], 0.5, tangents=tangents)


def test_the_limits_themselves_are_accepted():
    """friction exactly 1e6, a normal 0.9e-6 off unit length (renormalised), torsion 0 on a hard
    contact, a zero min_force; a planar soft contact is refused by name; mixed kinds store 0 for the
    hard contacts whatever torsion says."""
    grasp = Grasp(P3, [[-1.0 - 0.9e-6, 0, 0]] + N3[1:], 1e6, torsion=0.0, min_force=0.0)
    assert float(grasp.friction[0]) == 1e6 and not grasp.has_soft_contacts
    np.testing.assert_allclose(grasp.normals[0], [-1.0, 0.0, 0.0], rtol=0, atol=1e-16)
    mixed = Grasp(P3, N3, 0.5, contact=["soft", "hard", "soft"], torsion=[0.1, 0.2, 0.3])
    np.testing.assert_array_equal(mixed.torsion, [0.1, 0.0, 0.3])
    np.testing.assert_array_equal(mixed.soft, [True, False, True])
    with pytest.raises(ValueError, match=r"^contact must be 'hard' for planar grasps; a planar contact has no torsion "
                                         r"about its normal\.$"):
        Grasp([[0, 1.0], [0, -1.0]], [[0, -1.0], [0, 1.0]], 0.5, contact="soft", torsion=0.01)


def test_default_tangents_project_the_first_least_aligned_axis():
    """t1 = normalise(e - (e . n) n) for e the axis least aligned with n, the first on ties:
    (1, 1, 1) / sqrt 3 ties all three, so e = x and t1 = (2, -1, -1) / sqrt 6; (0.6, 0.8, 0) takes z;
    (0.8, -0.6, 0.0) also z; (0, 0.6, -0.8) takes x; in batches of any shape."""
    normals = np.array([[1.0, 1.0, 1.0] / np.sqrt(3.0), [0.6, 0.8, 0.0], [0.8, -0.6, 0.0], [0.0, 0.6, -0.8]])
    expected = np.array([[2.0, -1.0, -1.0] / np.sqrt(6.0), [0, 0, 1.0], [0, 0, 1.0], [1.0, 0, 0]])
    np.testing.assert_allclose(default_tangents(normals), expected, atol=1e-15)
    np.testing.assert_allclose(default_tangents(normals.reshape(2, 2, 3)), expected.reshape(2, 2, 3), atol=1e-15)


def test_indexed_and_reshaped_grasps_hold_read_only_c_contiguous_arrays():
    """Every stored array of grasp[::2], grasp[mask], grasp[:, 1] and a reshape is C-contiguous (the
    kernels take raw buffers) and read-only, like the constructor's, and holds the indexed values."""
    rng = np.random.default_rng(4)
    n = rng.normal(size=(4, 3, 3, 3))
    n /= np.linalg.norm(n, axis=-1, keepdims=True)
    g = Grasp(rng.normal(size=(4, 3, 3, 3)), n, rng.uniform(0.2, 1.0, size=(4, 3, 3)), center=rng.normal(size=(4, 3, 3)),
              torque_scale=rng.uniform(0.5, 2.0, size=(4, 3)))
    names = ("points", "normals", "friction", "max_force", "min_force", "torque_scale", "center", "tangents", "torsion")
    mask = np.array([True, False, True, True])
    for part, index in ((g[::2], np.s_[::2]), (g[mask], mask), (g[:, 1], np.s_[:, 1]), (g.reshape(3, 4), None)):
        for name in names:
            array = getattr(part, name)
            assert array.flags.c_contiguous and not array.flags.writeable, name
            if index is not None:
                np.testing.assert_array_equal(array, getattr(g, name)[index], err_msg=name)
