"""Directional resistance: closed forms of an antipodal pair, the exact epsilon as the minimum over
directions, the returned contact forces, homogeneity, the polyhedral sandwich between exact cones,
the ellipsoid model against a bisection on its membership test, zero on flat grasps, input checks
and the command line."""

import json

import numpy as np
import pytest

import ellipgrasp as eg
from ellipgrasp.cli import main
from ellipgrasp.methods.gws import gws_ellipsoids
from ellipgrasp.testing import random_grasps

R, MU, FMAX, GAMMA, TORSION = 0.05, 0.5, 2.0, 10.0, 0.01
POINTS = np.array([[-R, 0.0, 0.0], [R, 0.0, 0.0]])
NORMALS = np.array([[1.0, 0.0, 0.0], [-1.0, 0.0, 0.0]])
METHODS = ("exact", "ellipsoid", "polyhedral")


def _pair(contact="hard"):
    return eg.Grasp(POINTS, NORMALS, MU, FMAX, torque_scale=GAMMA, contact=contact,
                    torsion=TORSION if contact == "soft" else None)


def _unit(rng, count, D=6):
    U = rng.normal(size=(count, D))
    return U / np.linalg.norm(U, axis=1, keepdims=True)


def test_antipodal_pair_closed_forms():
    """Along the axis one finger pushes alone (max force); across it both fingers' friction (2 mu
    fmax); the torques across the axis by friction at arm R (2 R mu fmax, times the torque scale);
    the axis torque only by a soft contact's torsion (2 mu_tau fmax)."""
    expected_hard = [FMAX, 2 * MU * FMAX, 2 * MU * FMAX, 0.0, 2 * R * MU * FMAX * GAMMA, 2 * R * MU * FMAX * GAMMA]
    hard = eg.resistance(_pair(), np.eye(6), "exact")
    np.testing.assert_allclose(hard.resistance, expected_hard, rtol=1e-6, atol=1e-7)
    soft = eg.resistance(_pair("soft"), np.eye(6), "exact")
    np.testing.assert_allclose(soft.resistance[3], 2 * GAMMA * TORSION * FMAX, rtol=1e-6)
    np.testing.assert_allclose(soft.extras["torsion_moments"][3], [-TORSION * FMAX, TORSION * FMAX], rtol=1e-5)


#: The antipodal pair's norms with the share of fmax its two normal forces may each carry (both up
#: to fmax in L-infinity; fmax between them in L1).
SHARES = [("linf", 2.0), ("l1", 1.0)]


def _high_friction_pair(share):
    """The pair with friction 100 and its closed-form resistance along +e_0 .. +e_5: the axis force
    fmax, across the axis share * mu * fmax, the axis torque 0, the torques across R times that."""
    mu = 100.0
    across = share * mu * FMAX
    return (eg.Grasp(POINTS, NORMALS, mu, FMAX, torque_scale=GAMMA),
            np.array([FMAX, across, across, 0.0, R * across * GAMMA, R * across * GAMMA]))


@pytest.mark.parametrize("norm, share", SHARES)
def test_antipodal_pair_closed_forms_at_high_friction_and_in_both_norms(norm, share):
    """The same pair with friction 100, where the rays across the axis are 200 times the axis force
    (the bound on them that the cone programs are given must not cut them short): across the axis
    2 mu fmax with each finger's normal force up to fmax (L-infinity), mu fmax where the normal forces
    share fmax (L1: the best mix of the two fingers' wrench sets puts half of fmax on each), the
    torques across it R times that; the axis force fmax either way (one finger pushes alone)."""
    pair, expected = _high_friction_pair(share)
    got = eg.resistance(pair, np.concatenate([np.eye(6), -np.eye(6)]), "exact", norm=norm).resistance
    np.testing.assert_allclose(got, np.concatenate([expected, expected]), rtol=1e-6, atol=1e-6)


@pytest.mark.parametrize("norm, share", SHARES)
def test_an_undecided_cone_program_falls_back_to_the_inscribed_pyramid(monkeypatch, norm, share):
    """Where Clarabel leaves the ray's program undecided, the resistance is the 32-sided inscribed
    pyramid's (an LP): a certified lower bound, between cos(pi / 32) times the closed form (the
    pyramid holds the cone of friction mu cos(pi / 32)) and the closed form itself; the axis force,
    which friction does not carry, exactly fmax. No contact forces come with it."""
    from ellipgrasp.methods import socp_radius

    monkeypatch.setattr(socp_radius, "_socp_radius", lambda *args, **kwargs: (None, None))
    pair, expected = _high_friction_pair(share)
    closed = expected[[0, 1, 2, 4, 5]]  # the axis torque, 0, has no ray
    res = eg.resistance(pair, np.eye(6)[[0, 1, 2, 4, 5]], "exact", norm=norm)
    got = res.resistance
    assert got[0] == pytest.approx(FMAX, rel=1e-6)
    assert np.all(got >= np.cos(np.pi / 32) * closed * (1 - 1e-6)) and np.all(got <= closed * (1 + 1e-6))
    assert np.all(np.isnan(res.extras["contact_forces"]))


@pytest.mark.parametrize("method", METHODS)
def test_zero_in_every_direction_out_of_a_flat_grasps_span(method):
    rng = np.random.default_rng(0)
    leaving = np.concatenate([np.eye(6)[3:4], _unit(rng, 5)])  # the axis torque, and directions with some of it
    res = eg.resistance(_pair(), leaving, method)
    np.testing.assert_array_equal(res.resistance, 0.0)
    inside = eg.resistance(_pair(), np.eye(6)[[0, 1, 4]], method)
    assert np.all(inside.resistance > 0.1)


def _fc_grasps(contact="hard"):
    g = random_grasps(30, contacts=4, seed=11)
    if contact == "soft":
        g = eg.Grasp(g.points, g.normals, g.friction, g.max_force, torque_scale=g.torque_scale, contact="soft",
                     torsion=0.3)
    exact = eg.evaluate(g, "exact")
    keep = np.flatnonzero(exact.force_closure)[:4]
    return g[keep], exact[keep]


@pytest.mark.parametrize("contact", ["hard", "soft"])
def test_exact_epsilon_is_the_smallest_resistance(contact):
    grasp, exact = _fc_grasps(contact)
    assert grasp.size == 4
    weakest = eg.resistance(grasp, -exact.direction[:, None, :], "exact").resistance[:, 0]
    np.testing.assert_allclose(weakest, exact.quality, rtol=1e-6)
    sampled = eg.resistance(grasp, _unit(np.random.default_rng(1), 60), "exact").resistance
    assert np.all(sampled >= exact.quality[:, None] * (1 - 1e-6))


def test_exact_contact_forces_apply_the_resisted_wrench_within_their_cones():
    grasp, _ = _fc_grasps()
    U = _unit(np.random.default_rng(2), 8)
    res = eg.resistance(grasp, U, "exact")
    f = res.extras["contact_forces"]  # (B, N, m, 3)
    rel = grasp.points - grasp.center[:, None, :]
    torques = np.cross(rel[:, None], f)
    wrench = np.concatenate([f.sum(axis=2), grasp.torque_scale[:, None, None] * torques.sum(axis=2)], axis=-1)
    np.testing.assert_allclose(wrench, -res.resistance[..., None] * U, atol=1e-6)
    fn = np.einsum("bnmd,bmd->bnm", f, grasp.normals)
    ft = np.linalg.norm(f - fn[..., None] * grasp.normals[:, None], axis=-1)
    assert np.all(fn <= grasp.max_force[:, None] * (1 + 1e-6)) and np.all(fn >= -1e-6)
    assert np.all(ft <= grasp.friction[:, None] * fn + 1e-6)


@pytest.mark.parametrize("method", METHODS)
def test_positively_homogeneous_in_the_force_bounds(method):
    grasp = random_grasps(3, contacts=3, seed=5).with_forces(min_force=0.1)
    U = _unit(np.random.default_rng(3), 5)
    base = eg.resistance(grasp, U, method).resistance
    scaled = eg.resistance(grasp.with_forces(max_force=3 * grasp.max_force, min_force=0.3), U, method).resistance
    np.testing.assert_allclose(scaled, 3 * base, rtol=1e-5, atol=1e-8)


@pytest.mark.parametrize("sides, contacts", [(8, 3), (32, 4)])
def test_polyhedral_lies_between_exact_cones_of_friction_mu_cos_and_mu(sides, contacts):
    """The inscribed N-sided pyramid holds the circular cone of friction mu cos(pi / N). With 32
    sides and 4 contacts the Minkowski sum would have 33^4 > MAX_HULL_POINTS points: the LP, which
    needs no hull, still answers."""
    g = random_grasps(4, contacts=contacts, seed=8)
    U = _unit(np.random.default_rng(4), 6)
    narrow = eg.Grasp(g.points, g.normals, g.friction * np.cos(np.pi / sides), g.max_force, torque_scale=g.torque_scale)
    low, poly, high = (eg.resistance(x, U, m, **o).resistance for x, m, o in
                       ((narrow, "exact", {}), (g, "polyhedral", {"sides": sides}), (g, "exact", {})))
    assert np.all(low <= poly + 1e-6) and np.all(poly <= high + 1e-6)
    assert np.any(poly > 0)


def _inside_every_ellipsoid(grasp, w):
    """Membership of wrench points w (B, D) in the paper model's GWS, by solving with each shape."""
    c, A_inv, _ = gws_ellipsoids(grasp)
    m = grasp.contact_count
    d = w[:, None, :] - c
    e = np.einsum("bjd,bjd->bj", d, np.linalg.solve(A_inv, d[..., None])[..., 0])
    return np.all(e <= m, axis=-1)


def test_ellipsoid_resistance_is_where_the_ray_leaves_the_models_gws():
    grasp, _ = _fc_grasps()
    ev = eg.evaluate(grasp)
    grasp, ev = grasp[ev.force_closure], ev[ev.force_closure]
    U = _unit(np.random.default_rng(6), 5)
    res = eg.resistance(grasp, U, "ellipsoid").resistance
    for k in range(U.shape[0]):
        low, high = np.zeros(grasp.size), np.full(grasp.size, 100.0)
        for _ in range(60):  # bisection on the membership test alone
            mid = (low + high) / 2
            inside = _inside_every_ellipsoid(grasp, -mid[:, None] * U[k])
            low, high = np.where(inside, mid, low), np.where(inside, high, mid)
        np.testing.assert_allclose(res[:, k], low, rtol=1e-7)
    many = eg.resistance(grasp, _unit(np.random.default_rng(7), 3000), "ellipsoid").resistance
    assert np.all(many.min(axis=1) >= ev.distance * (1 - 1e-9))  # no direction is nearer than the boundary


@pytest.mark.parametrize("method", METHODS)
def test_batch_equals_loop_and_zero_behind_a_non_force_closure_gws(method):
    g = random_grasps(6, contacts=3, seed=2)
    U = _unit(np.random.default_rng(8), 3)
    batch = eg.resistance(g, U, method).resistance
    loop = np.stack([eg.resistance(g[b], U, method).resistance for b in range(g.size)])
    np.testing.assert_allclose(batch, loop, rtol=1e-9, atol=1e-12)
    if method == "exact":  # force closure iff it resists every direction; else not the one the GWS lies behind
        exact = eg.evaluate(g, "exact")
        weakest = eg.resistance(g, -exact.direction[:, None, :], "exact").resistance[:, 0]
        assert np.all(weakest[~exact.force_closure] == 0.0) and np.all(weakest[exact.force_closure] > 0.0)
        assert 0 < exact.force_closure.sum() < g.size


def test_force_and_torque_in_newtons_and_margins():
    grasp = random_grasps(2, contacts=4, seed=9)
    force, torque = np.array([[0.0, 0.0, -0.5]]), np.array([[0.01, 0.0, 0.0]])
    split = eg.resistance(grasp, force=force, torque=torque, method="exact")
    w = np.concatenate([np.broadcast_to(force, (2, 1, 3)), grasp.torque_scale[:, None, None] * torque], axis=-1)
    joined = eg.resistance(grasp, w, "exact")
    np.testing.assert_allclose(split.resistance, joined.resistance, rtol=1e-9)
    np.testing.assert_allclose(split.margin, split.resistance / np.linalg.norm(w, axis=-1), rtol=1e-12)
    np.testing.assert_array_equal(split.holds, split.margin >= 1)


def test_units_do_not_change_the_answer():
    g = random_grasps(2, contacts=4, seed=10)
    U = _unit(np.random.default_rng(5), 4)
    base = eg.resistance(g, U, "exact").resistance
    millimetres = eg.Grasp(1000 * g.points, g.normals, g.friction, 1000 * g.max_force, torque_scale=g.torque_scale / 1000,
                           center=1000 * g.center)
    np.testing.assert_allclose(eg.resistance(millimetres, U, "exact").resistance, 1000 * base, rtol=1e-6)


@pytest.mark.parametrize("kwargs, message", [
    ({"wrenches": np.zeros(6)}, "non-zero"),
    ({"wrenches": np.ones(5)}, "shape"),
    ({"wrenches": [np.nan] * 6}, "wrenches"),
    ({"wrenches": np.ones(6), "force": np.ones(3)}, "either wrenches or force and torque"),
    ({"force": np.ones(3)}, "force and torque"),
    ({"wrenches": np.ones(6), "method": "sound"}, "method must be one of"),
    ({"wrenches": np.ones(6), "method": "ellipsoid", "cone": [(0.5, 0.1, 0.4)]}, "cone must be one of"),
    ({"wrenches": np.ones((3, 2, 6))}, "broadcast"),
])
def test_bad_input_is_named(kwargs, message):
    with pytest.raises(ValueError, match=message):
        eg.resistance(_pair(), **kwargs)


def test_command_line_prints_whether_each_grasp_holds_the_wrench(capsys):
    assert main(["evaluate", "examples/grasps.json", "--resist", "0,0,-9.81,0,0,0", "--method", "exact",
                 "--format", "json"]) == 0
    out = json.loads(capsys.readouterr().out)
    grasps = dict(eg.io.read_grasps("examples/grasps.json"))
    for item in out["grasps"]:
        expected = eg.resistance(grasps[item["name"]], force=[0, 0, -9.81], torque=[0, 0, 0], method="exact")
        assert item["margin"] == pytest.approx(float(expected.margin[0]), rel=1e-9)
        assert item["holds"] == bool(expected.holds[0])
    assert main(["evaluate", "examples/grasps.json", "--resist", "0,0,-2,0,0,0"]) == 0
    assert "holds" in capsys.readouterr().out
    assert main(["evaluate", "examples/grasps.json", "--resist", "0,0,1"]) == 2
    assert "--resist must be six numbers" in capsys.readouterr().err
    assert main(["evaluate", "examples/grasps.json", "--resist", "0,0,1,0,0,0", "--method", "sound"]) == 2
    assert main(["evaluate", "examples/grasps.json", "--resist", "0,0,1,0,0,0", "--sides", "8"]) == 2
    assert "--sides is not an option of --resist" in capsys.readouterr().err


def test_compiled_ellipsoid_resistance_equals_the_numpy_reference():
    """The ray exits compiled and in numpy, on the same ellipsoids (Eq. 13 and optimal weights: the
    weights themselves differ between their two implementations by up to 1e-9, issue #16), and the
    whole option with uniform weights."""
    from ellipgrasp.methods._kernels.resistance import ray_exits
    from ellipgrasp.methods.gws import combinations, contact_terms, weighted_ellipsoids
    from ellipgrasp.methods.resistance import FLAT_TOLERANCE, SPAN_TOLERANCE, _ray_exits

    grasps = [random_grasps(40, contacts=m, seed=20 + m) for m in (3, 4)] + [_pair(), _pair("soft")]
    U = _unit(np.random.default_rng(12), 7)
    zeros = 0
    for g in grasps:
        compiled = eg.resistance(g, U, "ellipsoid").resistance
        reference = eg.resistance(g, U, "ellipsoid", kernel="numpy").resistance
        np.testing.assert_allclose(compiled, reference, rtol=1e-9, atol=1e-12)
        zeros += int(np.sum(reference == 0.0))
        flat = g.reshape(-1)
        centers, shapes = contact_terms(flat, eg.EllipsoidCone("paper"), "wrench")
        c, S, level = weighted_ellipsoids(centers, shapes, combinations(g.contact_count, 2), "optimal", "numpy")
        P = np.broadcast_to(-U, (flat.size,) + U.shape)
        np.testing.assert_allclose(ray_exits(c, S, level, P, FLAT_TOLERANCE, SPAN_TOLERANCE),
                                   _ray_exits(c, S, level, P), rtol=1e-9, atol=1e-12)
    assert zeros > 0  # flat grasps and grasps whose origin is outside are among them


def test_polyhedral_l1_resistance_is_the_ray_in_the_hull_of_all_contact_forces():
    """norm="l1": the GWS is the hull of the union of the contacts' pyramid wrench sets, so the
    resistance to u is the largest t with -t u a convex combination of {0} and every contact's edge wrenches fmax_i G_i e_ij:
    a linear program written here (HiGHS) over the combination weights."""
    from scipy.optimize import linprog

    g = random_grasps(1, contacts=4, seed=11)[0]
    U = _unit(np.random.default_rng(6), 5)
    sides = 6
    got = eg.resistance(g, U, "polyhedral", sides=sides, norm="l1").resistance
    vertices = [np.zeros(6)]
    for p, n, t1, mu, fmax in zip(g.relative_points, g.normals, g.tangents, g.friction, g.max_force):
        t1 = (t1 - (t1 @ n) * n) / np.linalg.norm(t1 - (t1 @ n) * n)
        t2 = np.cross(n, t1)
        G = np.vstack([np.eye(3), float(g.torque_scale) * np.array([[0, -p[2], p[1]], [p[2], 0, -p[0]],
                                                                      [-p[1], p[0], 0]])])
        for a in 2 * np.pi * np.arange(sides) / sides:
            vertices.append(fmax * G @ (n + mu * (np.cos(a) * t1 + np.sin(a) * t2)))
    V = np.array(vertices).T  # (6, K)
    expected = []
    for u in U:  # max t: V lam = -t u, sum lam = 1, lam >= 0
        A_eq = np.vstack([np.hstack([V, u[:, None]]), np.r_[np.ones(V.shape[1]), 0.0]])
        done = linprog(np.r_[np.zeros(V.shape[1]), -1.0], A_eq=A_eq, b_eq=np.r_[np.zeros(6), 1.0], bounds=(0, None))
        expected.append(-done.fun)
    assert max(expected) > 0
    np.testing.assert_allclose(got, expected, rtol=1e-7, atol=1e-9)


def test_holding_solver_on_an_antipodal_pair_in_closed_form():
    """Two opposed hard contacts at (+-R, 0, 0), max force 2000 N (far from 1, so the unit scaling is
    exercised): a sideways disturbance w along y is held by w / 2 at each contact, squeezed at the
    max force, so the margin is mu fmax - w / 2 and the normal forces are (fmax, fmax); a push along x
    beyond fmax - fmin (min force 1500 N) cannot be applied by the normal bounds (NaN)."""
    fmax, fmin = 2000.0, 1500.0
    from ellipgrasp.methods.resistance import holding_solver

    pair = eg.Grasp(POINTS, NORMALS, MU, fmax, fmin, torque_scale=GAMMA)
    solve = holding_solver(pair)
    margin, forces = solve(np.array([0.0, 300.0, 0.0, 0.0, 0.0, 0.0]))
    assert margin == pytest.approx(MU * fmax - 150.0, rel=1e-6)
    np.testing.assert_allclose(forces, [fmax, fmax], rtol=1e-6)
    margin, forces = solve(np.array([fmax - fmin + 100.0, 0.0, 0.0, 0.0, 0.0, 0.0]))
    assert np.isnan(margin) and forces.shape == (2,) and np.all(np.isnan(forces))
    with pytest.raises(ValueError, match=r"^grasp must be one grasp \(batch shape \(\)\); index a batch first\.$"):
        holding_solver(random_grasps(2, 3))


def test_ellipsoid_resistance_inside_a_flat_gws_span():
    """The antipodal pair's model ellipsoids are flat (no torque about the contacts' axis): along a
    direction inside their span the ray leaves each at the root of (t p - c)^T S^+ (t p - c) = m,
    solved here with the pseudo-inverse on the span (p = -u, the smallest over the four combinations);
    the numpy reference and the compiled kernel both give it."""
    from ellipgrasp.methods.gws import gws_ellipsoids

    pair = _pair()
    U = _unit(np.random.default_rng(13), 6)
    U[:, 3] = 0.0
    U /= np.linalg.norm(U, axis=1, keepdims=True)
    c, S, _ = gws_ellipsoids(pair)  # (J, 6), (J, 6, 6)
    expected = []
    for u in U:
        exits = []
        for cj, Sj in zip(c, S):
            Sp = np.linalg.pinv(Sj, rcond=1e-10, hermitian=True)
            p = -u  # (t p - c)^T Sp (t p - c) = 2: a t^2 - 2 b t + e - 2 = 0
            a, b, e = p @ Sp @ p, p @ Sp @ cj, cj @ Sp @ cj
            exits.append((b + np.sqrt(b * b - a * (e - 2.0))) / a)
        expected.append(min(exits))
    for kernel in ("numpy", "numba"):
        got = eg.resistance(pair, U, "ellipsoid", kernel=kernel).resistance
        np.testing.assert_allclose(got, expected, rtol=1e-9)
