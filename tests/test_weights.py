"""The optimal weights of a Minkowski sum's outer ellipsoid: Newton on the simplex, numpy and compiled,
and the ellipsoid method's weights="optimal" and scaling=True through the kernels."""

import numpy as np
import pytest

from ellipgrasp import evaluate
from ellipgrasp.cones import resolve_cone
from ellipgrasp.methods._kernels.scalings import compiled_weights
from ellipgrasp.methods._weights import FLOOR, optimal_weights
from ellipgrasp.methods.ellipsoid import best_scalings
from ellipgrasp.methods.gws import combinations, contact_terms, weighted_ellipsoids
from ellipgrasp.testing import random_grasps


def _sums(count, contacts, seed, cone="single"):
    g = random_grasps(count, contacts, seed=seed, friction=0.7)
    cone = resolve_cone(cone)
    centers, shapes = contact_terms(g, cone)
    combos, idx = combinations(contacts, cone.count), np.arange(contacts)
    c = centers[:, idx, combos].sum(axis=-2).reshape(-1, 6)
    return shapes[:, idx, combos].reshape(-1, contacts, 6, 6), c


def _phi(M, c, beta):
    S = np.einsum("bmDE,bm->bDE", M, 1.0 / beta)
    return np.einsum("bD,bD->b", c, np.linalg.solve(S, c[..., None])[..., 0])


@pytest.mark.parametrize("contacts", [3, 4, 5])
def test_the_weights_maximise_phi_on_the_floored_simplex(contacts):
    """No weights drawn at random on the simplex (floored as the iteration floors them), nor the
    paper's uniform ones, nor any vertex-leaning mixture give a larger phi."""
    M, c = _sums(40, contacts, seed=60 + contacts)
    beta, phi, S = optimal_weights(M, c)
    np.testing.assert_allclose(beta.sum(axis=1), 1.0, rtol=1e-12)
    assert np.all(beta >= FLOOR / contacts * (1 - 1e-12))
    np.testing.assert_allclose(S, np.einsum("bmDE,bm->bDE", M, 1.0 / beta), rtol=1e-12)
    rng = np.random.default_rng(contacts)
    floor = FLOOR / contacts
    for alpha in (0.2, 1.0, 5.0):
        trial = rng.dirichlet(np.full(contacts, alpha), size=(200, len(c)))
        trial = floor + (1.0 - contacts * floor) * trial
        values = np.stack([_phi(M, c, t) for t in trial])
        assert np.all(values <= phi * (1 + 1e-9))
    assert np.all(_phi(M, c, np.full_like(beta, 1.0 / contacts)) <= phi * (1 + 1e-12))


def test_the_weights_meet_the_optimality_conditions():
    """At the maximum the gradient q_i / beta_i^2 (q_i = x^T M_i x) is the same for every weight
    above the floor and no larger for a weight on it (differentiated here by central differences
    of phi, independently of the iteration's Hessian)."""
    M, c = _sums(30, 4, seed=71)
    beta, phi, _ = optimal_weights(M, c)
    h = 1e-4 * beta  # phi's derivatives grow like beta^-k: steps relative to each weight
    grad = np.stack([(_phi(M, c, beta + h * np.eye(4)[i]) - _phi(M, c, beta - h * np.eye(4)[i])) / (2 * h[:, i])
                     for i in range(4)], axis=1)
    free = beta > 1e-3  # clear of the floor (FLOOR / 4); nearer it the differences are too coarse
    assert np.any(beta <= FLOOR / 4 * (1 + 1e-12))  # some maxima lie on the floor
    for b in range(len(c)):
        level = grad[b, free[b]].mean()
        np.testing.assert_allclose(grad[b, free[b]], level, rtol=1e-5)
        assert np.all(grad[b, ~free[b]] <= level * (1 + 1e-3))


def test_compiled_weights_equal_the_reference():
    M, c = _sums(60, 4, seed=72, cone="paper")
    beta, phi, S = optimal_weights(M, c)
    fast_beta, fast_phi, fast_S = compiled_weights(M, c)
    np.testing.assert_allclose(fast_phi, phi, rtol=1e-10)
    np.testing.assert_allclose(fast_beta, beta, rtol=1e-6, atol=1e-9)  # flat maxima: see docs/method.md
    np.testing.assert_allclose(fast_S, np.einsum("bmDE,bm->bDE", M, 1.0 / fast_beta), rtol=1e-10)


@pytest.mark.parametrize("cone", ["single", "paper"])
def test_optimal_weights_through_the_kernels_equal_the_reference(cone):
    """Verdicts identical; every value within 1e-6 of the numpy reference's (the weights are
    determined only to about 1e-8 where phi is flat in them)."""
    g = random_grasps(80, 4, seed=73, friction=0.6)
    fast = evaluate(g, cone=cone, weights="optimal")
    slow = evaluate(g, cone=cone, weights="optimal", kernel="numpy")
    assert fast.options["kernel"] == "numba" and slow.options["kernel"] == "numpy"
    np.testing.assert_array_equal(fast.force_closure, slow.force_closure)
    assert 0 < np.sum(slow.force_closure) < g.size
    for key in ("quality", "d1", "d2", "distance", "combination_e", "combination_d1", "combination_distance"):
        np.testing.assert_allclose(getattr(fast, key), getattr(slow, key), rtol=1e-6, atol=1e-9)
    early = evaluate(g, cone=cone, weights="optimal", early_rejection=True)
    slow_early = evaluate(g, cone=cone, weights="optimal", early_rejection=True, kernel="numpy")
    np.testing.assert_array_equal(early.force_closure, slow_early.force_closure)
    np.testing.assert_allclose(early.quality, slow_early.quality, rtol=1e-6, atol=1e-9)


def test_the_numpy_reference_never_calls_the_compiled_weights(monkeypatch):
    """The reference is what the kernels are held to, so it must not run them: with the compiled
    weights made to fail, ``kernel="numpy"`` still answers, and equals the unpatched answer."""
    g = random_grasps(20, 4, seed=75, friction=0.6)
    expected = evaluate(g, cone="single", weights="optimal", kernel="numpy")

    def refuse(*args, **kwargs):
        raise AssertionError("the numpy reference called the compiled weights")

    monkeypatch.setattr("ellipgrasp.methods._kernels.scalings.compiled_weights", refuse)
    for early in (False, True):
        slow = evaluate(g, cone="single", weights="optimal", kernel="numpy", early_rejection=early)
        np.testing.assert_array_equal(slow.force_closure, expected.force_closure)
        if not early:
            np.testing.assert_array_equal(slow.quality, expected.quality)


@pytest.mark.parametrize("weights", ["uniform", "optimal"])
def test_the_combination_ellipsoids_through_the_kernels_equal_the_reference(weights):
    """weighted_ellipsoids with the compiled weights: the same centres, A^-1 to 1e-10 and the same
    level (1 for the optimal weights, m for Eq. 13) as with the numpy ones."""
    g = random_grasps(30, 4, seed=76, friction=0.6)
    cone = resolve_cone("single")
    centers, shapes = contact_terms(g, cone)
    combos = combinations(4, cone.count)
    c, A_inv, level = weighted_ellipsoids(centers, shapes, combos, weights)
    fast_c, fast_A_inv, fast_level = weighted_ellipsoids(centers, shapes, combos, weights, "numba")
    assert level == fast_level == (1.0 if weights == "optimal" else 4.0)
    np.testing.assert_array_equal(fast_c, c)
    np.testing.assert_allclose(fast_A_inv, A_inv, rtol=1e-10, atol=1e-12 * np.abs(A_inv).max())


@pytest.mark.parametrize("weights", ["uniform", "optimal"])
def test_compiled_scaling_search_equals_the_reference(weights):
    g = random_grasps(40, 4, seed=74)
    fast = best_scalings(g, "single", weights=weights)
    slow = best_scalings(g, "single", weights=weights, kernel="numpy")
    np.testing.assert_array_equal(fast, slow)
    assert np.any(fast < 1.0)


def test_the_accurate_preset_is_its_options():
    g = random_grasps(12, 4, seed=75)
    preset = evaluate(g, preset="accurate")
    explicit = evaluate(g, cone="single", weights="optimal", scaling=True, refine=True)
    np.testing.assert_array_equal(preset.force_closure, explicit.force_closure)
    np.testing.assert_array_equal(preset.quality, explicit.quality)
    assert preset.options["preset"] == "accurate" and preset.options["cone"] == "single"
    paper = evaluate(g, preset="paper")
    np.testing.assert_array_equal(paper.quality, evaluate(g).quality)
    with pytest.raises(ValueError, match="^preset"):
        evaluate(g, preset="accurate", refine=True)
    with pytest.raises(ValueError, match="^preset"):
        evaluate(g, preset="fast")


def test_the_weights_keep_the_leading_batch_shape():
    """Sums in a (2, 5) batch give weights (2, 5, m), phi (2, 5) and S (2, 5, D, D), row for row those
    of the flat batch."""
    M, c = _sums(10, 3, seed=5)
    beta, phi, S = optimal_weights(M.reshape(2, 5, 3, 6, 6), c.reshape(2, 5, 6))
    flat = optimal_weights(M[:10], c[:10])
    assert beta.shape == (2, 5, 3) and phi.shape == (2, 5) and S.shape == (2, 5, 6, 6)
    np.testing.assert_array_equal(beta.reshape(10, 3), flat[0])
    np.testing.assert_array_equal(phi.reshape(10), flat[1])


@pytest.mark.parametrize("contacts", [3, 4, 5])
def test_newton_reaches_rounding_in_fifteen_steps(contacts):
    """Newton's method converges fast near the maximum: 15 steps give phi to rounding (1e-12) of the
    50-step answer on these sums (measured: 10 to 12 suffice; the scaling searches allow 30 to 40),
    where 4 steps are still off by about 1 %."""
    M, c = _sums(40, contacts, seed=60 + contacts)
    phi = optimal_weights(M, c)[1]
    np.testing.assert_allclose(optimal_weights(M, c, 15)[1], phi, rtol=1e-12)
    assert np.max(np.abs(optimal_weights(M, c, 4)[1] / phi - 1.0)) > 1e-3


def test_balls_start_at_their_optimum():
    """Balls M_i = r_i^2 I sum to the ball of radius sum r: the weights r_i / sum r make the outer
    ellipsoid exact, S = (sum r)^2 I and phi = |c|^2 / (sum r)^2. start_weights gives those weights
    (radii below 1 in any units; each grasp its own), floored at FLOOR / m for a ball 1e-9 the size
    of the others and renormalised; optimal_weights keeps them."""
    from ellipgrasp.methods._weights import start_weights

    radii = np.array([[0.01, 0.02, 0.03], [3.0, 1.0, 1e-9]])
    M = radii[:, :, None, None] ** 2 * np.eye(6)
    expected = radii / radii.sum(axis=1, keepdims=True)
    expected[1, 2] = FLOOR / 3
    expected /= expected.sum(axis=1, keepdims=True)
    np.testing.assert_allclose(start_weights(M), expected, rtol=1e-12)
    c = np.array([[0.05, 0.0, 0.01, 0.0, 0.0, 0.02], [1.0, 2.0, 0.0, 0.0, 0.0, 0.0]])
    beta, phi, S = optimal_weights(M[:1], c[:1])
    np.testing.assert_allclose(beta, expected[:1], rtol=1e-9)
    assert phi[0] == pytest.approx(np.sum(c[0] ** 2) / 0.06**2, rel=1e-12)
    np.testing.assert_allclose(S[0], 0.06**2 * np.eye(6), rtol=1e-12)


@pytest.mark.parametrize("weights", ["numpy", "compiled"])
def test_a_contact_flat_along_the_centre_gets_the_floor_and_the_weights_stay_on_the_simplex(weights):
    """Planar shapes M_1 = diag(0, 1) (flat along c = (1, 0)) and balls diag(r^2, 1) for the others:
    M_1 x = 0 at every weight, so the Newton system is singular and the fixed-point step takes over.
    phi = c^T S^-1 c with S_xx = sum_{i > 1} r_i^2 / beta_i is largest for beta_1 on the floor
    FLOOR / m and the others ~ r_i on the rest: phi = (1 - FLOOR / m) / (sum r)^2, the weights
    summing to 1."""
    for radii in ([1.0], [1.0, 2.0]):
        m = len(radii) + 1
        M = np.array([[np.diag([0.0, 1.0])] + [np.diag([r**2, 1.0]) for r in radii]])
        c = np.array([[1.0, 0.0]])
        beta, phi = (optimal_weights(M, c) if weights == "numpy" else compiled_weights(M, c))[:2]
        rest = 1.0 - FLOOR / m
        np.testing.assert_allclose(beta[0], [FLOOR / m] + [rest * r / sum(radii) for r in radii], rtol=1e-9)
        assert beta[0].sum() == pytest.approx(1.0, abs=1e-14)
        assert phi[0] == pytest.approx(rest / sum(radii) ** 2, rel=1e-12)


def _best_on_faces(g, H, at):
    """max g.d + d^T H d / 2 over sum d = 0 and d_i >= 0 where ``at``, by brute force: every subset
    of the ``at`` weights held at 0, its equality-constrained stationary point (a KKT solve), the
    best feasible one."""
    m = len(g)
    best, value = None, -np.inf
    candidates = np.flatnonzero(at)
    for mask in range(2 ** len(candidates)):
        held = np.zeros(m, dtype=bool)
        held[candidates[[bool(mask >> k & 1) for k in range(len(candidates))]]] = True
        free = np.flatnonzero(~held)
        d = np.zeros(m)
        if len(free) > 1:  # one free weight or none: sum d = 0 leaves only d = 0
            K = np.zeros((len(free) + 1, len(free) + 1))
            K[:-1, :-1], K[:-1, -1], K[-1, :-1] = H[np.ix_(free, free)], 1.0, 1.0
            d[free] = np.linalg.solve(K, np.concatenate([-g[free], [0.0]]))[:-1]
        if np.all(d[at] >= -1e-12) and g @ d + d @ H @ d / 2 > value:
            best, value = d, g @ d + d @ H @ d / 2
    return best


def test_the_active_set_direction_solves_its_quadratic_program():
    """qp_direction against brute force over all faces, on 400 random concave problems of 3 to 6
    weights (H = -A A^T - 0.1 I), some weights at the floor (never all: the weights sum to 1): the
    same maximiser to 1e-9."""
    from ellipgrasp.methods._weights import qp_direction

    rng = np.random.default_rng(11)
    for m in (3, 4, 5, 6):
        A = rng.normal(size=(100, m, m))
        H = -np.einsum("bij,bkj->bik", A, A) - 0.1 * np.eye(m)
        g = rng.normal(size=(100, m))
        at = rng.random((100, m)) < 0.8
        at[np.arange(100), rng.integers(m, size=100)] = False  # weights sum to 1: never all at the floor
        d = qp_direction(g, H, at)
        expected = np.array([_best_on_faces(g[b], H[b], at[b]) for b in range(100)])
        np.testing.assert_allclose(d, expected, atol=1e-9)


def test_a_singular_system_in_a_batch_leaves_the_others_solved():
    """_solve_each on a batch with one singular matrix: the regular rows get their solutions (here
    closed forms: I x = r and 2 I x = r), the singular row NaN."""
    from ellipgrasp.methods._weights import _solve_each

    K = np.stack([np.eye(3), np.zeros((3, 3)), 2.0 * np.eye(3)])
    rhs = np.array([[1.0, 2.0, 3.0], [1.0, 1.0, 1.0], [4.0, -2.0, 6.0]])
    x = _solve_each(K, rhs)
    np.testing.assert_array_equal(x[0], [1.0, 2.0, 3.0])
    assert np.all(np.isnan(x[1]))
    np.testing.assert_array_equal(x[2], [2.0, -1.0, 3.0])


@pytest.mark.parametrize("solver", [optimal_weights, compiled_weights], ids=["numpy", "compiled"])
@pytest.mark.parametrize("scale", [1e-5, 1e5, 1e8])
def test_phi_scales_with_the_square_of_the_centre_and_the_weights_do_not_move(solver, scale):
    """phi(beta) = c^T (sum M_i / beta_i)^-1 c is quadratic in c, so the maximiser does not depend on
    c's length: centres 1e-5, 1e5 or 1e8 times as long give phi times scale^2 and the same weights
    (the iteration's tests are relative to phi; the Newton system was once scaled for phi near 1,
    and at 1e8 the compiled phi was 4 times too large)."""
    M, c = _sums(30, 4, seed=73)
    beta, phi, _ = optimal_weights(M, c)
    scaled_beta, scaled_phi, _ = solver(M, scale * c)
    np.testing.assert_allclose(scaled_phi, scale**2 * phi, rtol=1e-11)
    free = beta > 1e-3  # along weights in which phi is flat, beta agrees to about 1e-8 only
    np.testing.assert_allclose(scaled_beta[free], beta[free], rtol=1e-6)


@pytest.mark.parametrize("batch", [(3,), (1, 3)])
def test_a_singular_system_in_a_batch_takes_the_least_norm_answer_alone(batch):
    """[[2, 1], [1, 3]] x = (1, 2) gives (1/5, 3/5); the singular [[1, 1], [1, 1]] x = (2, 2) gives the
    least-norm (1, 1); [[4, 0], [0, 1]] x = (8, -1) gives (2, -1): each row as if solved alone."""
    from ellipgrasp.methods._weights import solve_symmetric

    S = np.array([[[2.0, 1.0], [1.0, 3.0]], [[1.0, 1.0], [1.0, 1.0]], [[4.0, 0.0], [0.0, 1.0]]]).reshape(batch + (2, 2))
    c = np.array([[1.0, 2.0], [2.0, 2.0], [8.0, -1.0]]).reshape(batch + (2,))
    x = solve_symmetric(S, c)
    assert x.shape == batch + (2,)
    np.testing.assert_allclose(x.reshape(3, 2), [[0.2, 0.6], [1.0, 1.0], [2.0, -1.0]], rtol=0, atol=1e-14)
