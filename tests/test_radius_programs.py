"""The cone programs behind the exact verdict and the resistance, against answers computed here:
the cross-polytope radius of brute-force hulls (a polytope {a.x + b <= 0} holds +-r e_k for every k
iff r <= -b / |a|_inf for every facet), linear programs over pyramid edges written out, and closed
forms of an antipodal pair (socp_radius, polyhedral_lp.lp_ray_length)."""

import itertools

import numpy as np
import pytest
from scipy.optimize import linprog
from scipy.spatial import ConvexHull

from ellipgrasp import Grasp
from ellipgrasp.methods._support import contact_data
from ellipgrasp.methods.polyhedral_lp import lp_ray_length
from ellipgrasp.methods.socp_radius import _pyramid_radius, exact_radius, margin_forces

GAMMA = 0.7


def _planar_grasp():
    """Three planar contacts with tilted normals, per-contact friction and force bounds (two minimum
    forces), radius below 1."""
    points = np.array([[1.0, 0.2], [-0.8, 0.5], [0.1, -1.0]])
    normals = -points / np.linalg.norm(points, axis=1, keepdims=True) + [[0.0, 0.1], [0.1, 0.0], [0.05, 0.0]]
    normals /= np.linalg.norm(normals, axis=1, keepdims=True)
    return Grasp(points, normals, [0.3, 0.5, 0.4], [0.6, 0.9, 0.7], [0.1, 0.0, 0.2], torque_scale=GAMMA)


def _planar_sets(grasp):
    """Each contact's wrench quadrilateral: [f; gamma p x f] at the ends of the cone's two edges."""
    sets = []
    for p, n, mu, fx, fn in zip(grasp.relative_points, grasp.normals, grasp.friction, grasp.max_force,
                                grasp.min_force):
        t = np.array([-n[1], n[0]])
        G = np.array([[1.0, 0.0], [0.0, 1.0], [-GAMMA * p[1], GAMMA * p[0]]])
        edges = [n + mu * t, n - mu * t]
        forces = ([fn * e for e in edges] if fn > 0 else [np.zeros(2)]) + [fx * e for e in edges]
        sets.append([G @ f for f in forces])
    return sets


def _cross_radius(points):
    """Largest r with every +-r e_k in conv(points) (the origin inside): min over qhull's facets of
    -b / |a|_inf."""
    equations = ConvexHull(points).equations
    return float(np.min(-equations[:, -1] / np.max(np.abs(equations[:, :-1]), axis=1)))


def _data(grasp):
    return tuple(x[0] for x in contact_data(grasp, "wrench"))


def test_planar_pyramid_radius_is_the_hulls_cross_polytope_radius():
    """A planar cone is exactly its two edges, so the pyramid LP's radius is exact: the Minkowski
    sum's hull (L-infinity) and the hull of the union (L1, min forces included: conv of the union of
    the truncated cones), built here; the SOCP radius of exact_radius agrees for both norms. The
    grasp and its mirror image (y -> -y), so that each cone edge binds in one of them."""
    grasp = _planar_grasp()
    mirror = Grasp(grasp.points * [1.0, -1.0], grasp.normals * [1.0, -1.0], grasp.friction, grasp.max_force,
                   grasp.min_force, torque_scale=GAMMA)
    for g in (grasp, mirror):
        sets = _planar_sets(g)
        linf = _cross_radius(np.array([np.sum(combo, axis=0) for combo in itertools.product(*sets)]))
        l1 = _cross_radius(np.array([v for s in sets for v in s]))
        assert 0.1 < l1 < linf < 1.0
        assert _pyramid_radius(*_data(g), "linf") == pytest.approx(linf, rel=1e-9)
        assert _pyramid_radius(*_data(g), "l1") == pytest.approx(l1, rel=1e-9)
        assert float(exact_radius(g)) == pytest.approx(linf, rel=1e-7)
        assert float(exact_radius(g, "l1")) == pytest.approx(l1, rel=1e-7)


def test_pyramid_radius_is_zero_where_the_origin_is_outside():
    """One contact with a minimum force pushes only: no cross-polytope about the origin (its LP is
    infeasible), radius 0 from both programs."""
    one = Grasp([[0.0, 0.0]], [[1.0, 0.0]], 0.5, 2.0, 0.5)
    assert _pyramid_radius(*_data(one), "linf") == 0.0
    assert float(exact_radius(one)) == 0.0


@pytest.mark.parametrize("argument, value", [("norm", "l2"), ("space", "torque")])
def test_exact_radius_names_a_bad_choice(argument, value):
    with pytest.raises(ValueError, match=f"^{argument} must be one of"):
        exact_radius(_planar_grasp(), **{argument: value})


def test_soft_pair_pyramid_is_the_inscribed_cube():
    """Soft contacts: the pyramid is the cube inscribed in the ball |(f_t1, f_t2, tau')| <= mu f_n
    (half side mu f_n / sqrt 3, faces along t1 = y, t2 and the torsion). For the antipodal pair along
    x the weakest axis is the twist about x, 2 gamma mu_tau fmax / sqrt 3 (the exact cone: without
    the sqrt 3; the other axes, fmax, 2 mu fmax / sqrt 3 and 2 gamma R mu fmax / sqrt 3, are larger)."""
    R, mu, fmax, gamma, torsion = 0.05, 0.5, 2.0, 10.0, 0.01
    pair = Grasp([[-R, 0.0, 0.0], [R, 0.0, 0.0]], [[1.0, 0.0, 0.0], [-1.0, 0.0, 0.0]], mu, fmax, torque_scale=gamma,
                 contact="soft", torsion=torsion, tangents=[[0.0, 1.0, 0.0], [0.0, 1.0, 0.0]])
    twist = 2 * gamma * torsion * fmax
    assert twist / np.sqrt(3) < min(fmax, 2 * mu * fmax, 2 * gamma * R * mu * fmax) / np.sqrt(3)
    assert _pyramid_radius(*_data(pair), "linf") == pytest.approx(twist / np.sqrt(3), rel=1e-9)
    assert float(exact_radius(pair)) == pytest.approx(twist, rel=1e-6)


def _spatial_grasp():
    """Four contacts near a sphere, tilted normals, min forces, given tangents (t1 sets the pyramid)."""
    rng = np.random.default_rng(17)
    points = np.array([[1.0, 1, 1], [1, -1, -1], [-1, 1, -1], [-1, -1, 1]]) / np.sqrt(3) + 0.1 * rng.normal(size=(4, 3))
    normals = -points + 0.2 * rng.normal(size=(4, 3))
    normals /= np.linalg.norm(normals, axis=1, keepdims=True)
    return Grasp(points, normals, [0.5, 0.7, 0.6, 0.5], [2.0, 3.5, 1.5, 2.5], [0.4, 0.0, 0.9, 0.3],
                 torque_scale=0.8, tangents=np.cross(normals, [0.3, 0.5, 0.8]))


def _pyramid_ray(grasp, u, sides):
    """max {s : s u in the GWS} of the inscribed pyramids of ``sides`` edges n + mu (cos a t1 + sin a
    t2), a = 2 pi j / sides (t1 projected on the tangent plane, t2 = n x t1): an LP over the edge
    weights lambda >= 0 with fmin_i <= sum_j lambda_ij <= fmax_i."""
    columns = []
    for p, n, t1, mu in zip(grasp.relative_points, grasp.normals, grasp.tangents, grasp.friction):
        t1 = (t1 - (t1 @ n) * n) / np.linalg.norm(t1 - (t1 @ n) * n)
        a = 2 * np.pi * np.arange(sides) / sides
        edges = n + mu * (np.cos(a)[:, None] * t1 + np.sin(a)[:, None] * np.cross(n, t1))
        cross = np.array([[0.0, -p[2], p[1]], [p[2], 0.0, -p[0]], [-p[1], p[0], 0.0]])
        columns.append(np.vstack([np.eye(3), float(grasp.torque_scale) * cross]) @ edges.T)
    sums = np.hstack([np.kron(np.eye(len(columns)), np.ones(sides)), np.zeros((len(columns), 1))])
    cost = np.zeros(sums.shape[1])
    cost[-1] = -1.0
    done = linprog(cost, A_ub=np.vstack([sums, -sums]), b_ub=np.concatenate([grasp.max_force, -grasp.min_force]),
                   A_eq=np.hstack([*columns, -u[:, None]]), b_eq=np.zeros(6), bounds=(0, None))
    assert done.status == 0
    return -done.fun


def test_spatial_pyramid_radius_defaults_to_32_sides_and_takes_directions_and_cap():
    """The default pyramid has 32 sides: its radius is the shortest of the 12 axis rays of the
    32-sided LP written here (33 sides differ by 0.5 %); with one direction it is that ray, clipped
    at ``cap``."""
    grasp = _spatial_grasp()
    data = _data(grasp)
    rays = {(k, s): _pyramid_ray(grasp, s * np.eye(6)[k], 32) for k in range(6) for s in (1.0, -1.0)}
    assert _pyramid_radius(*data, "linf") == pytest.approx(min(rays.values()), rel=1e-9)
    u = -np.eye(6)[4]
    assert rays[(4, -1.0)] > 2 * min(rays.values())
    assert _pyramid_radius(*data, "linf", directions=u[None], cap=100.0) == pytest.approx(rays[(4, -1.0)], rel=1e-9)
    assert _pyramid_radius(*data, "linf", 32, u[None], 0.3) == pytest.approx(0.3, rel=1e-9)


def test_margin_forces_of_an_antipodal_pair_in_closed_form():
    """The pair at (+-R, 0, 0) pushing along -+x, given in newtons (fmax 2, not normalised): no
    disturbance is held with both squeezed at fmax and no friction used (margin mu fmax = 1); a
    sideways force w along y is shared, w / 2 of friction each (margin mu fmax - w / 2)."""
    R, mu, fmax = 0.05, 0.5, 2.0
    pair = Grasp([[-R, 0.0, 0.0], [R, 0.0, 0.0]], [[1.0, 0.0, 0.0], [-1.0, 0.0, 0.0]], mu, fmax, torque_scale=10.0)
    G, n, tangents, friction, fx, fn = _data(pair)
    for w in (0.0, 0.6):
        delta, x = margin_forces(G, n, tangents, friction, fx, fn, np.array([0.0, w, 0.0, 0.0, 0.0, 0.0]))
        assert delta == pytest.approx(mu * fmax - w / 2, rel=1e-6)
        np.testing.assert_allclose(x[:, -1], [fmax, fmax], rtol=1e-6)


def test_lp_ray_length_counts_a_ray_below_its_tolerance_as_zero():
    """The triangle 100 {(2, d - 2), (-2, d + 2), (-3, -3)} meets the x axis at 100 d (the edge
    x + y = 100 d): with vertex scale 300 the ray is zero below 1e-9 x 300 (d = 1e-9) and reported
    above it (d = 1e-8, 1e-6)."""
    for d, expected in ((1e-9, 0.0), (1e-8, 1e-6), (1e-6, 1e-4)):
        triangle = 100.0 * np.array([[2.0, d - 2.0], [-2.0, d + 2.0], [-3.0, -3.0]])
        got = lp_ray_length([triangle], np.array([1.0, 0.0]))
        assert got == pytest.approx(expected, rel=1e-6, abs=0.0)
