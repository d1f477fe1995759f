"""The ellipsoid model's ray exits (resistance._ray_exits, the numpy reference, and the compiled
kernel) on ellipsoids given directly, in closed form: a circle's chord, a tiny ellipse, a flat
segment, a centre off its flat span; the polyhedral resistance in force space; the scaling search's
floor at the minimum forces."""

import warnings

import numpy as np
import pytest

import ellipgrasp as eg
from ellipgrasp.methods._kernels.resistance import ray_exits
from ellipgrasp.methods.ellipsoid import best_scalings
from ellipgrasp.methods.resistance import FLAT_TOLERANCE, SPAN_TOLERANCE, _ray_exits
from ellipgrasp.testing import random_grasps


def _numpy(c, S, level, P):
    return _ray_exits(c, S, level, P)


def _compiled(c, S, level, P):
    return ray_exits(c, S, level, P, FLAT_TOLERANCE, SPAN_TOLERANCE)


EXITS = pytest.mark.parametrize("exits", [_numpy, _compiled], ids=["numpy", "compiled"])
AXES = np.array([[1.0, 0.0], [-1.0, 0.0], [0.0, 1.0]])


def _one(c, S):
    """(1, 1, D) centre and (1, 1, D, D) shape of a single ellipsoid."""
    return np.asarray(c, dtype=float)[None, None], np.asarray(S, dtype=float)[None, None]


@EXITS
@pytest.mark.parametrize("size", [1.0, 1e-7])
def test_circle_and_ellipse_in_closed_form(exits, size):
    """The unit circle about (0.5, 0) (level 1) is left at 1.5 along +x, 0.5 along -x and
    sqrt(1 - 0.25) along y; the ellipse x^2 + 4 y^2 <= 1 about 0 at 1, 1 and 0.5. Scaled by ``size``
    (shapes by size^2: eigenvalues 1e-14, no less full-dimensional) the exits scale with it."""
    c, S = _one([0.5 * size, 0.0], size**2 * np.eye(2))
    got = exits(c, S, 1.0, AXES[None])
    np.testing.assert_allclose(got[0], size * np.array([1.5, 0.5, np.sqrt(0.75)]), rtol=1e-12)
    c, S = _one([0.0, 0.0], size**2 * np.diag([1.0, 0.25]))
    np.testing.assert_allclose(exits(c, S, 1.0, AXES[None])[0], size * np.array([1.0, 1.0, 0.5]), rtol=1e-12)


@EXITS
def test_origin_on_the_boundary_is_not_interior(exits):
    """The unit circle about (1, 0) has the origin on its boundary: 0 in every direction, also the
    ones into the disc (a chord of length 2 along +x)."""
    c, S = _one([1.0, 0.0], np.eye(2))
    np.testing.assert_array_equal(exits(c, S, 1.0, AXES[None]), 0.0)
    c, S = _one([1.0 - 1e-6, 0.0], np.eye(2))
    assert exits(c, S, 1.0, AXES[None])[0, 0] == pytest.approx(2.0 - 1e-6, rel=1e-12)


@EXITS
def test_flat_segment_is_left_at_once_off_its_span_and_quietly(exits):
    """The segment {(x, 0, 0): |x| <= 1} (shape diag(1, 0, 0), a zero eigenvalue): along x it is left
    at 1, along y and along (1, 1, 0) / sqrt 2 at once (0); each direction on its own, and without a
    floating-point warning (the closed form's 0 / 0 off the span is masked)."""
    c, S = _one([0.0, 0.0, 0.0], np.diag([1.0, 0.0, 0.0]))
    P = np.array([[[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [np.sqrt(0.5), np.sqrt(0.5), 0.0]]])
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        got = exits(c, S, 1.0, P)
    np.testing.assert_array_equal(got, [[1.0, 0.0, 0.0]])


@EXITS
def test_centre_off_a_flat_span_by_its_own_scale(exits):
    """Grasp 0: the segment along x centred at (0, 1e-10) misses the origin (off its span by all of
    its centre's length), so the ray is 0 although the other combination, the disc of radius 100
    about (10, 10), holds it; each combination and each grasp is judged by its own centre. Grasp 1:
    the unit disc about (0.5, 0) and a disc of radius 10: the ray along +x leaves the first at 1.5."""
    c = np.array([[[0.0, 1e-10], [10.0, 10.0]], [[0.5, 0.0], [0.0, 0.0]]])
    S = np.array([[np.diag([1.0, 0.0]), 1e4 * np.eye(2)], [np.eye(2), 100.0 * np.eye(2)]])
    got = exits(c, S, 1.0, np.array([[[1.0, 0.0]], [[1.0, 0.0]]]))
    np.testing.assert_allclose(got, [[0.0], [1.5]], rtol=1e-12)


def test_polyhedral_resistance_in_force_space_in_closed_form():
    """Force space, the antipodal pair along x (t1 = y): hexagonal pyramids with a vertex along t1, so
    one finger pushes fmax along x, both fingers' friction gives 2 mu fmax along y and 2 mu fmax
    cos(pi / 6) along z (the hexagon's extent across t1)."""
    mu, fmax = 0.5, 2.0
    pair = eg.Grasp([[-0.05, 0.0, 0.0], [0.05, 0.0, 0.0]], [[1.0, 0.0, 0.0], [-1.0, 0.0, 0.0]], mu, fmax,
                    tangents=[[0.0, 1.0, 0.0], [0.0, 1.0, 0.0]])
    got = eg.resistance(pair, np.eye(3), "polyhedral", space="force", sides=6).resistance
    np.testing.assert_allclose(got, [fmax, 2 * mu * fmax, 2 * mu * fmax * np.cos(np.pi / 6)], rtol=1e-9)


@pytest.mark.parametrize("weights", ["uniform", "optimal"])
def test_scalings_keep_the_max_force_above_the_min_force(weights):
    """With large minimum forces the search would shrink some contacts further: every scaled max
    force t_i fmax_i stays at or above min_force_i (the scaled model must stay a truncated cone), the
    floor is reached, and the numpy reference and the compiled search agree."""
    count = 30 if weights == "uniform" else 8
    g = random_grasps(count, 4, seed=74).with_forces(min_force=np.tile([0.0, 3.0, 1.5, 0.5], (count, 1)))
    slow = best_scalings(g, "single", weights=weights, kernel="numpy")
    np.testing.assert_array_equal(best_scalings(g, "single", weights=weights), slow)
    assert np.all(slow * g.max_force >= g.min_force)
    assert np.sum(np.isclose(slow * g.max_force, g.min_force, rtol=1e-5) & (g.min_force > 0)) >= 5
