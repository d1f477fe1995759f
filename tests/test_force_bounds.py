"""Minimum forces, mixed force bounds and grasps on the force-closure boundary, through every method,
against answers computed here from the definitions alone (docs/conventions.md): the wrench map
``w = [f; gamma p x f]``, truncated cones ``min_force <= f_n <= max_force, |f_t| <= mu f_n``, and the
GWS as the Minkowski sum of the contacts' wrench sets (brute-force hulls of their vertices, the
support function written out, a generic optimiser).
"""

import itertools

import numpy as np
import pytest
from scipy.optimize import linprog, minimize
from scipy.spatial import ConvexHull

from ellipgrasp import Grasp, evaluate
from ellipgrasp.methods._support import contact_data
from ellipgrasp.methods.socp_radius import _pyramid_radius, exact_radius


def _planar_map(p, gamma):
    """(3, 2) wrench map of a planar contact at p: [f; gamma (p_x f_y - p_y f_x)]."""
    return np.array([[1.0, 0.0], [0.0, 1.0], [-gamma * p[1], gamma * p[0]]])


def _spatial_map(p, gamma):
    """(6, 3) wrench map of a spatial contact at p: [f; gamma p x f]."""
    cross = np.array([[0.0, -p[2], p[1]], [p[2], 0.0, -p[0]], [-p[1], p[0], 0.0]])
    return np.vstack([np.eye(3), gamma * cross])


def _sphere(count):
    """(count, 3) unit directions spread evenly (a Fibonacci lattice)."""
    k = np.arange(count) + 0.5
    polar, azimuth = np.arccos(1 - 2 * k / count), np.pi * (1 + 5**0.5) * k
    return np.stack([np.sin(polar) * np.cos(azimuth), np.sin(polar) * np.sin(azimuth), np.cos(polar)], axis=-1)


def _least_on_sphere(h, count=200_000):
    """min over unit u in R^3 of the vectorised h: dense directions, then Nelder-Mead from the best."""
    U = _sphere(count)
    start = U[np.argmin(h(U))]
    return minimize(lambda u: h((u / np.linalg.norm(u))[None])[0], start, method="Nelder-Mead",
                    options={"xatol": 1e-12, "fatol": 1e-15}).fun


def _hull_distance(points):
    """Signed distance from the origin to the boundary of conv(points), positive inside. Inside, the
    nearest facet's (qhull's equations a.x + b <= 0 with unit a: the distance to facet k is -b_k);
    outside (3-D only here), the minimum over unit u of the support function max_k u.v_k, which is
    minus the distance to the hull (it may be nearest at an edge or a vertex, not a facet)."""
    inside = float(np.min(-ConvexHull(points).equations[:, -1]))
    if inside > 0:
        return inside
    assert points.shape[1] == 3
    return float(_least_on_sphere(lambda U: np.max(U @ points.T, axis=1)))


def _minkowski(vertex_sets):
    """All sums of one vertex from each set: the Minkowski sum's vertices are among them."""
    return np.array([np.sum(combo, axis=0) for combo in itertools.product(*vertex_sets)])


def _planar_cone_vertices(n, mu, fmax, fmin):
    """Vertices of a planar truncated cone (a quadrilateral; the apex 0 with the two tops if fmin = 0)."""
    t = np.array([-n[1], n[0]])
    edges = [n + mu * t, n - mu * t]
    bottom = [fmin * e for e in edges] if fmin > 0 else [np.zeros(2)]
    return bottom + [fmax * e for e in edges]


def _tilted_pair(theta, mu, fmax, fmin):
    """Contacts at (0, +-1) whose inward normals are turned by theta the same way: the segment between
    them lies inside both friction cones iff theta < atan(mu), the planar two-finger force-closure
    condition (Nguyen 1988)."""
    turn = np.array([[np.cos(theta), -np.sin(theta)], [np.sin(theta), np.cos(theta)]])
    normals = np.array([turn @ [0.0, -1.0], turn @ [0.0, 1.0]])
    return Grasp([[0.0, 1.0], [0.0, -1.0]], normals, mu, fmax, fmin, torque_scale=0.5)


def _planar_epsilon(grasp):
    """The exact planar epsilon: qhull of the Minkowski sum of the contacts' wrench quadrilaterals."""
    sets = [[_planar_map(p, float(grasp.torque_scale)) @ v for v in _planar_cone_vertices(n, mu, fx, fn)]
            for p, n, mu, fx, fn in zip(grasp.relative_points, grasp.normals, grasp.friction, grasp.max_force,
                                        grasp.min_force)]
    return _hull_distance(_minkowski(sets))


@pytest.mark.parametrize("fmin", [0.0, 0.6])
@pytest.mark.parametrize("side", [-1, 1])
def test_planar_pair_at_the_friction_angle(fmin, side):
    """Turned 1e-4 rad inside atan(mu) the pair is force closure for the exact, polyhedral and sound
    methods, 1e-4 rad outside for none; the exact and polyhedral epsilons equal the brute-force hull's
    (planar cones are polygons: both are exact there), which is small near the boundary."""
    mu, fmax = 0.4, 2.0
    grasp = _tilted_pair(np.arctan(mu) + side * 1e-4, mu, fmax, fmin)
    expected = _planar_epsilon(grasp)
    assert (expected > 0) == (side < 0) and abs(expected) < 1e-3
    exact, poly, sound = (evaluate(grasp, method) for method in ("exact", "polyhedral", "sound"))
    assert bool(exact.force_closure) == bool(poly.force_closure) == (side < 0)
    assert float(poly.quality) == pytest.approx(expected, abs=1e-9)
    assert float(exact.epsilon) == pytest.approx(expected if side < 0 else min(expected, 0.0), abs=1e-7)
    assert not (side > 0 and sound.force_closure) and float(sound.quality) <= expected + 1e-12


def test_planar_threshold_in_closed_form():
    """The exact epsilon of the pair turned by theta, from the hull, falls to 0 exactly at atan(mu)
    (bisection on the hull's sign finds the friction angle to 1e-9), for mixed bounds too."""
    mu = 0.7
    lo, hi = 0.0, np.pi / 2 - 1e-3
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        inside = _planar_epsilon(_tilted_pair(mid, mu, np.array([1.0, 3.0]), np.array([0.2, 0.5]))) > 1e-12
        lo, hi = (mid, hi) if inside else (lo, mid)
    assert lo == pytest.approx(np.arctan(mu), abs=1e-9)
    grasp = _tilted_pair(0.5 * np.arctan(mu), mu, np.array([1.0, 3.0]), np.array([0.2, 0.5]))
    for method in ("exact", "polyhedral"):
        assert float(evaluate(grasp, method).quality) == pytest.approx(_planar_epsilon(grasp), rel=1e-6)


def _spatial_grasp():
    """Four contacts near a unit sphere with tilted normals, per-contact friction and force bounds
    (minimum forces of different sizes, one zero), a torque scale and an off-origin centre."""
    rng = np.random.default_rng(17)
    points = np.array([[1.0, 1.0, 1.0], [1.0, -1.0, -1.0], [-1.0, 1.0, -1.0], [-1.0, -1.0, 1.0]]) / np.sqrt(3)
    points = points + 0.1 * rng.normal(size=(4, 3))
    normals = -points + 0.2 * rng.normal(size=(4, 3))
    normals /= np.linalg.norm(normals, axis=-1, keepdims=True)
    center = np.array([0.05, -0.1, 0.02])
    return Grasp(points + center, normals, [0.5, 0.7, 0.6, 0.5], [2.0, 3.5, 1.5, 2.5], [0.4, 0.0, 0.9, 0.3],
                 torque_scale=0.8, center=center, tangents=np.cross(normals, [0.3, 0.5, 0.8]))


def _pyramid_edges(n, t1, mu, sides, stretch=1.0):
    """(sides, 3) edge directions n + stretch mu (cos a t1' + sin a t2) of a friction pyramid whose
    first edge lies along t1 projected on the tangent plane (docs/conventions.md), t2 = n x t1'."""
    t1 = (t1 - (t1 @ n) * n) / np.linalg.norm(t1 - (t1 @ n) * n)
    angles = 2 * np.pi * np.arange(sides) / sides
    return n + stretch * mu * (np.cos(angles)[:, None] * t1 + np.sin(angles)[:, None] * np.cross(n, t1))


def _pyramid_vertices(n, t1, mu, fmax, fmin, sides):
    """Vertices of a truncated friction pyramid: both ends of each edge (the apex alone if fmin = 0)."""
    edges = list(_pyramid_edges(n, t1, mu, sides))
    return ([fmin * e for e in edges] if fmin > 0 else [np.zeros(3)]) + [fmax * e for e in edges]


def test_polyhedral_with_minimum_forces_equals_the_brute_force_hull():
    """Mixed bounds with minimum forces: the polyhedral epsilon (L-infinity) is qhull's distance for
    the Minkowski sum of the four pyramids' wrench sets built here (9 x 9 x 5 x 9 candidate points),
    and the LP verdict agrees with its sign."""
    grasp, sides = _spatial_grasp(), 4
    sets = [[_spatial_map(p, 0.8) @ v for v in _pyramid_vertices(n, t, mu, fx, fn, sides)]
            for p, n, t, mu, fx, fn in zip(grasp.relative_points, grasp.normals, grasp.tangents, grasp.friction,
                                           grasp.max_force, grasp.min_force)]
    expected = _hull_distance(_minkowski(sets))
    assert float(evaluate(grasp, "polyhedral", sides=sides).quality) == pytest.approx(expected, rel=1e-9, abs=1e-12)
    assert bool(evaluate(grasp, "polyhedral", sides=sides, test="lp").force_closure) == (expected > 0)


def _support(grasp, u):
    """The exact GWS's support function at u, written out: sum_i fmax_i s_i if s_i > 0 else fmin_i s_i,
    with v = G_i^T u and s_i = v.n + mu |v - (v.n) n| (the largest u.w over contact i's cone)."""
    total = 0.0
    for p, n, mu, fx, fn in zip(grasp.relative_points, grasp.normals, grasp.friction, grasp.max_force,
                                grasp.min_force):
        v = _spatial_map(p, float(grasp.torque_scale)).T @ u
        s = v @ n + mu * np.linalg.norm(v - (v @ n) * n)
        total += fx * s if s > 0 else fn * s
    return total


def _ray_bracket(grasp, direction, sides=64):
    """max {s : s direction in the GWS} for the inscribed and the circumscribed pyramids of ``sides``
    edges (edge tangents scaled by 1 and 1 / cos(pi / sides)): two linear programs (HiGHS) over the
    edge weights lambda >= 0, fmin_i <= sum_j lambda_ij <= fmax_i, that bracket the cones' ray."""
    lengths = []
    for stretch in (1.0, 1.0 / np.cos(np.pi / sides)):
        columns = []
        for p, n, t, mu in zip(grasp.relative_points, grasp.normals, grasp.tangents, grasp.friction):
            edges = _pyramid_edges(n, t, mu, sides, stretch)
            columns.append(_spatial_map(p, float(grasp.torque_scale)) @ edges.T)
        m = len(columns)
        sums = np.hstack([np.kron(np.eye(m), np.ones(sides)), np.zeros((m, 1))])
        cost = np.zeros(m * sides + 1)
        cost[-1] = -1.0
        done = linprog(cost, A_ub=np.vstack([sums, -sums]), b_ub=np.concatenate([grasp.max_force, -grasp.min_force]),
                       A_eq=np.hstack([*columns, -direction[:, None]]), b_eq=np.zeros(6), bounds=(0, None))
        assert done.status == 0
        lengths.append(-done.fun)
    return lengths


def test_exact_radius_is_the_shortest_axis_ray():
    """The exact method's radius r (the largest cross-polytope of +-r e_k inside the GWS) is the
    shortest of the twelve axis rays: it lies between the shortest rays of the inscribed and the
    circumscribed 64-sided pyramids (linear programs set up here, 0.1 % apart; the inscribed one is
    the method's fallback where the cone program fails); the minimum forces
    move the GWS off the origin, so the rays differ. The epsilon is at most the support function
    (written out here) at every unit axis direction."""
    grasp = _spatial_grasp().with_forces(max_force=[6.0, 8.0, 7.0, 5.0], min_force=[0.4, 0.0, 0.9, 0.3])
    rays = np.array([_ray_bracket(grasp, s * np.eye(6)[k]) for k in range(6) for s in (1.0, -1.0)])  # (12, 2)
    inner, outer = rays.min(axis=0)
    assert 0.05 < inner and rays[:, 0].max() > 2 * inner
    ex = evaluate(grasp, "exact")
    assert bool(ex.force_closure)
    assert inner - 1e-9 <= float(ex.radius) <= outer + 1e-9
    assert float(exact_radius(grasp)) == pytest.approx(float(ex.radius), rel=1e-9)
    # the SOCP's fallback, the inscribed pyramid's radius (vertices on the cone's rim at the angles
    # 2 pi j / sides from t1, as here): the inner bracket itself
    G, n, tangents, mu, fmax, fmin = (x[0] for x in contact_data(grasp, "wrench"))
    assert _pyramid_radius(G, n, tangents, mu, fmax, fmin, "linf", sides=64) == pytest.approx(inner, rel=1e-7)
    assert float(ex.epsilon) <= min(_support(grasp, s * np.eye(6)[k]) for k in range(6) for s in (1, -1)) + 1e-9


def _ellipse_terms(grasp, t):
    """Centre and shape of the sound mode's threshold ellipse for scalings t, from the inscribed
    ellipse of each planar cone (cones.inscribed_ellipsoid's formulas: normal semi-axis
    c = min(fmax / 3, (fmax - fmin) / 2), offset o = fmax - c, tangential a = mu sqrt(o^2 - c^2))."""
    centre, shape = np.zeros(3), np.zeros((3, 3))
    for ti, p, n, mu, fx, fn in zip(t, grasp.relative_points, grasp.normals, grasp.friction, grasp.max_force,
                                    grasp.min_force):
        c = min(fx / 3.0, (fx - fn) / 2.0)
        o = fx - c
        a = mu * np.sqrt(o * o - c * c)
        tangent = np.array([-n[1], n[0]])
        G = _planar_map(p, float(grasp.torque_scale))
        centre += ti * G @ (o * n)
        shape += ti**2 * G @ (a * a * np.outer(tangent, tangent) + c * c * np.outer(n, n)) @ G.T
    return centre, shape


def test_sound_distance_recomputed_from_its_scalings():
    """The sound mode's threshold distance is the signed distance from the origin to the ellipse
    {c + x : x^T S^-1 x <= 1}, c = sum t_i c_i, S = sum t_i^2 M_i, for the scalings it reports:
    recomputed here as the minimum over unit u of its support function u.c + sqrt(u^T S u) (dense
    directions on the sphere, then polished), for a grasp inside and one outside force closure."""
    for theta, fmin in ((0.1, 0.3), (0.6, 0.5)):
        grasp = _tilted_pair(theta, 0.5, np.array([2.0, 3.0]), np.array([fmin, 0.0]))
        grasp = Grasp(np.vstack([grasp.points, [[1.0, 0.0]]]), np.vstack([grasp.normals, [[-1.0, 0.0]]]),
                      0.5, [2.0, 3.0, 1.0], [fmin, 0.0, 0.2], torque_scale=0.5)
        sound = evaluate(grasp, "sound")
        centre, shape = _ellipse_terms(grasp, np.asarray(sound.threshold_scalings))
        distance = _least_on_sphere(lambda U: U @ centre + np.sqrt(np.einsum("ud,de,ue->u", U, shape, U)))
        assert float(sound.threshold_distance) == pytest.approx(distance, abs=1e-9)
        assert float(sound.quality) <= _planar_epsilon(grasp) + 1e-12


def test_paper_ellipsoids_recomputed_with_mixed_bounds():
    """The paper's method on a planar grasp with a different max force at each contact: its exact
    distance (extra ``distance``) is the smallest signed distance over the 2^m combinations of each
    contact's S1 (centre fmax n, semi-axes mu fmax / sqrt 2 and fmax / sqrt 2) or S2 (centre
    fmax n / 2, semi-axes fmax and fmax / 2) (paper Eqs. 15-16) of the Eq. 13 ellipsoid
    {c + x : x^T (m sum_i G_i Q_i G_i^T)^-1 x <= 1}, each distance recomputed here from its support
    function; the verdict is its sign, and d_min (line distances) is at least the exact distance
    inside and at most it outside (docs/method.md)."""
    for theta, contacts in ((0.15, 3), (0.8, 2)):  # force closure; the pair alone outside atan(mu): not
        pair = _tilted_pair(theta, 0.6, 1.0, 0.0)
        points, normals = np.vstack([pair.points, [[1.0, 0.2]]]), np.vstack([pair.normals, [[-1.0, 0.0]]])
        grasp = Grasp(points[:contacts], normals[:contacts], 0.6, [2.0, 3.0, 1.2][:contacts], [0.5, 0.0, 0.3][:contacts],
                      torque_scale=0.5)
        gamma, m = float(grasp.torque_scale), contacts
        models = [lambda fx, mu: (fx, mu * fx / np.sqrt(2), fx / np.sqrt(2)), lambda fx, mu: (fx / 2, fx, fx / 2)]
        distances = []
        for choice in itertools.product(range(2), repeat=m):
            centre, shape = np.zeros(3), np.zeros((3, 3))
            for k, p, n, mu, fx in zip(choice, grasp.relative_points, grasp.normals, grasp.friction, grasp.max_force):
                offset, tangential, normal = models[k](fx, mu)
                tangent, G = np.array([-n[1], n[0]]), _planar_map(p, gamma)
                centre += G @ (offset * n)
                shape += m * G @ (tangential**2 * np.outer(tangent, tangent) + normal**2 * np.outer(n, n)) @ G.T
            distances.append(_least_on_sphere(lambda U: U @ centre + np.sqrt(np.einsum("ud,de,ue->u", U, shape, U)),
                                              count=50_000))
        ev = evaluate(grasp)
        assert float(ev.distance) == pytest.approx(min(distances), abs=1e-9)
        assert bool(ev.force_closure) == (min(distances) > 0) == (contacts == 3)
        assert (float(ev.d_min) - min(distances)) * np.sign(min(distances)) >= -1e-12
