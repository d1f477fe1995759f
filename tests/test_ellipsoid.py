"""The paper's method: closed forms, brute-force checks of d1, d2 and the exact distance,
invariances, batches, degenerate grasps."""

import numpy as np
import pytest
from scipy.optimize import brentq, minimize

from ellipgrasp import Grasp, ellipsoid_force_closure, evaluate, gws_ellipsoids
from ellipgrasp.cones import inscribed_ellipsoid, resolve_cone
from ellipgrasp.methods.gws import contact_terms
from ellipgrasp.studies.paper import planar_study_grasp, switching_angle
from ellipgrasp.testing import TETRAHEDRON, antipodal_grasp, random_grasps, random_rotation, tetrahedral_grasp

MU, F = 0.5, 5.0


# ---------------------------------------------------------------- closed forms
def test_antipodal_pair_force_space_single_cone():
    """Two opposed contacts, force space, one ellipsoid: centre at 0, distance 2 min(a, c)."""
    g = antipodal_grasp(1.0, MU, F)
    ev = evaluate(g, cone="single", space="force")
    _, a, c = inscribed_ellipsoid(np.array(MU), np.array(F), np.array(0.0))
    expected = 2 * min(a, c)
    assert ev.force_closure
    for value in (ev.quality, ev.d1, ev.d2, ev.distance):
        assert value == pytest.approx(expected, rel=1e-12)


def test_symmetric_three_fingers_force_space():
    """Three normals at 120 deg: semi-axes^2 9/2 (a^2 + c^2) in plane and 9 a^2 out of it."""
    angles = 2 * np.pi * np.arange(3) / 3
    p = np.stack([np.cos(angles), np.sin(angles), np.zeros(3)], -1)
    g = Grasp(p, -p, MU, F)
    _, a, c = inscribed_ellipsoid(np.array(MU), np.array(F), np.array(0.0))
    expected = np.sqrt(min(4.5 * (a * a + c * c), 9 * a * a))
    ev = evaluate(g, cone="single", space="force")
    assert ev.force_closure and ev.distance == pytest.approx(expected, rel=1e-12)
    assert ev.d1 == pytest.approx(expected, rel=1e-12) and ev.d2 == pytest.approx(expected, rel=1e-12)


def test_tetrahedral_four_fingers_force_space_is_a_ball():
    """Four tetrahedral normals: sum n n^T = 4/3 I, so the GWS is a ball of radius^2 16 (2a^2 + c^2) / 3."""
    g = tetrahedral_grasp(1.0, MU, F)
    _, a, c = inscribed_ellipsoid(np.array(MU), np.array(F), np.array(0.0))
    ev = evaluate(g, cone="single", space="force")
    assert ev.distance == pytest.approx(np.sqrt(16 * (2 * a * a + c * c) / 3), rel=1e-12)


def test_paper_2d_study_switches_at_120_degrees():
    """Figs. 7-8: the force-only verdict switches at exactly 120 degrees, with quality 0 there."""
    assert switching_angle("ellipsoid") == pytest.approx(120.0, abs=0.01)
    at = evaluate(planar_study_grasp(120.0, "ellipsoid"), space="force")
    assert abs(float(at.quality)) < 1e-9
    below = evaluate(planar_study_grasp(119.0, "ellipsoid"), space="force")
    above = evaluate(planar_study_grasp(121.0, "ellipsoid"), space="force")
    assert not below.force_closure and below.quality < 0
    assert above.force_closure and above.quality > 0


# ---------------------------------------------------------------- brute force
def _line_root(A, c, u, m):
    """Signed distance along +-u to the boundary by bracketing (no quadratic formula)."""
    f = lambda d: (d * u - c) @ A @ (d * u - c) - m
    if c @ A @ c < m:
        return -brentq(f, -1e4, 0.0, xtol=1e-14)  # the nearer root is on the -u side
    ds = np.linspace(0.0, 10 * np.linalg.norm(c), 2001)
    r = ds[:, None] * u - c
    vals = np.einsum("ki,ij,kj->k", r, A, r) - m
    k = np.flatnonzero(vals <= 0)
    if len(k) == 0:
        return None
    return -brentq(f, 0.0, ds[k[0]], xtol=1e-14)


def _brute_distance(A_inv, c, m, rng):
    """Signed distance to the boundary: support-function minimum inside, convex QP outside."""
    A = np.linalg.inv(A_inv)
    if c @ A @ c < m:
        def h(u):  # the support function over |u|, and its gradient
            n, s = np.linalg.norm(u), np.sqrt(m * u @ A_inv @ u)
            value = u @ c + s
            return value / n, (c + m * A_inv @ u / s) / n - value * u / n**3

        runs = [minimize(h, rng.normal(size=len(c)), jac=True, method="BFGS", options={"gtol": 1e-11})
                for _ in range(12)]
        return min(r.fun for r in runs)
    cons = {"type": "ineq", "fun": lambda w: m - (w - c) @ A @ (w - c)}
    r = minimize(lambda w: w @ w, c, constraints=[cons], method="SLSQP", options={"ftol": 1e-15, "maxiter": 1000})
    return -np.sqrt(r.fun)


@pytest.mark.parametrize("contacts", [3, 4])
def test_d1_d2_distance_match_brute_force(contacts):
    """Per combination: d1 and d2 by bracketing along their directions; the distance by optimisation."""
    rng = np.random.default_rng(contacts)
    g = random_grasps(4, contacts, seed=contacts)
    ev = evaluate(g)
    centers, inverse_shapes, combos = gws_ellipsoids(g)
    m = contacts
    for b in range(4):
        for j in range(len(combos)):
            A_inv, c = inverse_shapes[b, j], centers[b, j]
            A = np.linalg.inv(A_inv)
            u1 = A @ c / np.linalg.norm(A @ c)
            d1 = _line_root(A, c, u1, m)
            # confocal: (A^-1 - s I)^-1 is A2; s from the scalar equation by bracketing, written in
            # A^-1's eigenbasis (a dense solve next to the pole loses the sign on some LAPACK builds)
            mu, V = np.linalg.eigh(A_inv)
            g = V.T @ c
            s = brentq(lambda s: np.sum(g * g / (mu - s)) - m, -1e6, mu[0] * (1 - 1e-13), xtol=1e-14)
            u2 = np.linalg.solve(A_inv - s * np.eye(len(c)), c)
            d2 = _line_root(A, c, u2 / np.linalg.norm(u2), m)
            dist = _brute_distance(A_inv, c, m, rng)
            assert ev.combination_distance[b, j] == pytest.approx(dist, rel=1e-6, abs=1e-9)
            if d1 is not None:
                assert ev.combination_d1[b, j] == pytest.approx(d1, rel=1e-8, abs=1e-10)
            if d2 is not None:
                assert ev.combination_d2[b, j] == pytest.approx(d2, rel=1e-7, abs=1e-10)
            # the exact distance is the shortest: |d1|, |d2| >= |distance|, with the same sign
            for d in (ev.combination_d1[b, j], ev.combination_d2[b, j]):
                assert abs(d) >= abs(ev.combination_distance[b, j]) - 1e-9
                assert np.sign(d) == np.sign(ev.combination_distance[b, j])


def test_paper_confocal_approximation_solves_eq_31():
    """confocal='paper' gives d2 from the root of Eq. 31 (three largest eigenvalues shifted)."""
    g = random_grasps(6, 4, seed=7)
    approx = evaluate(g, confocal="paper")
    exact = evaluate(g)
    centers, inverse_shapes, _ = gws_ellipsoids(g)
    m = 4
    checked = 0
    for b in range(6):
        for j in range(16):
            mu, V = np.linalg.eigh(inverse_shapes[b, j])
            gg = V.T @ centers[b, j]
            rest = m - np.sum(gg[3:] ** 2 / mu[3:])
            if rest <= 0:
                continue
            s = brentq(lambda s: np.sum(gg[:3] ** 2 / (mu[:3] - s)) - rest, -1e6, mu[0] * (1 - 1e-13), xtol=1e-14)
            lam2 = np.concatenate([1 / (mu[:3] - s), 1 / mu[3:]])
            u = V @ (lam2 * gg)
            d2 = _line_root(np.linalg.inv(inverse_shapes[b, j]), centers[b, j], u / np.linalg.norm(u), m)
            if d2 is not None:
                assert approx.combination_d2[b, j] == pytest.approx(d2, rel=1e-7, abs=1e-10)
                checked += 1
    assert checked > 20
    np.testing.assert_allclose(approx.combination_d1, exact.combination_d1, rtol=1e-9, atol=1e-12)
    # in 3-D spaces the approximation is the exact root
    planar = evaluate(planar_study_grasp(np.linspace(100, 180, 9), "ellipsoid"), space="force", confocal="paper")
    planar_exact = evaluate(planar_study_grasp(np.linspace(100, 180, 9), "ellipsoid"), space="force")
    np.testing.assert_allclose(planar.d2, planar_exact.d2, rtol=1e-12)


def test_force_closure_is_all_inequalities():
    """The verdict is e_j < m for every combination, and the early-rejection path agrees."""
    g = random_grasps(300, 4, seed=3)
    ev = evaluate(g)
    np.testing.assert_array_equal(ev.force_closure, np.all(ev.combination_e < 4, axis=-1))
    np.testing.assert_array_equal(ellipsoid_force_closure(g), ev.force_closure)
    assert 0.1 < ev.force_closure.mean() < 0.9
    np.testing.assert_array_equal(ev.force_closure, ev.quality > 0)
    fc = ev.force_closure
    assert np.all(ev.distance[fc] <= ev.d_min[fc] + 1e-9)


def test_intersection_distance_is_min_over_combinations_inside():
    """Inside, the exact distance to the common set's boundary equals the distance found by
    sampling directions and bisecting to the first ellipsoid left."""
    g = random_grasps(40, 3, seed=11)
    ev = evaluate(g)
    b = int(np.flatnonzero(ev.force_closure)[0])
    centers, inverse_shapes, _ = gws_ellipsoids(g[b])
    A = np.linalg.inv(inverse_shapes)
    rng = np.random.default_rng(0)
    u = rng.normal(size=(200_000, 6))
    u /= np.linalg.norm(u, axis=1, keepdims=True)
    # ray exit distance from each ellipsoid, then the first one left
    a = np.einsum("bi,jik,bk->bj", u, A, u)
    bb = np.einsum("bi,jik,jk->bj", u, A, centers)
    e = np.einsum("ji,jik,jk->j", centers, A, centers)
    exit_t = (bb + np.sqrt(bb * bb - a * (e - 3))) / a
    ray = exit_t.min(axis=1).min()
    assert ev.distance[b] <= ray + 1e-9 and ray - ev.distance[b] < 0.05 * ev.distance[b]


# ---------------------------------------------------------------- invariances
def test_rotation_translation_permutation_invariance():
    """Rotating everything, moving the reference point with the points, permuting contacts."""
    g = random_grasps(30, 4, seed=5)
    base = evaluate(g)
    R = random_rotation(np.random.default_rng(9))
    rotated = Grasp(g.points @ R.T, g.normals @ R.T, MU, F, tangents=g.tangents @ R.T)
    shift = np.array([0.3, -2.0, 1.5])
    moved = Grasp(g.points + shift, g.normals, MU, F, center=shift)
    order = [2, 0, 3, 1]
    permuted = Grasp(g.points[:, order], g.normals[:, order], MU, F)
    for other in (rotated, moved, permuted):
        ev = evaluate(other)
        np.testing.assert_array_equal(ev.force_closure, base.force_closure)
        np.testing.assert_allclose(ev.quality, base.quality, rtol=1e-9, atol=1e-12)
        np.testing.assert_allclose(ev.distance, base.distance, rtol=1e-9, atol=1e-12)


def test_scaling_forces_scales_quality_and_units_cancel():
    """max_force x s scales every distance by s; length x L with torque_scale / L changes nothing."""
    g = random_grasps(20, 4, seed=6)
    base = evaluate(g)
    scaled = evaluate(Grasp(g.points, g.normals, MU, 3.0 * F))
    np.testing.assert_allclose(scaled.quality, 3.0 * base.quality, rtol=1e-9, atol=1e-12)
    units = evaluate(Grasp(g.points * 1000.0, g.normals, MU, F, torque_scale=1e-3))
    np.testing.assert_allclose(units.quality, base.quality, rtol=1e-9, atol=1e-12)


def test_batch_equals_loop():
    """A (3, 5) batch gives what 15 single calls give."""
    g = random_grasps(15, 3, seed=8).reshape(3, 5)
    ev = evaluate(g)
    assert ev.quality.shape == (3, 5) and ev.combination_d1.shape == (3, 5, 8)
    for i in range(3):
        for k in range(5):
            one = evaluate(g[i][k])
            assert one.quality.shape == ()
            assert bool(one.force_closure) == ev.force_closure[i, k]
            assert float(one.quality) == pytest.approx(ev.quality[i, k], rel=1e-12, abs=1e-14)
            assert float(one.distance) == pytest.approx(ev.distance[i, k], rel=1e-12, abs=1e-14)


# ---------------------------------------------------------------- degenerate grasps
def test_two_point_contacts_are_not_force_closure_and_quality_zero_when_in_flat_set():
    """An antipodal pair on a sphere: rank-deficient GWS containing the origin, quality exactly 0."""
    g = Grasp([[0.0, 0, 1.0], [0.0, 0, -1.0]], [[0.0, 0, -1.0], [0.0, 0, 1.0]], MU, F)
    ev = evaluate(g)
    assert not ev.force_closure
    assert float(ev.quality) == 0.0 and float(ev.distance) == 0.0


def test_degenerate_grasps_mid_batch_give_no_nan():
    """Coincident, collinear and two-contact-like grasps mid-batch: not force closure, quality <= 0."""
    good = random_grasps(1, 3, seed=2)
    p = np.array(
        [
            good.points[0],
            [[0.0, 0, 1.0]] * 3,  # coincident
            [[0.0, 0, 1.0], [0.0, 0, 0.0], [0.0, 0, -1.0]],  # collinear
            good.points[0],
        ]
    )
    n = np.array(
        [
            good.normals[0],
            [[0.0, 0, -1.0]] * 3,
            [[1.0, 0, 0], [0.0, 1.0, 0], [-1.0, 0, 0]],
            good.normals[0],
        ]
    )
    ev = evaluate(Grasp(p, n, MU, F))
    for key in ("quality", "d1", "d2", "distance"):
        assert np.all(np.isfinite(getattr(ev, key)))
    assert not ev.force_closure[1] and not ev.force_closure[2]
    assert ev.quality[1] <= 0 and ev.quality[2] <= 0
    assert ev.quality[0] == ev.quality[3]
    assert not ellipsoid_force_closure(Grasp(p, n, MU, F))[1:3].any()


def test_planar_wrench_space_runs_and_is_rotation_invariant():
    """Planar grasps in the 3-D wrench space; rotating in the plane keeps the quality."""
    angles = np.radians([0.0, 130.0, 250.0])
    p = np.stack([np.cos(angles), np.sin(angles)], -1)
    g = Grasp(p, -p, MU, F)
    ev = evaluate(g)
    th = 0.7
    R = np.array([[np.cos(th), -np.sin(th)], [np.sin(th), np.cos(th)]])
    ev2 = evaluate(Grasp(p @ R.T, -p @ R.T, MU, F))
    assert ev.force_closure and float(ev2.quality) == pytest.approx(float(ev.quality), rel=1e-10)
    assert ev.combination_e.shape == (8,)


def test_optimal_weights_decide_the_minkowski_sum_exactly():
    # one ellipsoid per contact, so one combination; the sum of the contacts' wrench ellipsoids has
    # support h(u) = u.c + sum_i |M_i^(1/2) u|, and the origin lies outside it iff some h(u) < 0
    from ellipgrasp.methods._weights import optimal_weights

    g = random_grasps(120, 4, seed=41, friction=0.7)
    uniform = evaluate(g, cone="single", kernel="numpy")
    optimal = evaluate(g, cone="single", weights="optimal")
    centers, shapes = contact_terms(g, resolve_cone("single"))
    c, M = centers[:, :, 0].sum(axis=1), shapes[:, :, 0]
    _, phi, S = optimal_weights(M, c)
    assert np.all(phi >= uniform.combination_e[:, 0] / 4 - 1e-9)  # the paper's weights are one candidate
    assert optimal.combination_e[:, 0] == pytest.approx(4 * phi, rel=1e-6)
    w, V = np.linalg.eigh(M)
    R = (V * np.sqrt(np.maximum(w, 0.0))[..., None, :]) @ np.swapaxes(V, -1, -2)

    def support(U):  # U (B, N, D) -> (B, N)
        return np.einsum("bnD,bD->bn", U, c) + np.linalg.norm(np.einsum("bmDE,bnE->bnmD", R, U), axis=-1).sum(-1)

    outside = phi > 1.0
    assert 20 < outside.sum() < 100
    # outside: the outer ellipsoid's separating direction u = -A c separates the sum too
    u = -np.linalg.solve(S, c[..., None])[..., 0]
    u /= np.linalg.norm(u, axis=-1, keepdims=True)
    assert np.all(support(u[:, None, :])[outside, 0] < 0.0)
    # inside: no sampled direction separates
    rng = np.random.default_rng(2)
    U = rng.normal(size=(1, 20000, 6))
    U /= np.linalg.norm(U, axis=-1, keepdims=True)
    assert np.all(support(np.broadcast_to(U, (120, 20000, 6))).min(axis=1)[~outside] >= 0.0)
    # the paper's uniform weights are optimistic: inside by e < m on some grasps outside the sum
    assert np.any((uniform.combination_e[:, 0] < 4) & outside)


def test_scaled_single_model_with_optimal_weights_gives_the_exact_verdict():
    # the single ellipsoid touches the cone's side along a circle, so the cones it generates are the
    # friction cones; with free per-contact scalings and exact Minkowski sums the verdict is the
    # exact circular-cone verdict (up to the search for t)
    g = random_grasps(40, 4, seed=51)
    ev = evaluate(g, cone="single", weights="optimal", scaling=True)
    exact = evaluate(g, "exact")
    assert np.mean(ev.force_closure == exact.force_closure) >= 0.95
    assert not np.any(ev.force_closure & ~exact.force_closure)
    assert np.all((ev.scalings > 0.0) & (ev.scalings <= 1.0)) and np.allclose(ev.scalings.max(axis=-1), 1.0)


def test_exact_distance_of_a_symmetric_grasp_is_rotation_invariant_and_matches_brute_force():
    """Regular-tetrahedron grasp on a sphere: the GWS centres sit at the origin up to rounding and
    A^-1 has triple eigenvalues; rotating the grasp must not change the distance (it did, from 5.32
    down to 1.14, when rounding in the repeated largest eigenvalues swamped the tiny root)."""
    t = TETRAHEDRON
    rng = np.random.default_rng(1)
    values = []
    for k in range(4):
        R = np.linalg.qr(rng.normal(size=(3, 3)))[0] if k else np.eye(3)
        w = t @ R.T
        g = Grasp(0.05 * w, -w, 0.5, 5.0, torque_scale=20.0)
        ev = evaluate(g, kernel="numpy")
        values.append(float(ev.distance))
    assert values == pytest.approx([values[0]] * 4, rel=1e-9)
    # brute force on the combination with the smallest distance: min |c + L u| over unit u
    c, A_inv, _ = gws_ellipsoids(g)
    j = int(np.argmin(ev.combination_distance))
    L = np.linalg.cholesky(4.0 * A_inv[j])

    def gap(u):  # |c + L v| with v = u / |u|, and its gradient in u
        n = np.linalg.norm(u)
        v = u / n
        p = c[j] + L @ v
        f = np.linalg.norm(p)
        q = L.T @ p / f
        return f, (q - v * (v @ q)) / n

    best = min(minimize(gap, rng.normal(size=6), jac=True, method="BFGS", options={"gtol": 1e-12}).fun
               for _ in range(20))
    assert values[-1] == pytest.approx(best, rel=1e-6)


def test_force_space_ellipsoids_are_the_force_rows_of_the_wrench_ones():
    """Each contact's grasp map is [I; gamma [p]x]: in force space (the map I) every GWS ellipsoid is
    the force block of its wrench-space one: the first three centre entries, the top-left 3x3 shape."""
    g = random_grasps(3, 3, seed=11)
    wrench_c, wrench_S, combos = gws_ellipsoids(g, space="wrench")
    force_c, force_S, force_combos = gws_ellipsoids(g, space="force")
    assert force_c.shape == (3, len(combos), 3) and force_S.shape == (3, len(combos), 3, 3)
    np.testing.assert_array_equal(force_combos, combos)
    np.testing.assert_allclose(force_c, wrench_c[..., :3], rtol=1e-12, atol=1e-15)
    np.testing.assert_allclose(force_S, wrench_S[..., :3, :3], rtol=1e-12, atol=1e-15)


def test_combinations_are_every_choice_in_lexicographic_order_up_to_the_cap():
    """combinations(m, k): the k^m rows of itertools.product, combination 0 every contact's first
    ellipsoid; 2^16 = 4^8 = 65,536 (the cap itself) accepted, 2^17 and 3^11 refused by name."""
    import itertools

    from ellipgrasp.methods.gws import combinations

    for m, k in ((1, 1), (3, 2), (2, 3), (4, 1)):
        np.testing.assert_array_equal(combinations(m, k), np.array(list(itertools.product(range(k), repeat=m))))
    assert combinations(16, 2).shape == (65_536, 16)
    assert combinations(8, 4).shape == (65_536, 8)
    for m, k in ((17, 2), (11, 3)):
        with pytest.raises(ValueError, match=rf"^cone: {m} contacts with {k} ellipsoids each give {k}\^{m} combinations; "
                           r"at most 65,536 \(use fewer contacts or cone='single'\)\.$"):
            combinations(m, k)
