"""Refined ellipsoid quality (refine=True): weakest directions and the true-cone support value."""

import numpy as np
import pytest

from ellipgrasp import Grasp, evaluate
from ellipgrasp.methods.exact import support_function
from ellipgrasp.methods.support_refine import refine_on_cones, weakest_directions
from ellipgrasp.testing import random_grasps


def _ellipsoid_support(A_inv, c, level, U):
    """h_E(u) = u.c + sqrt(level u^T A^-1 u) for directions U (N, D)."""
    return U @ c + np.sqrt(level * np.einsum("nd,de,ne->n", U, A_inv, U))


def test_weakest_direction_of_a_ball_is_against_its_centre():
    c = np.array([0.3, -0.2, 0.1])
    u = weakest_directions(np.eye(3) * 0.5, c, 2.0)  # radius 1 > |c|: the origin is inside
    assert u == pytest.approx(-c / np.linalg.norm(c))
    far = np.array([3.0, 0.0, 0.0])  # origin outside: the separating direction, h < 0
    assert weakest_directions(np.eye(3), far, 1.0) == pytest.approx([-1.0, 0.0, 0.0])


def test_weakest_direction_minimises_the_ellipsoid_support_function():
    rng = np.random.default_rng(3)
    U = rng.normal(size=(200000, 6))
    U /= np.linalg.norm(U, axis=1, keepdims=True)
    for _ in range(5):
        L = rng.normal(size=(6, 6))
        A_inv = L @ L.T + 0.05 * np.eye(6)
        c = rng.normal(size=6) * 0.8
        u = weakest_directions(A_inv, c, 4.0)
        best = _ellipsoid_support(A_inv, c, 4.0, u[None])[0]
        assert np.linalg.norm(u) == pytest.approx(1.0)
        assert best <= _ellipsoid_support(A_inv, c, 4.0, U).min() + 1e-9


def test_an_origin_on_the_boundary_gives_the_outward_normal_there():
    """The origin on the boundary (the ball |w - c| <= 1 with |c| = 1, and diag(1, 4) with
    c = (0.6, 1.6): e = 0.36 + 0.64 = 1): the support function is minimised (at 0) by the outward
    normal at the origin, -A c normalised, not by an eigen-axis (the old fallback gave the first
    axis, whose support value is 0.4 on the ball)."""
    ball_c = np.array([0.6, 0.0, 0.8])
    u = weakest_directions(np.eye(3), ball_c, 1.0)
    np.testing.assert_allclose(u, -ball_c, atol=1e-12)
    assert _ellipsoid_support(np.eye(3), ball_c, 1.0, u[None])[0] == pytest.approx(0.0, abs=1e-12)
    A_inv, c = np.diag([1.0, 4.0]), np.array([0.6, 1.6])
    normal = -np.linalg.solve(A_inv, c)
    np.testing.assert_allclose(weakest_directions(A_inv, c, 1.0), normal / np.linalg.norm(normal), atol=1e-12)
    inner = np.array([0.3, 0.0, 0.4])  # in a batch beside an origin inside: each row its own answer
    batch = weakest_directions(np.stack([np.eye(3), np.eye(3)]), np.stack([ball_c, inner]), 1.0)
    np.testing.assert_allclose(batch, [-ball_c, -inner / 0.5], atol=1e-12)


@pytest.mark.parametrize("scale", [1e-3, 1e3])
def test_weakest_directions_do_not_change_with_the_wrench_scale(scale):
    """Scaling the wrench space by t (A^-1 -> t^2 A^-1, c -> t c) scales every support value by t:
    the weakest directions stay (also for ellipsoids whose eigenvalues are all below 1)."""
    rng = np.random.default_rng(4)
    L = rng.normal(size=(5, 6, 6))
    A_inv = L @ np.swapaxes(L, 1, 2) + 0.05 * np.eye(6)
    c = rng.normal(size=(5, 6))
    u = weakest_directions(A_inv, c, 4.0)
    np.testing.assert_allclose(weakest_directions(scale**2 * A_inv, scale * c, 4.0), u, atol=1e-9)


def test_flat_ellipsoid_gives_its_null_direction_against_the_centre():
    A_inv = np.diag([0.0, 1.0, 2.0])
    u = weakest_directions(A_inv, np.array([0.5, 0.1, 0.0]), 1.0)
    assert u == pytest.approx([-1.0, 0.0, 0.0])


def test_refined_quality_is_an_upper_bound_close_to_the_exact_epsilon():
    g = random_grasps(60, 4, seed=21)
    plain = evaluate(g, "ellipsoid")
    refined = evaluate(g, "ellipsoid", refine=True)
    exact = evaluate(g, "exact")
    # rejection only: a direction with h <= 0 proves the true GWS misses the origin's neighbourhood
    assert not np.any(refined.force_closure & ~plain.force_closure)
    assert not np.any(plain.force_closure & ~refined.force_closure & exact.force_closure)
    both = refined.force_closure & exact.force_closure
    assert both.sum() >= 5
    q, e = refined.quality[both], exact.epsilon[both]
    assert np.all(q >= e - 1e-9)  # h at a unit direction: never below the minimum
    assert np.median((q - e) / e) < 0.01
    # the value is the true support function at the reported direction
    u = refined.refined_direction[both]
    assert support_function(g[both], u[:, None, :])[:, 0] == pytest.approx(q, rel=1e-12)
    assert np.all(np.isnan(refined.refined_quality[~plain.force_closure]))


def test_refined_grasp_alone_equals_its_batch_value():
    g = random_grasps(12, 3, seed=5, friction=0.7)
    batch = evaluate(g, "ellipsoid", refine=True)
    for i in range(g.size):
        one = evaluate(g[i], "ellipsoid", refine=True)
        assert float(one.quality) == pytest.approx(float(batch.quality[i]), rel=1e-12)  # same search, BLAS rounding
        assert bool(one.force_closure) == bool(batch.force_closure[i])


@pytest.mark.parametrize("case", ["hard", "soft", "min_force"])
def test_compiled_refinement_equals_the_reference(case):
    """The compiled search (default kernel) takes the reference's candidates, proposals and decisions:
    the same refined quality to rounding, the same verdicts and directions."""
    g = random_grasps(40, 4, seed=81)
    if case == "soft":
        g = Grasp(g.points, g.normals, 0.5, 5.0, contact="soft", torsion=0.05)
    elif case == "min_force":
        g = Grasp(g.points, g.normals, 0.5, 5.0, np.tile([0.0, 1.0, 0.5, 0.0], (40, 1)))
    fast, slow = evaluate(g, refine=True), evaluate(g, refine=True, kernel="numpy")
    np.testing.assert_array_equal(fast.force_closure, slow.force_closure)
    assert np.isfinite(slow.refined_quality).sum() > 5
    np.testing.assert_allclose(fast.refined_quality, slow.refined_quality, rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(fast.refined_direction, slow.refined_direction, rtol=1e-7, atol=1e-9)


def test_sampled_directions_join_a_poor_candidate_in_both_searches():
    """From one poor candidate (the same wrench axis for every grasp), the 60 seeded sampled
    directions change where the search starts: the compiled and numpy searches both take them
    (equal values and directions), and the values differ from the candidate's own search."""
    g = random_grasps(12, 4, seed=83)
    poor = np.broadcast_to(np.eye(6)[0], (12, 1, 6))
    alone = refine_on_cones(g, poor, samples=0, kernel="numpy")[0]
    value, direction, _ = refine_on_cones(g, poor, kernel="numpy")
    fast_value, fast_direction, _ = refine_on_cones(g, poor)
    np.testing.assert_allclose(fast_value, value, rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(fast_direction, direction, rtol=1e-7, atol=1e-9)
    assert np.max(np.abs(value - alone)) > 1e-3 * np.max(np.abs(value))
