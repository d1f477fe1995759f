"""The sound mode: never optimistic against the exact circular cones."""

import numpy as np
import pytest

from ellipgrasp import Grasp, evaluate
from ellipgrasp.cones import resolve_cone
from ellipgrasp.methods.exact import support_function
from ellipgrasp.methods.gws import contact_terms
from ellipgrasp.methods.sound import _psd_sqrt
from ellipgrasp.testing import random_grasps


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
