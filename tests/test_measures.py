"""The numpy measures every kernel is held to (methods._measures), against scalar root finding by
scipy's brentq on the defining equations, their scale laws, and batches of very different problems."""

import warnings

import numpy as np
import pytest
from scipy.optimize import brentq

from ellipgrasp.methods._measures import confocal_gap, measures, signed_distance
from ellipgrasp.methods.gws import gws_ellipsoids
from ellipgrasp.testing import random_grasps


def _gap_by_brentq(mu, g, target):
    """x = mu_0 - s > 0 with sum_k g_k^2 / (mu_k - s) = target, bracketed in log x (the sum falls
    from +inf at x = 0+ when g_0 != 0)."""
    def f(log_x):
        with np.errstate(over="ignore"):
            return np.sum(g * g / (mu - mu[0] + np.exp(log_x))) - target

    return float(np.exp(brentq(f, -700.0, 700.0, xtol=1e-15, rtol=1e-15)))


def _problems(count, seed):
    """(count, 6) ascending eigenvalues in [0.5, 5] and centres in the eigenbasis with |g_0| >= 0.1."""
    rng = np.random.default_rng(seed)
    mu = np.sort(rng.uniform(0.5, 5.0, size=(count, 6)), axis=1)
    g = rng.normal(size=(count, 6))
    g[:, 0] = np.where(np.abs(g[:, 0]) < 0.1, 0.1, g[:, 0])
    return mu, g


def test_confocal_gap_solves_its_equation():
    mu, g = _problems(20, seed=1)
    x = confocal_gap(mu, g, np.full(20, 4.0))
    expected = [_gap_by_brentq(mu[b], g[b], 4.0) for b in range(20)]
    np.testing.assert_allclose(x, expected, rtol=1e-12)


@pytest.mark.parametrize("scale", [1e-6, 1e6])
def test_confocal_gap_scales_with_the_eigenvalues(scale):
    """mu -> t mu and g -> sqrt(t) g leave the equation in s / t: the gap scales by t; also where the
    two smallest eigenvalues are 1e-13 apart (relative), which counts as one bottom eigenvalue."""
    mu, g = _problems(12, seed=2)
    mu[:6, 1] = mu[:6, 0] * (1 + 1e-13)
    x = confocal_gap(mu, g, np.full(12, 4.0))
    scaled = confocal_gap(scale * mu, np.sqrt(scale) * g, np.full(12, 4.0))
    np.testing.assert_allclose(scaled, scale * x, rtol=1e-12)


def test_confocal_gap_of_a_batch_is_each_problem_alone():
    """Problems a million times apart in one batch: each row's bracket is its own."""
    mu, g = _problems(8, seed=3)
    g[::2] *= 1e6
    g[1::2] *= 1e-6
    x = confocal_gap(mu, g, np.full(8, 4.0))
    alone = [confocal_gap(mu[b:b + 1], g[b:b + 1], np.array([4.0]))[0] for b in range(8)]
    np.testing.assert_allclose(x, alone, rtol=1e-13)
    np.testing.assert_allclose(x, [_gap_by_brentq(mu[b], g[b], 4.0) for b in range(8)], rtol=1e-12)


def test_confocal_gap_with_the_centre_at_the_origin_is_zero_without_warnings():
    """g = 0: no root on the branch (the sum is 0 < target), the limit x = 0, and no floating-point
    warning reaches the caller from the divisions by the zero sum."""
    mu, _ = _problems(3, seed=4)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        x = confocal_gap(mu, np.zeros_like(mu), np.full(3, 4.0))
    np.testing.assert_array_equal(x, 0.0)


def test_confocal_gap_of_a_rounding_level_component_along_the_shortest_axis():
    """g_0 = 1e-155 (its square near the bottom of the float range): x = g_0^2 / (target - f0) with
    f0 = sum_{k>0} g_k^2 / (mu_k - mu_0), to first order in x (about 1e-311 here, so exact to the
    subnormal's digits), and no overflow warning from the terms g_k^2 / x on the way."""
    mu = np.array([[1.0, 2.0, 3.0, 4.0, 5.0, 6.0]])
    g = np.array([[1e-155, 1.0, 1.0, 0.5, 0.2, 0.1]])
    f0 = np.sum(g[0, 1:] ** 2 / (mu[0, 1:] - mu[0, 0]))
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        x = confocal_gap(mu, g, np.array([4.0]))
    np.testing.assert_allclose(x, 1e-310 / (4.0 - f0), rtol=1e-9)


@pytest.mark.parametrize("scale", [1e-4, 1e4])
def test_measures_scale_with_the_wrench_space(scale):
    """Every wrench scaled by t (centres t c, shapes t^2 A^-1): e and the flat flags stay, d1, d2, the
    exact distance and the rejection margin scale by t (the tangency test compares the line's
    discriminant with its own b^2, so it holds at any scale)."""
    centers, inverse_shapes, _ = gws_ellipsoids(random_grasps(6, 4, seed=5))
    ref = measures(inverse_shapes, centers, 4, "exact")
    out = measures(scale**2 * inverse_shapes, scale * centers, 4, "exact")
    np.testing.assert_allclose(out[0], ref[0], rtol=1e-9)
    for value, expected in zip(out[1:4], ref[1:4]):
        np.testing.assert_allclose(value, scale * expected, rtol=1e-8, atol=1e-12 * scale)
    np.testing.assert_array_equal(out[4], ref[4])
    np.testing.assert_allclose(out[5], scale * ref[5], rtol=1e-8)


def test_the_paper_confocal_root_of_one_combination_is_its_root_in_a_batch():
    """confocal="paper" (Eq. 31) applies in the 6-D wrench space whatever the number of combinations:
    each combination alone gives the d2 it gets among all 16."""
    centers, inverse_shapes, _ = gws_ellipsoids(random_grasps(4, 4, seed=6))
    together = measures(inverse_shapes, centers, 4, "paper")[2]
    exact = measures(inverse_shapes, centers, 4, "exact")[2]
    assert np.max(np.abs(together - exact)) > 1e-6  # the approximation is not the exact root here
    for j in (0, 7, 15):
        alone = measures(inverse_shapes[:, j:j + 1], centers[:, j:j + 1], 4, "paper")[2]
        np.testing.assert_allclose(alone[:, 0], together[:, j], rtol=1e-12)


def test_a_flat_ellipsoid_reports_e_inside_its_span_and_infinity_off_it():
    """A^-1 = Q diag(2, 1, 1, 1, 1, 0) Q^T spans five axes. A centre in the span has
    e = c^T (A^-1)^+ c (here 0.5 x 0.3^2 < m: the origin is in the flat solid ellipsoid, signed
    distance 0); one with 0.5 off the span has e = inf and the signed distance -0.5 (the origin's
    distance to the span, the in-span part being inside). d1 and d2 are the signed distance, and
    the grasp fails; no floating-point warning on the way."""
    Q = np.linalg.qr(np.random.default_rng(7).normal(size=(6, 6)))[0]
    A_inv = Q @ np.diag([2.0, 1.0, 1.0, 1.0, 1.0, 0.0]) @ Q.T
    c_in = Q @ np.array([0.3, 0.0, 0.0, 0.0, 0.0, 0.0])
    c_off = Q @ np.array([0.3, 0.0, 0.0, 0.0, 0.0, 0.5])
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        e, d1, d2, signed, flat, margin = measures(np.stack([A_inv, A_inv])[:, None],
                                                   np.stack([c_in, c_off])[:, None], 4, "exact")
    assert flat.tolist() == [[True], [True]]
    assert e[0, 0] == pytest.approx(0.09 / 2.0, rel=1e-9) and e[1, 0] == np.inf
    np.testing.assert_allclose(signed[:, 0], [0.0, -0.5], atol=1e-9)
    np.testing.assert_array_equal(d1, signed)
    np.testing.assert_array_equal(d2, signed)
    np.testing.assert_array_equal(margin, signed)  # a flat combination's rejection margin is its distance


def _exit_along(A_inv, c, n, m):
    """d > 0 with (d n - c)^T A (d n - c) = m for a unit n, from an origin inside (closed form): the
    distance to the boundary along n."""
    A = np.linalg.inv(A_inv)
    a, b, e = n @ A @ n, n @ A @ c, c @ A @ c
    assert e < m
    return (b + np.sqrt(b * b - a * (e - m))) / a


def test_d2_of_a_centre_off_the_shortest_axis_runs_along_that_axis():
    """A^-1 = diag(1, ..., 6) and c orthogonal to its first axis, close in (the confocal sum
    0.04 / 1 stays below m, so Eq. 30 has no root on its branch): d2 is measured along the first
    axis, the limit of the confocal normal, and no 0 / 0 warning reaches the caller; with a component
    0.5 along that axis and exactly 1 along the second, d2 runs along the confocal normal
    -(A^-1 - s I)^-1 c, s from brentq (both origins inside: d2 > 0 is the way out)."""
    A_inv = np.diag([1.0, 2.0, 3.0, 4.0, 5.0, 6.0])
    off = np.array([0.0, 0.2, 0.0, 0.0, 0.0, 0.0])
    on = np.array([0.5, 1.0, 0.0, 0.0, 0.0, 0.0])
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        d2 = measures(np.stack([A_inv, A_inv])[:, None], np.stack([off, on])[:, None], 4, "exact")[2][:, 0]
    assert d2[0] == pytest.approx(_exit_along(A_inv, off, np.eye(6)[0], 4), rel=1e-12)  # either way along it
    mu = np.diag(A_inv)
    s = mu[0] - _gap_by_brentq(mu, on, 4.0)
    normal = on / (mu - s)  # the confocal ellipsoid's normal at the origin points to -normal outwards
    assert d2[1] == pytest.approx(_exit_along(A_inv, on, -normal / np.linalg.norm(normal), 4), rel=1e-10)


def test_paper_d2_with_exact_zero_and_unit_components():
    """confocal="paper" on A^-1 = diag(1, ..., 6) and c = (0.5, 1, 0, 0.3, 0, 0), whose eigenbasis
    components include exact zeros and an exact 1: Eq. 31 shifts the three smallest eigenvalues only,
    sum_{k<3} g_k^2 / (mu_k - s) = m - sum_{k>=3} g_k^2 / mu_k (s by brentq), and d2 runs along
    -(g_k / (mu_k - s) for k < 3, g_k / mu_k after)."""
    mu = np.arange(1.0, 7.0)
    c = np.array([0.5, 1.0, 0.0, 0.3, 0.0, 0.0])
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        d2 = measures(np.diag(mu)[None, None], c[None, None], 4, "paper")[2][0, 0]
    keep = 4.0 - np.sum(c[3:] ** 2 / mu[3:])
    s = mu[0] - _gap_by_brentq(mu[:3], c[:3], keep)
    normal = np.concatenate([c[:3] / (mu[:3] - s), c[3:] / mu[3:]])
    assert d2 == pytest.approx(_exit_along(np.diag(mu), c, -normal / np.linalg.norm(normal), 4), rel=1e-10)


def test_a_centre_at_the_origin_is_measured_along_the_shortest_axis():
    """c = 0: every line through the centre; d1, d2 and the exact distance are the shortest
    semi-axis sqrt(m mu_min) (A^-1's smallest eigenvalue mu_min), without a division warning."""
    Q = np.linalg.qr(np.random.default_rng(8).normal(size=(6, 6)))[0]
    A_inv = Q @ np.diag([0.5, 1.0, 2.0, 3.0, 4.0, 5.0]) @ Q.T
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        _, d1, d2, signed, _, margin = measures(A_inv[None, None], np.zeros((1, 1, 6)), 4, "exact")
    np.testing.assert_allclose([d1[0, 0], d2[0, 0], signed[0, 0]], np.sqrt(4 * 0.5), rtol=1e-12)
    assert margin[0, 0] == np.inf  # -(e - m) / (2 |A c|) with e = 0 and A c = 0


def test_signed_distance_of_a_batch_of_balls():
    """Balls A^-1 = r^2 I at level 1 in a (2, 3) batch: the signed distance r - |c|, positive inside."""
    rng = np.random.default_rng(9)
    r = rng.uniform(0.5, 2.0, size=(2, 3))
    c = rng.normal(size=(2, 3, 6))
    A_inv = r[..., None, None] ** 2 * np.eye(6)
    np.testing.assert_allclose(signed_distance(A_inv, c), r - np.linalg.norm(c, axis=-1), rtol=1e-12)
