"""Exact circular-cone references: support function, verdict and epsilon against independent bounds."""

import itertools

import numpy as np
import pytest
from scipy.spatial import ConvexHull

from ellipgrasp import Grasp, evaluate, polyhedral_force_closure
from ellipgrasp.methods import exact
from ellipgrasp.methods._support import contact_data
from ellipgrasp.methods.exact import _polish, _tangent_step, search_directions, support_function
from ellipgrasp.testing import random_grasps


def test_support_function_closed_form():
    # one contact at the reference point, normal +z: h(n) = max_force, h(t) = friction max_force,
    # h(-n) = 0 (min_force 0); the torque rows see nothing at p = 0
    g = Grasp(np.zeros((1, 3)), np.array([[0.0, 0.0, 1.0]]), friction=0.4, max_force=3.0)
    U = np.zeros((4, 6))
    U[0, 2], U[1, 0], U[2, 2], U[3, 3] = 1.0, 1.0, -1.0, 1.0
    assert support_function(g, U) == pytest.approx([3.0, 1.2, 0.0, 0.0])
    # tilted direction u = (sin a, 0, cos a): sigma = cos a + mu sin a
    a = 0.3
    u = np.array([[np.sin(a), 0, np.cos(a), 0, 0, 0]])
    assert support_function(g, u)[0] == pytest.approx(3.0 * (np.cos(a) + 0.4 * np.sin(a)))


def test_epsilon_between_inscribed_and_circumscribed_pyramids():
    g = random_grasps(14, 3, seed=7, friction=0.6)
    ex = evaluate(g, "exact", bound="pyramid", sides=5)
    inner = evaluate(g, "polyhedral", sides=5).quality
    outer = evaluate(g, "polyhedral", sides=5, circumscribed=True).quality
    fc = ex.force_closure
    assert fc.sum() >= 3
    assert np.all(inner[fc] <= ex.epsilon[fc] + 1e-9)
    assert np.all(ex.epsilon[fc] <= outer[fc] + 1e-9)
    assert np.all(ex.epsilon_lower <= ex.epsilon + 1e-12)
    assert np.all(ex.epsilon_lower[fc] >= inner[fc] - 1e-12)  # the pyramid bound was used
    assert np.all(ex.gap >= 0.0)


def test_verdict_between_pyramid_lp_tests():
    g = random_grasps(60, 4, seed=8)
    ex = evaluate(g, "exact")
    inner = polyhedral_force_closure(g, sides=8)  # the exact LP test of each pyramid model
    outer = polyhedral_force_closure(g, sides=8, circumscribed=True)
    assert np.all(ex.force_closure[inner])  # inscribed pyramid FC => cone FC
    assert not np.any(ex.force_closure & ~outer)  # cone FC => circumscribed pyramid FC
    assert 0 < ex.force_closure.sum() < g.size


def test_epsilon_converged_and_direction_attains_it():
    g = random_grasps(16, 4, seed=9)
    ex = evaluate(g, "exact")
    fc = np.flatnonzero(ex.force_closure)
    assert fc.size >= 3
    more = evaluate(g[fc], "exact", samples=80000, starts=120, rounds=500, polish=12, seed=3)
    assert np.all(np.abs(more.epsilon - ex.epsilon[fc]) <= 1e-3 * ex.epsilon[fc])
    h = support_function(g, ex.direction[:, None, :])[:, 0]
    assert h[fc] == pytest.approx(ex.epsilon[fc], rel=1e-12)
    # no sampled direction is lower than the reported minimum
    values, _ = search_directions(g[fc], samples=20000, starts=1, rounds=0, seed=5)
    assert np.all(values[:, 0] >= ex.epsilon[fc] - 1e-12)


def test_two_contacts_never_force_closure_and_l1_below_linf():
    g = Grasp(np.array([[1.0, 0, 0], [-1.0, 0, 0]]), np.array([[-1.0, 0, 0], [1.0, 0, 0]]), friction=0.5)
    ex = evaluate(g, "exact")
    assert not ex.force_closure and ex.quality == 0.0
    h = random_grasps(20, 4, seed=10)
    linf, l1 = evaluate(h, "exact"), evaluate(h, "exact", norm="l1")
    assert np.array_equal(linf.force_closure, l1.force_closure)
    both = linf.force_closure
    assert np.all(l1.epsilon[both] <= linf.epsilon[both] + 1e-9)


def test_bad_options_name_the_argument():
    g = random_grasps(2, 3)
    with pytest.raises(ValueError, match="^norm"):
        evaluate(g, "exact", norm="l2")
    with pytest.raises(ValueError, match="^samples"):
        evaluate(g, "exact", samples=0)


def test_epsilon_converged_on_a_bunny_grasp_with_a_narrow_basin():
    # grasp 551 of 600 4-contact bunny facet grasps (seed 7): 12 search starts (the earlier default)
    # stopped 4 % above the minimum; 10x more search finds 0.516680
    pytest.importorskip("pybullet_data", reason="the paper extra (pybullet) provides the Stanford bunny")
    from ellipgrasp.mesh import bunny_object, facet_grasps

    g = facet_grasps(bunny_object(), 4, 600, 0.5, 5.0, seed=7)[551]
    assert float(evaluate(g, "exact").epsilon) == pytest.approx(0.516680, rel=1e-3)


@pytest.mark.parametrize("case", ["spatial", "l1", "planar", "soft", "min_force"])
def test_compiled_search_equals_the_numpy_reference(case):
    """The compiled direction search (default kernel) and the numpy reference give the same
    verdicts, epsilons and directions (the same seeded samples and proposals; values to 1e-12):
    hard and soft contacts, both norms, planar grasps and minimum forces, in batches and alone."""
    g = random_grasps(12, 4, seed=31)
    options: dict = {"samples": 3000, "starts": 12, "rounds": 30}
    if case == "l1":
        options["norm"] = "l1"
    elif case == "planar":
        rng = np.random.default_rng(4)
        angle = rng.uniform(0, 2 * np.pi, (12, 3))
        points = np.stack([np.cos(angle), np.sin(angle)], axis=-1)
        normals = -points + 0.3 * rng.normal(size=points.shape)
        g = Grasp(points, normals / np.linalg.norm(normals, axis=-1, keepdims=True), 0.5, 5.0)
    elif case == "soft":
        g = Grasp(g.points, g.normals, 0.5, 5.0, contact="soft", torsion=0.05)
    elif case == "min_force":
        g = Grasp(g.points, g.normals, 0.5, 5.0, np.tile([0.0, 1.0, 0.5, 0.0], (12, 1)))
    fast = evaluate(g, "exact", **options)
    slow = evaluate(g, "exact", kernel="numpy", **options)
    assert fast.options["kernel"] == "numba" and slow.options["kernel"] == "numpy"
    np.testing.assert_array_equal(fast.force_closure, slow.force_closure)
    assert 0 < np.sum(slow.force_closure) < g.size or case == "min_force"
    np.testing.assert_allclose(fast.epsilon, slow.epsilon, rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(fast.direction, slow.direction, rtol=1e-9, atol=1e-9)
    alone = evaluate(g[3], "exact", **options)
    assert float(alone.epsilon) == pytest.approx(float(fast.epsilon[3]), rel=1e-12, abs=1e-12)


def test_search_directions_defaults_seed_and_shapes():
    """search_directions returns (..., starts) values and (..., starts, D) unit directions, each value
    the support function at its direction; the defaults are 2,000 samples, 6 starts, 120 rounds and
    seed 0 (the same answer as passing them), and the seed decides the samples."""
    g = random_grasps(6, 4, seed=12).reshape(2, 3)
    values, directions = search_directions(g)
    assert values.shape == (2, 3, 6) and directions.shape == (2, 3, 6, 6)
    np.testing.assert_allclose(np.linalg.norm(directions, axis=-1), 1.0, rtol=1e-12)
    np.testing.assert_allclose(values, support_function(g, directions), rtol=1e-12, atol=1e-15)
    same = search_directions(g, "linf", "wrench", samples=2000, starts=6, rounds=120, seed=0)
    np.testing.assert_array_equal(values, same[0])
    np.testing.assert_array_equal(directions, same[1])
    assert not np.array_equal(search_directions(g, seed=1)[1], directions)
    with pytest.raises(ValueError, match=r"^norm must be one of"):
        search_directions(g, norm="l2")
    with pytest.raises(ValueError, match=r"^norm must be one of"):
        support_function(g, directions, norm="l2")


def _planar_hull(grasp, norm):
    """qhull of the planar GWS built from its vertices: each contact's wrench quadrilateral [f; gamma
    p x f] at the ends of the two cone edges (f_n at min and max force); their Minkowski sum
    (L-infinity) or union (L1)."""
    gamma, sets = float(grasp.torque_scale), []
    for p, n, mu, fx, fn in zip(grasp.relative_points, grasp.normals, grasp.friction, grasp.max_force,
                                grasp.min_force):
        t, G = np.array([-n[1], n[0]]), np.array([[1.0, 0.0], [0.0, 1.0], [-gamma * p[1], gamma * p[0]]])
        sets.append([G @ (f * (n + s * mu * t)) for f in (fn, fx) for s in (1.0, -1.0)])
    points = [np.sum(c, axis=0) for c in itertools.product(*sets)] if norm == "linf" else sum(sets, [])
    return ConvexHull(np.array(points))


@pytest.mark.parametrize("norm", ["linf", "l1"])
def test_polish_lands_on_a_facet_of_the_hull(norm):
    """The tangent-plane iteration from coarse directions ends at a local minimum of h on the sphere,
    for a polytope a facet's normal a with h = -b, its distance (qhull of the GWS's vertices, built
    here), and never above its start."""
    points = np.array([[1.0, 0.2], [-0.8, 0.5], [0.1, -1.0]])
    normals = -points / np.linalg.norm(points, axis=1, keepdims=True) + [[0.0, 0.1], [0.1, 0.0], [0.05, 0.0]]
    grasp = Grasp(points, normals / np.linalg.norm(normals, axis=1, keepdims=True), [0.3, 0.5, 0.4],
                  [0.6, 0.9, 0.7], [0.1, 0.0, 0.2], torque_scale=0.7)
    facets = _planar_hull(grasp, norm).equations  # a.x + b <= 0, |a| = 1
    G, n, tangents, mu, fmax, fmin = (x[0] for x in contact_data(grasp, "wrench"))
    starts = np.random.default_rng(3).normal(size=(4, 3))
    for u0 in starts / np.linalg.norm(starts, axis=1, keepdims=True):
        h, u = _polish(G, n, tangents, mu, fmax, fmin, u0, norm)
        k = np.argmax(facets[:, :3] @ u)
        assert facets[k, :3] @ u == pytest.approx(1.0, abs=1e-8)
        assert h == pytest.approx(-facets[k, 3], rel=1e-7)
        assert h <= float(support_function(grasp, u0[None], norm)[0]) + 1e-12


def test_tangent_step_unbounded_outside_force_closure_keeps_the_start():
    """One planar contact at the origin with normal x and a minimum force: h(e_y + s (-n)) falls
    without bound (every force pushes along +x), so the step over the plane e_y.u = 1 has no
    minimum (None) and the polish returns its start with h(e_y) = mu fmax."""
    one = Grasp([[0.0, 0.0]], [[1.0, 0.0]], 0.5, 2.0, 0.5)
    data = tuple(x[0] for x in contact_data(one, "wrench"))
    u0 = np.array([0.0, 1.0, 0.0])
    for norm in ("linf", "l1"):
        assert _tangent_step(*data, u0, norm) is None
        h, u = _polish(*data, u0, norm)
        assert h == pytest.approx(1.0, rel=1e-12)
        np.testing.assert_array_equal(u, u0)


def test_kernel_option_picks_the_search(monkeypatch):
    """kernel="numpy" runs the numpy reference search and never the compiled one; the default runs
    the compiled one (otherwise the comparison between them would compare a search with itself)."""
    from ellipgrasp.methods._kernels import support as compiled

    g = random_grasps(2, 4, seed=9)

    def refuse(*args, **kwargs):
        raise AssertionError("the other search ran")

    with monkeypatch.context() as patch:
        patch.setattr(compiled, "compiled_search", refuse)
        evaluate(g, "exact", kernel="numpy", samples=50, starts=2, rounds=2, polish=0)
    with monkeypatch.context() as patch:
        patch.setattr(exact, "search", refuse)
        evaluate(g, "exact", samples=50, starts=2, rounds=2, polish=0)
