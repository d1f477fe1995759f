"""The polyhedral baseline: closed-form epsilons, LP = hull, sandwiches, flat hulls."""

import re

import numpy as np
import pytest

from ellipgrasp import Grasp, evaluate, polyhedral_epsilon, polyhedral_force_closure
from ellipgrasp.methods.polyhedral import checked_sides, hull_epsilon, l1_signed_distance, lp_force_closure, wrench_vertices
from ellipgrasp.studies.paper import planar_study_grasp, switching_angle
from ellipgrasp.testing import planar_pair, random_grasps, random_rotation

MU, F = 0.5, 5.0


def test_planar_pair_linf_epsilon_closed_form():
    """T - T for the triangle T = conv{0, F(n +- mu t)} is a hexagon: eps = min(F, 2 mu F / sqrt(1 + mu^2))."""
    ev = evaluate(planar_pair(), "polyhedral", space="force")
    assert ev.force_closure
    assert float(ev.quality) == pytest.approx(min(F, 2 * MU * F / np.sqrt(1 + MU**2)), rel=1e-12)


def test_planar_pair_l1_epsilon_closed_form():
    """conv(T u -T) is the rectangle [-mu F, mu F] x [-F, F]: eps = mu F."""
    ev = evaluate(planar_pair(), "polyhedral", space="force", norm="l1")
    assert float(ev.quality) == pytest.approx(MU * F, rel=1e-12)


def test_square_hull_epsilon():
    """The hull of the square's corners has epsilon 1 at its centre and -0.5 beside it."""
    square = np.array([[1.0, 1], [1, -1], [-1, 1], [-1, -1]])
    assert hull_epsilon(square) == pytest.approx(1.0)
    assert hull_epsilon(square + [1.5, 0.0]) == pytest.approx(-0.5)


def test_hull_distance_below_the_size_relative_tolerance_is_zero():
    """A square of half-side 1e6 whose edge passes 1e-4 from the origin: 1e-4 is below 1e-9 x its
    size (2.2e-3), so the distance reads 0; at half-side 1 the same offset is kept."""
    square = np.array([[1.0, 1.0], [-1.0, 1.0], [-1.0, -1.0], [1.0, -1.0]])
    big = 1e6 * square + [1e6 - 1e-4, 0.0]
    assert hull_epsilon(big) == 0.0
    assert hull_epsilon(square + [1.0 - 1e-4, 0.0]) == pytest.approx(1e-4, rel=1e-6)
    # the size is the farthest point's distance (2.2e6 here), not a coordinate column's length over
    # 400 interior points (about 1.4e7): an edge 5e-3 from the origin is kept
    inside = np.random.default_rng(0).uniform(-0.9e6, 0.9e6, size=(400, 2))
    crowded = np.vstack([1e6 * square, inside]) + [1e6 - 5e-3, 0.0]
    assert hull_epsilon(crowded) == pytest.approx(5e-3, rel=1e-3)


def test_a_flat_hull_off_the_origin_reads_zero():
    """Points on the line y = 1 (a segment that misses the origin by 1) span no area: 0, not -1; so
    does a rectangle 2e6 long and 2e-7 thick there (thinner than 1e-12 of its length). Flatness is
    relative: at a micron's size, a rectangle 1e-13 thick (5e-8 of its length) is a solid hull,
    1e-6 from the origin."""
    assert hull_epsilon(np.array([[0.0, 1.0], [1.0, 1.0], [2.0, 1.0], [-3.0, 1.0]])) == 0.0
    corners = np.array([[1.0, 1.0], [-1.0, 1.0], [-1.0, -1.0], [1.0, -1.0]])
    assert hull_epsilon(corners * [1e6, 1e-7] + [0.0, 1.0]) == 0.0
    assert hull_epsilon(corners * [1e-6, 0.5e-13] + [0.0, 1e-6]) == pytest.approx(-1e-6, rel=1e-6)


def test_facets_are_checked_against_every_point_to_a_size_relative_tolerance(monkeypatch):
    """The unit square's four edges (outward normal, offset) against points 100 x farther out: a point
    5e-8 beyond an edge passes (tolerance 1e-9 x 100), one 2e-7 beyond fails, and so does one
    0.5 beyond; above SUPPORT_CHECK_PAIRS pairs the check is skipped (True)."""
    from ellipgrasp.methods import polyhedral

    equations = np.array([[1.0, 0.0, -1.0], [-1.0, 0.0, -1.0], [0.0, 1.0, -1.0], [0.0, -1.0, -1.0]])
    inside = np.array([[0.0, 0.0], [1.0, 1.0], [-0.5, 0.25]])
    for beyond, expected in [(5e-8, True), (2e-7, False), (0.5, False)]:
        points = np.vstack([inside, [1.0 + beyond, 0.0]])
        assert polyhedral._supports_all(equations, points, 100.0) is expected
    points = np.vstack([inside, [1.5, 0.0]])
    monkeypatch.setattr(polyhedral, "SUPPORT_CHECK_PAIRS", 16)
    assert polyhedral._supports_all(equations, points, 100.0) is False
    monkeypatch.setattr(polyhedral, "SUPPORT_CHECK_PAIRS", 15)
    assert polyhedral._supports_all(equations, points, 100.0) is True


@pytest.mark.parametrize("behaviour, tried, expected", [
    ({None: "raise"}, [None, "Qx Q12"], 1.0),
    ({None: 0.5}, [None, "Qx Q12"], 1.0),
    ({None: "raise", "Qx Q12": 0.6}, [None, "Qx Q12", "QJ"], 1.0),
    ({None: 0.5, "Qx Q12": 0.6, "QJ": 0.7}, [None, "Qx Q12", "QJ"], 0.5),
    ({None: "raise", "Qx Q12": 0.6, "QJ": "raise"}, [None, "Qx Q12", "QJ"], 0.6),
    ({None: "raise", "Qx Q12": "raise", "QJ": "raise"}, [None, "Qx Q12", "QJ"], 0.0),
])
def test_hull_falls_back_to_wide_merges_then_joggled_input(monkeypatch, behaviour, tried, expected):
    """The cube [-1, 1]^3 has epsilon 1. When qhull raises, or gives facets that leave points outside
    (here its offsets scaled by a factor: the corners then lie beyond them and the hull reads that
    factor), the next options are tried in turn: the first hull that holds every point answers;
    with none, the first hull qhull gave; with no hull at all, 0."""
    import itertools
    from types import SimpleNamespace

    from scipy.spatial import ConvexHull, QhullError

    from ellipgrasp.methods import polyhedral

    cube = np.array(list(itertools.product([-1.0, 1.0], repeat=3)))
    calls = []

    def hull(points, qhull_options=None):
        calls.append(qhull_options)
        what = behaviour.get(qhull_options)
        if what == "raise":
            raise QhullError("QH6154 made up for the test")
        equations = ConvexHull(points).equations
        return SimpleNamespace(equations=equations * [1.0, 1.0, 1.0, what if what else 1.0])

    monkeypatch.setattr(polyhedral, "ConvexHull", hull)
    assert hull_epsilon(cube) == pytest.approx(expected, abs=1e-12)
    assert calls == tried


@pytest.mark.parametrize("norm", ["linf", "l1"])
def test_lp_test_agrees_with_hull(norm):
    """The exact LP verdict equals epsilon > 0 on random 3- and 4-contact grasps."""
    for contacts, count in ((3, 12), (4, 3)):
        g = random_grasps(count, contacts, seed=contacts)
        hull = evaluate(g, "polyhedral", norm=norm)
        lp = evaluate(g, "polyhedral", norm=norm, test="lp")
        np.testing.assert_array_equal(lp.force_closure, hull.force_closure)
        np.testing.assert_array_equal(polyhedral_force_closure(g, norm=norm), hull.force_closure)
        if contacts == 3:
            assert hull.force_closure.any() and not hull.force_closure.all()


def test_lp_detects_flat_and_strictly_positive_cases():
    """Square corners contain the origin; a segment through it does not (flat), also when given by as
    many points as the space has dimensions, or flat to within 1e-9 of its size (at any scale); a
    triangle about the origin has only as many differences as dimensions. The planar pair's two
    force triangles conv{0, F(n +- mu t)} (each contact's tangent turned with its normal) hold the
    origin inside their sum, as the closed form of its epsilon says."""
    square = np.array([[1.0, 1], [1, -1], [-1, 1], [-1, -1]])
    assert lp_force_closure([square])
    assert not lp_force_closure([square + [1.0, 0.0]])  # origin on the boundary
    assert not lp_force_closure([np.array([[1.0, 0.0], [-1.0, 0.0]])])
    assert not lp_force_closure([np.array([[1.0, 0.0], [0.0, 0.0], [-1.0, 0.0]])])
    assert lp_force_closure([np.array([[1.0, 0.0], [-1.0, 1.0], [-1.0, -1.0]])])  # exactly D differences
    thin = np.array([[1.0, 1e-10], [1.0, -1e-10], [-1.0, 1e-10], [-1.0, -1e-10]])  # flat to within 1e-9
    assert not lp_force_closure([thin]) and not lp_force_closure([1e3 * thin])
    n, t = np.array([1.0, 0.0]), np.array([0.0, 1.0])
    triangles = [np.array([[0.0, 0.0], F * (side * n + MU * side * t), F * (side * n - MU * side * t)]) for side in (1, -1)]
    assert lp_force_closure(triangles)


def test_lp_answers_are_scale_free_down_to_tiny_wrenches():
    """Everything scaled by 1e-12 (forces in teranewtons, or a body a billionth the size): the square
    still holds the origin strictly, the shifted one still does not, and the L1 distances and the ray
    length scale with it (the LPs work on vertices divided by their largest coordinate)."""
    from ellipgrasp.methods.polyhedral_lp import lp_ray_length

    square = 1e-12 * np.array([[1.0, 1], [1, -1], [-1, 1], [-1, -1]])
    assert lp_force_closure([square]) and not lp_force_closure([square + [2e-12, 0.0]])
    assert l1_signed_distance([square]) == pytest.approx(1e-12, rel=1e-9)
    assert l1_signed_distance([square + [3e-12, 0.0]]) == pytest.approx(-2e-12, rel=1e-9)
    assert lp_ray_length([square], np.array([1.0, 0.0])) == pytest.approx(1e-12, rel=1e-9)


def test_l1_distance_closed_forms():
    """The square [-1, 1]^2 holds the L1 ball of radius 1 (Euclidean inradius 1); the diamond
    conv{+-2 e_k} holds radius 2 (Euclidean sqrt 2: the sqrt(D) end of the sandwich); shifted by 3
    along x the square is at L1 (and Euclidean) distance 2, the diamond shifted by (3, 3) at 4
    (Euclidean 4 / sqrt 2); the origin on an edge gives 0."""
    square = np.array([[1.0, 1], [1, -1], [-1, 1], [-1, -1]])
    diamond = 2.0 * np.array([[1.0, 0], [-1, 0], [0, 1], [0, -1]])
    assert l1_signed_distance([square]) == pytest.approx(1.0, rel=1e-9)
    assert l1_signed_distance([diamond]) == pytest.approx(2.0, rel=1e-9)
    assert l1_signed_distance([square + [3.0, 0.0]]) == pytest.approx(-2.0, rel=1e-9)
    assert l1_signed_distance([diamond + [3.0, 3.0]]) == pytest.approx(-4.0, rel=1e-9)
    assert l1_signed_distance([square + [1.0, 0.0]]) == 0.0
    # a Minkowski sum of two groups: [-1, 1]^2 + diamond holds the L1 ball of radius 1 + 2
    assert l1_signed_distance([square, diamond]) == pytest.approx(3.0, rel=1e-9)


def test_lp_quality_is_the_l1_distance_between_epsilon_and_sqrt_d_epsilon():
    """test="lp" builds no hull: its quality is the signed L1 distance, which brackets the hull's
    epsilon (inside: eps <= q <= sqrt(6) eps; outside, with a minimum force: -sqrt(6) d <= q <= -d),
    with the verdicts of the hull; and it scales with the force bounds."""
    g = random_grasps(16, 3, seed=21)
    rng = np.random.default_rng(5)
    g = Grasp(g.points, g.normals, MU, F, np.where(rng.random((16, 3)) < 0.5, 0.0, 1.5))
    hull = evaluate(g, "polyhedral")
    lp = evaluate(g, "polyhedral", test="lp")
    np.testing.assert_array_equal(lp.force_closure, hull.force_closure)
    e, q = hull.quality, lp.quality
    assert np.any(e > 0) and np.any(e < 0)
    inside, outside = e > 0, e < 0
    assert np.all(q[inside] >= e[inside] * (1 - 1e-7)) and np.all(q[inside] <= np.sqrt(6) * e[inside] * (1 + 1e-7))
    assert np.all(q[outside] <= e[outside] * (1 - 1e-7)) and np.all(q[outside] >= np.sqrt(6) * e[outside] * (1 + 1e-7))
    np.testing.assert_array_equal(q[e == 0], 0.0)
    doubled = evaluate(Grasp(g.points, g.normals, MU, 2 * F, 2 * g.min_force), "polyhedral", test="lp")
    np.testing.assert_allclose(doubled.quality, 2 * q, rtol=1e-7, atol=1e-9)
    assert "epsilon" not in lp.extras and np.array_equal(lp.l1_distance, q)


def test_inscribed_below_circumscribed_and_growing_with_sides():
    """eps(inscribed k) <= eps(inscribed 2k) (nested edges) and eps(inscribed k) <= eps(circumscribed k)."""
    g = random_grasps(6, 3, seed=4)
    for space, norm in (("force", "linf"), ("wrench", "l1")):
        inner = [polyhedral_epsilon(g, s, norm, space) for s in (4, 8, 16, 32)]
        outer = [polyhedral_epsilon(g, s, norm, space, circumscribed=True) for s in (4, 8, 16, 32)]
        for a, b in zip(inner, inner[1:]):
            assert np.all(a <= b + 1e-12)
        for a, b in zip(inner, outer):
            assert np.all(a <= b + 1e-12)
        # towards a limit: the gap between the bounds shrinks like 1 / sides^2 (the friction gap
        # 1 / cos(pi / sides) - 1): measured 2.6x to 4x per doubling; at least 2x where the grasp closes
        pos = inner[-1] > 0.05
        gaps = [o[pos] - i[pos] for i, o in zip(inner, outer)]
        for a, b in zip(gaps[1:], gaps[2:]):
            assert np.all(b <= a / 2 + 1e-12)


def test_flat_hull_is_not_force_closure_with_zero_epsilon():
    """Two spatial point contacts span no 6-D interior: epsilon 0, no exception."""
    g = Grasp([[0.0, 0, 1.0], [0.0, 0, -1.0]], [[0.0, 0, -1.0], [0.0, 0, 1.0]], MU, F)
    for test in ("hull", "lp"):
        ev = evaluate(g, "polyhedral", test=test)
        assert not ev.force_closure and float(ev.quality) == 0.0


def test_min_force_gives_negative_epsilon_outside():
    """With a minimum normal force the origin can lie outside: epsilon < 0 (2-D study at 100 deg)."""
    ev = evaluate(planar_study_grasp(100.0, "polyhedral"), "polyhedral", space="force")
    assert not ev.force_closure and ev.quality < 0


def test_2d_study_switches_at_120_degrees():
    """Figs. 7-8: the polyhedral verdict switches at 120 degrees, by hull and by LP."""
    assert switching_angle("polyhedral") == pytest.approx(120.0, abs=0.01)
    assert switching_angle("polyhedral", test="lp") == pytest.approx(120.0, abs=0.01)


def test_rotation_invariance_with_tangents_and_scaling():
    """Rotating points, normals and tangents keeps epsilon; scaling forces scales it."""
    g = random_grasps(5, 3, seed=9)
    base = polyhedral_epsilon(g)
    R = random_rotation(np.random.default_rng(3))
    rotated = Grasp(g.points @ R.T, g.normals @ R.T, MU, F, tangents=g.tangents @ R.T)
    np.testing.assert_allclose(polyhedral_epsilon(rotated), base, rtol=1e-8, atol=1e-10)
    np.testing.assert_allclose(polyhedral_epsilon(Grasp(g.points, g.normals, MU, 2 * F)), 2 * base, rtol=1e-8, atol=1e-10)


def test_batch_equals_loop():
    """Batched polyhedral results equal single calls."""
    g = random_grasps(4, 3, seed=10).reshape(2, 2)
    ev = evaluate(g, "polyhedral")
    assert ev.quality.shape == (2, 2)
    for i in range(2):
        for k in range(2):
            assert float(evaluate(g[i][k], "polyhedral").quality) == pytest.approx(ev.quality[i, k], rel=1e-12, abs=1e-15)


def test_circumscribed_pyramid_is_the_inscribed_one_of_wider_friction():
    """The k-sided pyramid circumscribing the cone of friction mu has its edges at mu / cos(pi / k):
    it is the inscribed pyramid of friction mu / cos(pi / k), so epsilon and the LP verdict of the one
    equal those of the other (k = 4 and 5; batch shape (2, 3) kept), and differ from the inscribed
    one of friction mu where a grasp closes only with the wider cone."""
    for sides in (4, 5):
        g = random_grasps(6, 3, seed=4, friction=0.5).reshape(2, 3)
        wide = random_grasps(6, 3, seed=4, friction=0.5 / np.cos(np.pi / sides)).reshape(2, 3)
        np.testing.assert_allclose(polyhedral_epsilon(g, sides, circumscribed=True), polyhedral_epsilon(wide, sides),
                                   rtol=1e-9, atol=1e-12)
        verdict = polyhedral_force_closure(g, sides, circumscribed=True)
        assert verdict.shape == (2, 3)
        np.testing.assert_array_equal(verdict, polyhedral_force_closure(wide, sides))
        assert np.any(verdict & ~polyhedral_force_closure(g, sides))
        assert np.all(polyhedral_epsilon(g, sides, circumscribed=True) >= polyhedral_epsilon(g, sides))
    many = random_grasps(40, 3, seed=4, friction=0.5)  # the LP verdict is the hull's, for the sides asked
    four = polyhedral_force_closure(many, 4, circumscribed=True)
    np.testing.assert_array_equal(four, polyhedral_epsilon(many, 4, circumscribed=True) > 0)
    assert np.any(four != polyhedral_force_closure(many, 6, circumscribed=True))


@pytest.mark.parametrize("kwargs, message", [
    ({"norm": "l2"}, "norm must be one of 'linf' | 'l1'; got 'l2'."),
    ({"space": "torque"}, "space must be one of 'wrench' | 'force'; got 'torque'."),
    ({"circumscribed": "yes"}, "circumscribed must be True or False; got 'yes'."),
    ({"grasp": "g"}, "grasp must be an ellipgrasp.Grasp; got str."),
])
def test_lp_verdict_arguments_are_named(kwargs, message):
    arguments = {"grasp": random_grasps(2, 3), **kwargs}
    with pytest.raises(ValueError) as error:
        polyhedral_force_closure(**arguments)
    assert str(error.value) == message


def _six_contacts_on_a_sphere():
    """Two 6-contact grasps of the unit sphere (inward normals, friction 0.5): the octahedral one
    (opposed pairs on three axes: force closure) and one on the cap within 30 deg of the top, where
    every normal points within 30 deg of straight down, so every contact force (within 26.6 deg of
    its normal) has a downward component: no contact forces can resist a downward push, and the
    grasp is not force closure."""
    octahedron = np.vstack([np.eye(3), -np.eye(3)])
    polar = np.radians([0.0, 20.0, 20.0, 20.0, 30.0, 30.0])
    azimuth = np.radians([0.0, 0.0, 120.0, 240.0, 60.0, 180.0])
    cap = np.stack([np.sin(polar) * np.cos(azimuth), np.sin(polar) * np.sin(azimuth), np.cos(polar)], axis=-1)
    points = np.stack([octahedron, cap])
    return Grasp(points, -points, 0.5, 5.0, torque_scale=1.0)


def test_lp_paths_take_grasps_too_large_for_a_hull():
    """With 6 contacts and 10 sides the L-infinity hull would need 11^6 = 1.77 million points: the hull
    test refuses, naming the limit, while the LP verdict and the LP distance (no hull) answer, and
    agree with the geometry."""
    g = _six_contacts_on_a_sphere()
    with pytest.raises(ValueError, match=r"1,771,561 hull points per grasp .* test='lp' \(no hull\)"):
        evaluate(g, "polyhedral", sides=10)
    np.testing.assert_array_equal(polyhedral_force_closure(g, sides=10), [True, False])
    lp = evaluate(g, "polyhedral", sides=10, test="lp")
    np.testing.assert_array_equal(lp.force_closure, [True, False])
    assert lp.quality[0] > 0.0 >= lp.quality[1]


def test_the_lp_verdict_with_minimum_forces_is_the_minkowski_sums():
    """With min_force > 0 a contact's set excludes the origin, and the L-infinity GWS (Minkowski sum)
    and the L1 one (hull of the union) no longer share their force-closure verdicts: on these grasps
    the L-infinity LP verdict is the hull's (qhull over all 12^3 sums) and differs from the L1 one."""
    g = random_grasps(60, 3, seed=3)
    g = Grasp(g.points, g.normals, g.friction, 5.0, 2.5, torque_scale=g.torque_scale)[np.array([9, 11, 54, 55])]
    verdict = polyhedral_force_closure(g)
    np.testing.assert_array_equal(verdict, evaluate(g, "polyhedral").force_closure)
    np.testing.assert_array_equal(verdict, [True, True, False, False])
    np.testing.assert_array_equal(polyhedral_force_closure(g, norm="l1"), [True, True, True, True])


def test_polytope_distance_closed_forms(monkeypatch):
    """Distance from the origin to the square [-1, 1]^2 moved by (3, 0): 2 (one group); to the square
    plus the unit diamond, moved by (3, 4) (an octagon whose nearest vertex is (2, 2)): 2 sqrt 2; None
    when the solver gives no answer."""
    from ellipgrasp.methods import _conic
    from ellipgrasp.methods.polyhedral import polytope_distance

    square = np.array([[1.0, 1], [1, -1], [-1, 1], [-1, -1]])
    diamond = np.array([[1.0, 0], [-1, 0], [0, 1], [0, -1]])
    assert polytope_distance([square + [3.0, 0.0]]) == pytest.approx(2.0, rel=1e-7)
    assert polytope_distance([square + [3.0, 0.0], diamond + [0.0, 4.0]]) == pytest.approx(2 * np.sqrt(2), rel=1e-7)
    monkeypatch.setattr(_conic, "clarabel_solve", lambda P, q, A, b, cones: ("max iterations", np.zeros(len(q))))
    assert polytope_distance([square + [3.0, 0.0]]) is None


def test_defaults_are_the_minkowski_sum_and_the_hull_limit():
    """gws_points without a norm gives all V^m sums (the L-inf GWS): 2 contacts of 3 vertices, 9
    points, each a sum of one vertex from each; checked_sides without ``hull`` applies the hull's
    point limit (the LP paths pass hull=False); a planar grasp takes no sides, and says so."""
    from ellipgrasp.methods.polyhedral import MAX_HULL_POINTS, checked_sides, gws_points

    vertices = np.arange(12.0).reshape(2, 3, 2) ** 1.5
    expected = np.array(sorted(tuple(a + b) for a in vertices[0] for b in vertices[1]))
    np.testing.assert_allclose(np.array(sorted(map(tuple, gws_points(vertices)))), expected, rtol=1e-15)
    g = random_grasps(1, 8, seed=0)
    V = 6 + 1  # 6-sided pyramids without a minimum force: apex and 6 edge ends
    assert V**8 > MAX_HULL_POINTS
    with pytest.raises(ValueError, match="hull points per grasp"):
        checked_sides(g, 6, "linf")
    assert checked_sides(g, 6, "linf", hull=False) == 6
    with pytest.raises(ValueError, match=r"^sides applies to spatial grasps only .*; got sides=6 for a planar grasp"):
        checked_sides(planar_pair(), 6, "linf")


def _ring(m, dim=3, **kwargs):
    """m contacts round a circle in the xy plane, normals pointing in."""
    angle = 2.0 * np.pi * np.arange(m) / m
    points = np.stack([np.cos(angle), np.sin(angle)] + ([np.zeros(m)] if dim == 3 else []), axis=-1)
    return Grasp(points, -points, 0.5, 2.0, **kwargs)


@pytest.mark.parametrize("grasp, V", [
    (_ring(8), 7),  # 6 edge tops and the apex
    (_ring(6, min_force=0.5), 12),  # both ends of 6 edges
    (_ring(7, contact="soft", torsion=0.01), 9),  # and the two torsion edges
    (_ring(5, min_force=0.5, contact="soft", torsion=0.01), 16),  # at both force bounds
    (_ring(13, dim=2), 3),  # a planar cone: 2 edge tops and the apex
    (_ring(10, dim=2, min_force=0.5), 4),
])
def test_hull_points_are_counted_from_the_pyramid_vertices(grasp, V):
    """V^m hull points (L-inf) with V by the contact kind and min_force; over MAX_HULL_POINTS the
    refusal gives m, V and the count; the L1 hull has only V m points; default sides 6."""
    m = grasp.contact_count
    sides = None if grasp.dim == 2 else 6
    message = (f"sides: {m} contacts with {V} pyramid vertices each give {V**m:,} hull points per grasp (norm 'linf'); "
               "at most 1,000,000: use fewer sides or contacts, norm='l1', or the polyhedral method's test='lp' (no hull).")
    with pytest.raises(ValueError, match="^" + re.escape(message) + "$"):
        checked_sides(grasp, sides, "linf")
    assert checked_sides(grasp, None, "l1") == 6
    assert checked_sides(grasp, None, "linf", hull=False) == 6


def test_the_hull_limit_is_inclusive_and_holds_for_the_l1_hull_too():
    """9-sided pyramids without a min force have 10 vertices: 6 contacts give exactly 10^6 L-inf hull
    points (allowed), 7 give 10^7 (refused); the L1 hull's V m points reach the limit only with
    thousands of contacts (360 sides: 361 vertices, 2,800 contacts: 1,010,800 points)."""
    assert checked_sides(_ring(6), 9, "linf") == 9
    with pytest.raises(ValueError, match=r"^sides: 7 contacts with 10 pyramid vertices each give 10,000,000 hull points"):
        checked_sides(_ring(7), 9, "linf")
    assert checked_sides(_ring(2770), 360, "l1") == 360  # 361 * 2770 = 999,970
    with pytest.raises(ValueError, match=r"^sides: 2800 contacts with 361 pyramid vertices each give 1,010,800 hull points "
                                         r"per grasp \(norm 'l1'\)"):
        checked_sides(_ring(2800), 360, "l1")


def test_wrench_vertices_default_to_six_sided_pyramids():
    """Without ``sides``: 6 edge tops and the apex per hard contact without a min force."""
    from ellipgrasp.methods.polyhedral import wrench_vertices

    assert wrench_vertices(_ring(3)).shape == (3, 7, 6)
    np.testing.assert_array_equal(wrench_vertices(_ring(3)), wrench_vertices(_ring(3), 6))


def test_circumscribed_soft_vertices_of_one_grasp_are_its_batch_row():
    """An unbatched soft grasp's circumscribed prism: each of the 6 edge ends and the apex doubled
    (+- friction e_tau), the same vertices as the grasp's row in a batch of one."""
    from ellipgrasp.methods.polyhedral import wrench_vertices

    one = _ring(3, contact="soft", torsion=0.01)
    batch = Grasp(one.points[None], one.normals[None], 0.5, 2.0, contact="soft", torsion=0.01)
    vertices = wrench_vertices(one, 6, circumscribed=True)
    assert vertices.shape == (3, 14, 6)
    np.testing.assert_array_equal(vertices, wrench_vertices(batch, 6, circumscribed=True)[0])


@pytest.mark.parametrize("min_force, count", [(0.0, 7 + 2), (0.5, 12 + 4)])
def test_inscribed_soft_pyramids_hold_the_pure_twists_at_each_force_level(min_force, count):
    """An inscribed soft pyramid adds, at each force level f (max_force, and min_force where > 0),
    the two wrenches of a pure normal force with the largest twist, f [n, gamma ((p - c) x n +- torsion n)];
    6 sides: 6 polygon vertices and the origin (min_force 0) or 6 at each level, plus 2 a level."""
    p = np.array([[0.1, 0.0, 0.02], [-0.1, 0.01, 0.0], [0.0, 0.1, -0.03]])
    n = -p / np.linalg.norm(p, axis=1, keepdims=True)
    grasp = Grasp(p, n, 0.5, 4.0, min_force=min_force, torque_scale=3.0, contact="soft", torsion=0.02)
    vertices = wrench_vertices(grasp, 6)
    assert vertices.shape == (3, count, 6)
    for force in [4.0] + ([min_force] if min_force else []):
        for sign in (1.0, -1.0):
            twist = np.concatenate([force * n, 3.0 * force * (np.cross(p, n) + sign * 0.02 * n)], axis=1)
            for i in range(3):
                assert np.min(np.linalg.norm(vertices[i] - twist[i], axis=1)) < 1e-12, (force, sign, i)
