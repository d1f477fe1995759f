"""The sound mode: never optimistic against the exact circular cones."""

import numpy as np
import pytest

from ellipgrasp import evaluate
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
