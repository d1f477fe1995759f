"""The sound mode: never optimistic against the exact circular cones."""

import numpy as np
import pytest

from ellipgrasp import Grasp, evaluate
from ellipgrasp.cones import resolve_cone
from ellipgrasp.methods import sound as sound_module
from ellipgrasp.methods.exact import support_function
from ellipgrasp.methods.gws import contact_terms
from ellipgrasp.methods.sound import _certificate, _psd_sqrt, wrench_radius
from ellipgrasp.testing import random_grasps
from ellipgrasp.wrench import circular_maps


@pytest.mark.parametrize("contacts", [3, 4, 5])
def test_no_false_positive_and_quality_below_exact_epsilon(contacts):
    g = random_grasps(80, contacts, seed=20 + contacts, friction=0.7)
    sound, exact = evaluate(g, "sound"), evaluate(g, "exact")
    assert not np.any(sound.force_closure & ~exact.force_closure)
    assert np.all(sound.quality <= exact.quality + 1e-9)
    if contacts >= 4:
        assert sound.force_closure.sum() > 0  # it is not vacuous


def test_inner_ellipsoids_lie_inside_the_exact_gws():
    # boundary points of both inner ellipsoids never exceed the exact support function
    g = random_grasps(10, 4, seed=30)
    ev = evaluate(g, "sound")
    centers, shapes = contact_terms(g, resolve_cone("single"))
    rng = np.random.default_rng(0)
    U = rng.normal(size=(4000, 6))
    U /= np.linalg.norm(U, axis=1, keepdims=True)
    h = support_function(g, U)  # (10, N)
    for kind in ("threshold", "sqrt"):
        t = getattr(ev, f"{kind}_scalings")
        c = np.einsum("bm,bmD->bD", t, centers[:, :, 0])
        if kind == "threshold":
            A_inv = np.einsum("bm,bmDE->bDE", t * t, shapes[:, :, 0])
        else:
            R = np.einsum("bm,bmDE->bDE", t, _psd_sqrt(shapes[:, :, 0]))
            A_inv = R @ R
        # support of the ellipsoid c + A_inv^(1/2) B: u.c + sqrt(u^T A_inv u) <= h(u)
        inner = np.einsum("nD,bD->bn", U, c) + np.sqrt(np.einsum("nD,bDE,nE->bn", U, A_inv, U))
        assert np.all(inner <= h + 1e-9)


def test_certified_ball_lies_inside_the_exact_gws():
    g = random_grasps(40, 4, seed=31, friction=0.8)
    ev = evaluate(g, "sound", inner="certificate")
    ok = ev.certificate_radius > 0.0
    assert ok.sum() >= 5
    rng = np.random.default_rng(1)
    U = rng.normal(size=(20000, 6))
    U /= np.linalg.norm(U, axis=1, keepdims=True)
    h = support_function(g[np.flatnonzero(ok)], U)  # the ball of radius r lies inside iff h(u) >= r
    assert np.all(h.min(axis=1) >= ev.certificate_radius[ok] - 1e-12)


@pytest.mark.parametrize("case", ["hard", "soft", "min_force"])
def test_compiled_scalings_equal_the_numpy_reference(case):
    """The compiled scaling searches (default kernel) find the reference's scalings, so the inner
    ellipsoids' distances agree to rounding and the verdicts are equal; the certificate's final
    weights are defined only to about 1e-8 where phi is flat in them (docs/method.md#optimal-weights),
    so its radius agrees to 1e-5 (either is certified)."""
    g = random_grasps(60, 4, seed=44)
    if case == "soft":
        g = Grasp(g.points, g.normals, 0.5, 5.0, contact="soft", torsion=0.05)
    elif case == "min_force":
        g = Grasp(g.points, g.normals, 0.5, 5.0, np.tile([0.0, 1.0, 0.5, 0.0], (60, 1)))
    fast, slow = evaluate(g, "sound"), evaluate(g, "sound", kernel="numpy")
    assert fast.options["kernel"] == "numba" and slow.options["kernel"] == "numpy"
    np.testing.assert_array_equal(fast.force_closure, slow.force_closure)
    assert 0 < np.sum(slow.force_closure) < g.size
    for kind in ("threshold", "sqrt", "certificate"):
        np.testing.assert_allclose(fast.extras[f"{kind}_scalings"], slow.extras[f"{kind}_scalings"], rtol=1e-9)
    for kind in ("threshold", "sqrt"):
        np.testing.assert_allclose(fast.extras[f"{kind}_distance"], slow.extras[f"{kind}_distance"], rtol=1e-9,
                                   atol=1e-12)
    ok = np.isfinite(slow.certificate_radius)
    np.testing.assert_array_equal(np.isfinite(fast.certificate_radius), ok)
    np.testing.assert_allclose(fast.certificate_radius[ok], slow.certificate_radius[ok], rtol=1e-5, atol=1e-9)
    np.testing.assert_allclose(fast.quality, slow.quality, rtol=1e-5, atol=1e-9)
    alone = evaluate(g[7], "sound")
    assert float(alone.quality) == pytest.approx(float(fast.quality[7]), rel=1e-12, abs=1e-12)


def test_rounding_margin_in_closed_form():
    """The reported rounding margin is 1e-6 m R_W with R_W = sum_i fmax_i sqrt(1 + mu_i^2) ||G_i||_2:
    for contacts at distance r from the centre, G_i = [I; gamma [p_i]x] has ||G_i||_2 =
    sqrt(1 + gamma^2 r^2) (G^T G = (1 + gamma^2 r^2) I - gamma^2 p p^T), so for the tetrahedral grasp
    at r = 2, gamma = 0.5, per-contact max forces and friction R_W = sqrt 2 sum_i fmax_i sqrt(1 + mu_i^2);
    in force space ||G_i|| = 1."""
    from ellipgrasp.testing import TETRAHEDRON

    fmax, mu = np.array([1.0, 2.0, 3.0, 4.0]), np.array([0.3, 0.5, 0.7, 0.9])
    g = Grasp(2.0 * TETRAHEDRON, -TETRAHEDRON, mu, fmax, torque_scale=0.5)
    radius = np.sum(fmax * np.sqrt(1 + mu**2))
    assert float(evaluate(g, "sound").rounding_margin) == pytest.approx(1e-6 * 4 * np.sqrt(2) * radius, rel=1e-12)
    assert float(evaluate(g, "sound", space="force").rounding_margin) == pytest.approx(1e-6 * 4 * radius, rel=1e-12)


def test_wrench_radius_of_one_grasp_a_batch_and_given_maps():
    """R_W = sum_i fmax_i sqrt(1 + mu_i^2) ||G_i||_2 with ||G_i|| = sqrt(1 + gamma^2 r^2) = sqrt 2 for the
    tetrahedral grasp at r = 2, gamma = 0.5 (test_rounding_margin_in_closed_form): for one grasp
    (batch shape ()) in the default wrench space and in force space (||G_i|| = 1), for a (2, 1) batch,
    and from maps passed in (twice the grasp's maps: twice the radius)."""
    from ellipgrasp.testing import TETRAHEDRON

    fmax, mu = np.array([1.0, 2.0, 3.0, 4.0]), np.array([0.3, 0.5, 0.7, 0.9])
    g = Grasp(2.0 * TETRAHEDRON, -TETRAHEDRON, mu, fmax, torque_scale=0.5)
    expected = np.sqrt(2) * np.sum(fmax * np.sqrt(1 + mu**2))
    assert float(wrench_radius(g)) == pytest.approx(expected, rel=1e-12)
    assert float(wrench_radius(g, "force")) == pytest.approx(expected / np.sqrt(2), rel=1e-12)  # ||G_i|| = 1
    batch = Grasp(np.broadcast_to(2.0 * TETRAHEDRON, (2, 1, 4, 3)), -TETRAHEDRON, mu, fmax * [[[1.0]], [[2.0]]],
                  torque_scale=0.5)
    np.testing.assert_allclose(wrench_radius(batch), [[expected], [2 * expected]], rtol=1e-12)
    assert float(wrench_radius(g, maps=2.0 * circular_maps(g))) == pytest.approx(2 * expected, rel=1e-12)


def test_psd_sqrt_in_closed_form():
    """Q diag(w) Q^T has the square root Q diag(sqrt w) Q^T (a rotation Q; a zero eigenvalue and one
    of -1e-18, rounding below zero, give 0): for one matrix and for a stack."""
    a = 0.4
    Q = np.array([[np.cos(a), -np.sin(a), 0.0], [np.sin(a), np.cos(a), 0.0], [0.0, 0.0, 1.0]])
    w = np.array([4.0, 0.0, 2.25])
    M = Q @ np.diag(w) @ Q.T
    root = Q @ np.diag(np.sqrt(w)) @ Q.T
    np.testing.assert_allclose(_psd_sqrt(M), root, atol=1e-12)
    flat = Q @ np.diag([9.0, 1.0, -1e-18]) @ Q.T
    np.testing.assert_allclose(_psd_sqrt(np.stack([M, flat])), [root, Q @ np.diag([3.0, 1.0, 0.0]) @ Q.T],
                               atol=1e-8)


def test_flat_grasp_is_not_searched_and_the_search_lowers_the_inner_value():
    """The antipodal pair's GWS is flat: its scalings stay 1 (numpy reference). On 4-contact grasps
    the search moves scalings below 1 and never raises the threshold value c(t)^T (sum t_i^2
    M_i)^-1 c(t), recomputed here from the single-ellipsoid model's terms, above its value at t = 1."""
    pair = Grasp(np.array([[-1.0, 0, 0], [1.0, 0, 0]]), np.array([[1.0, 0, 0], [-1.0, 0, 0]]), 0.5, 2.0)
    ev = evaluate(pair, "sound", kernel="numpy")
    for kind in ("threshold", "sqrt", "certificate"):
        np.testing.assert_array_equal(ev.extras[f"{kind}_scalings"], 1.0)
    g = random_grasps(12, 4, seed=44)
    t = evaluate(g, "sound", inner="threshold", kernel="numpy").threshold_scalings
    centers, shapes = contact_terms(g, resolve_cone("single"))

    def value(t):
        c = np.einsum("bm,bmD->bD", t, centers[:, :, 0])
        S = np.einsum("bm,bmDE->bDE", t * t, shapes[:, :, 0])
        return np.einsum("bD,bD->b", c, np.linalg.solve(S, c[..., None])[..., 0])

    assert np.all(value(t) <= value(np.ones_like(t)) * (1 + 1e-12))
    assert np.any(value(t) < 0.9 * value(np.ones_like(t))) and np.any(t < 1.0)


def test_certificate_never_above_the_exact_epsilon_with_min_forces():
    """With minimum forces the origin can lie outside the GWS (negative epsilon): the certificate's
    quality alone stays below the exact epsilon there too (-inf where not certified, lifted to the
    -|w0| floor), and is positive only where the exact verdict is force closure."""
    g = random_grasps(20, 4, seed=44)
    g = Grasp(g.points, g.normals, 0.5, 5.0, np.tile([0.0, 3.0, 2.5, 1.0], (20, 1)))
    ev = evaluate(g, "sound", inner="certificate", kernel="numpy")
    exact = evaluate(g, "exact", samples=2000)  # its epsilon is an upper bound of the true one
    assert 0 < np.sum(~exact.force_closure) and np.any(np.isfinite(ev.certificate_radius))
    assert np.all(ev.quality <= exact.epsilon + 1e-9)
    assert not np.any(ev.force_closure & ~exact.force_closure)


def test_kernel_option_picks_the_searches_and_weights(monkeypatch):
    """kernel="numpy" runs the numpy scaling search and weights, never the compiled ones, and the
    default the compiled ones (so the tests comparing the two compare different code);
    _certificate's own default is the numpy weights."""
    from ellipgrasp.methods._kernels import scalings

    g = random_grasps(3, 4, seed=44)

    def refuse(*args, **kwargs):
        raise AssertionError("the other implementation ran")

    with monkeypatch.context() as patch:
        patch.setattr(scalings, "compiled_scalings", refuse)
        patch.setattr(scalings, "compiled_weights", refuse)
        evaluate(g, "sound", kernel="numpy", scaling_rounds=1)
        centers, shapes = contact_terms(g, resolve_cone("single"))
        t = np.ones((3, 4))
        _certificate(t, centers[:, :, 0], shapes[:, :, 0], _psd_sqrt(shapes[:, :, 0]))
    with monkeypatch.context() as patch:
        patch.setattr(sound_module, "search_scalings", refuse)
        patch.setattr(sound_module, "optimal_weights", refuse)
        evaluate(g, "sound", scaling_rounds=1)
