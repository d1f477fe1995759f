"""The compiled kernels against the numpy reference (same verdicts, values to 1e-9 relative)."""

import numpy as np
import pytest

from ellipgrasp import Grasp, ellipsoid_force_closure, evaluate
from ellipgrasp.mesh import demo_object, facet_grasps
from ellipgrasp.testing import random_grasps

KEYS = ("quality", "d1", "d2", "distance", "combination_e", "combination_d1", "combination_d2", "combination_distance")


def assert_same(a, b, keys=KEYS, rtol=1e-9):
    np.testing.assert_array_equal(a.force_closure, b.force_closure)
    for key in keys:
        x, y = getattr(a, key), getattr(b, key)
        np.testing.assert_allclose(x, y, rtol=rtol, atol=1e-12 * max(1.0, float(np.max(np.abs(y)))), err_msg=key)


@pytest.mark.parametrize("contacts", [3, 4, 5])
def test_kernel_equals_reference_on_random_spatial_grasps(contacts):
    """20,000 random 4-contact grasps (fewer for 3 and 5): every value within 1e-9 relative."""
    count = 20_000 if contacts == 4 else 3000
    g = random_grasps(count, contacts, seed=100 + contacts)
    assert_same(evaluate(g, kernel="numba"), evaluate(g, kernel="numpy"))


@pytest.mark.parametrize("cone", ["single", [(4.0, 1.5, 1.5), (3.0, 2.0, 2.0), (3.5, 1.0, 2.0)]])
def test_kernel_other_cones_min_force_and_center(cone):
    """Other cone models, per-contact minimum forces and a reference point."""
    g = random_grasps(1500, 4, seed=7)
    rng = np.random.default_rng(0)
    g = Grasp(g.points, g.normals, rng.uniform(0.2, 1.0, (1500, 4)), 5.0, rng.uniform(0, 3, (1500, 4)),
              torque_scale=1.7, center=[0.1, 0.2, -0.1])
    assert_same(evaluate(g, cone=cone, kernel="numba"), evaluate(g, cone=cone, kernel="numpy"))


@pytest.mark.parametrize("space", ["wrench", "force"])
def test_kernel_planar_and_force_spaces(space):
    """The generic kernel (terms computed in numpy) for planar and force-only spaces."""
    rng = np.random.default_rng(3)
    angles = rng.uniform(0, 2 * np.pi, size=(2000, 3))
    p = np.stack([np.cos(angles), np.sin(angles)], -1)
    n = -p + 0.3 * rng.normal(size=p.shape)
    n /= np.linalg.norm(n, axis=-1, keepdims=True)
    g = Grasp(p, n, 0.5, 5.0)
    assert_same(evaluate(g, space=space, kernel="numba"), evaluate(g, space=space, kernel="numpy"))
    g3 = random_grasps(1000, 4, seed=4)
    assert_same(evaluate(g3, space="force", kernel="numba"), evaluate(g3, space="force", kernel="numpy"))


def test_early_rejection_keeps_force_closure_values_and_bounds_the_rest():
    """With early rejection: same verdicts, the same d_min where force closure, and a negative
    rejection margin above the full d_min elsewhere; numba and numpy agree."""
    g = facet_grasps(demo_object(), 4, 5000, 0.5, 5.0, seed=1)
    full = evaluate(g)
    for kernel in ("numba", "numpy"):
        fast = evaluate(g, early_rejection=True, kernel=kernel)
        fc = full.force_closure
        np.testing.assert_array_equal(fast.force_closure, fc)
        np.testing.assert_allclose(fast.quality[fc], full.quality[fc], rtol=1e-9)
        assert np.all(fast.quality[~fc] < 0) and np.all(fast.quality[~fc] >= full.quality[~fc] - 1e-12)
    np.testing.assert_allclose(evaluate(g, early_rejection=True, kernel="numba").quality,
                               evaluate(g, early_rejection=True, kernel="numpy").quality, rtol=1e-9)
    assert set(fast.extras) == {"d_min", "combinations"}


def test_verdict_kernel_and_fallback_for_degenerate_grasps():
    """The verdict-only kernel equals the full verdict; degenerate grasps fall back to numpy."""
    g = random_grasps(4000, 4, seed=9)
    np.testing.assert_array_equal(ellipsoid_force_closure(g), evaluate(g).force_closure)
    np.testing.assert_array_equal(ellipsoid_force_closure(g, kernel="numpy"), evaluate(g).force_closure)
    p = np.array([[[0.0, 0, 1.0]] * 3, [[0.0, 0, 1.0], [0.0, 0, 0.0], [0.0, 0, -1.0]]])
    n = np.array([[[0.0, 0, -1.0]] * 3, [[1.0, 0, 0], [0.0, 1.0, 0], [-1.0, 0, 0]]])
    bad = Grasp(p, n, 0.5, 5.0)
    assert_same(evaluate(bad, kernel="numba"), evaluate(bad, kernel="numpy"))
    assert not ellipsoid_force_closure(bad).any()
    assert np.all(np.isfinite(evaluate(bad, early_rejection=True).quality))


def test_kernel_option_errors():
    """kernel must be known; 'numba' computes only the exact confocal root."""
    g = random_grasps(2, 3)
    with pytest.raises(ValueError, match=r"^kernel must be one of 'auto' \| 'numba' \| 'numpy'"):
        evaluate(g, kernel="gpu")
    with pytest.raises(ValueError, match="^kernel 'numba' computes the exact confocal root only"):
        evaluate(g, kernel="numba", confocal="paper")
    assert evaluate(g, confocal="paper").options["kernel"] == "numpy"


def test_screening_scores_take_float32_contacts_as_their_float64_values():
    """float32 points and normals are read as the float64 numbers they hold: the scores equal those
    of the same values given as float64 (the kernels compute in float64 either way)."""
    from ellipgrasp.methods.compiled import screening_scores

    g = random_grasps(30, 4, seed=91, friction=0.6)
    points, normals = g.points.astype(np.float32), g.normals.astype(np.float32)
    for cone in ("paper", "tight"):  # the kernels, and a model they take from the reference
        args = (0.05, 0.6, 2.0, cone)
        single, single_fc = screening_scores(points, normals, np.zeros(3, np.float32), *args)
        double, double_fc = screening_scores(points.astype(np.float64), normals.astype(np.float64), np.zeros(3), *args)
        assert single.dtype == np.float64
        np.testing.assert_array_equal(single_fc, double_fc)
        np.testing.assert_array_equal(single, double)


def test_screening_scores_add_no_kernel_signature_to_evaluates():
    """The search's scores call the kernel evaluate(early_rejection=True) has compiled (read-only,
    C-contiguous arrays) even when handed writable arrays: a second signature would cost a compilation
    (about a minute) inside a planner's time budget."""
    from ellipgrasp.methods._kernels.driver import PATHS
    from ellipgrasp.methods.compiled import screening_scores

    g = random_grasps(20, 4, seed=92, friction=0.6)
    evaluate(g, early_rejection=True)
    before = {name: len(kernel.signatures) for name, kernel in PATHS.items()}
    screening_scores(np.array(g.points), np.array(g.normals), np.zeros(3), float(g.torque_scale[0]), 0.6,
                     float(g.max_force[0, 0]))
    assert {name: len(kernel.signatures) for name, kernel in PATHS.items()} == before


def test_screening_scores_are_exact_above_the_floor_and_bounds_below():
    """The planner's scores: without a floor, evaluate(early_rejection=True)'s; with one, the same
    verdicts, the exact d_min at or above it, and below it a value in [d_min, floor); a degenerate
    grasp (three coincident contacts) is NaN, not left to the slow reference."""
    from ellipgrasp.methods.compiled import screening_scores

    obj = demo_object()
    g = facet_grasps(obj, 4, 4000, 0.5, 5.0, seed=3)
    exact = evaluate(g, early_rejection=True)
    args = (g.points, g.normals, obj.center, obj.torque_scale, 0.5, 5.0)
    quality, verdict = screening_scores(*args)
    kept = ~np.isnan(quality)  # grasps the kernel would leave to the reference are NaN (docstring)
    assert kept.sum() >= 0.998 * kept.size
    np.testing.assert_array_equal(verdict[kept], exact.force_closure[kept])
    assert not np.any(verdict[~kept])
    np.testing.assert_allclose(quality[kept], exact.quality[kept], rtol=1e-12)
    g, exact = g[kept], exact[kept]
    args = (g.points, g.normals, obj.center, obj.torque_scale, 0.5, 5.0)
    fc = exact.force_closure
    floor = float(np.median(exact.quality[fc]))
    quality, verdict = screening_scores(*args, floor=floor)
    np.testing.assert_array_equal(verdict, fc)
    above = quality >= floor
    assert 0 < above.sum() < fc.sum()
    np.testing.assert_allclose(quality[above], exact.quality[above], rtol=1e-12)
    assert np.all(exact.quality[above] >= floor)
    below = fc & ~above
    assert np.all((quality[below] >= exact.quality[below] - 1e-12) & (quality[below] < floor))
    p = np.concatenate([g.points[:2], [[[0.0, 0, 1.0]] * 4]])  # two grasps beside a degenerate one
    n = np.concatenate([g.normals[:2], [[[0.0, 0, -1.0]] * 4]])
    q, v = screening_scores(p, n, obj.center, obj.torque_scale, 0.5, 5.0)
    assert np.isnan(q[2]) and not v[2]
    np.testing.assert_allclose(q[:2], exact.quality[:2], rtol=1e-12)  # only the deferred one is NaN
    np.testing.assert_array_equal(v[:2], exact.force_closure[:2])


def test_kernels_agree_with_the_reference_on_nearly_flat_grasps():
    """Nearly collinear contacts (GWS eigenvalue ratios down to rounding): same verdicts, same
    flat combinations (infinite e) and the same d_min in the kernels as in the numpy reference."""
    rng = np.random.default_rng(7)
    for noise in (1e-4, 1e-5, 1e-6, 1e-8, 0.0):
        for m in (2, 3):
            axis = rng.normal(size=(300, 1, 3))
            axis /= np.linalg.norm(axis, axis=-1, keepdims=True)
            t = rng.normal(size=(300, m, 1))
            p = axis * t + noise * rng.normal(size=(300, m, 3))
            n = -np.sign(t) * axis + 0.3 * rng.normal(size=(300, m, 3))
            grasp = Grasp(p, n / np.linalg.norm(n, axis=-1, keepdims=True), 0.8)
            a, b = evaluate(grasp, kernel="numba"), evaluate(grasp, kernel="numpy")
            assert np.array_equal(a.force_closure, b.force_closure)
            assert np.array_equal(np.isfinite(a.combination_e), np.isfinite(b.combination_e))
            np.testing.assert_allclose(a.d_min, b.d_min, rtol=1e-6, atol=1e-9)
            if m == 2:
                assert not np.any(a.force_closure)  # two hard contacts: never force closure


@pytest.mark.parametrize("shape, sampler", [("box", "facet"), ("cylinder", "antipodal"), ("box", "antipodal")])
def test_symmetric_objects_need_no_reference_and_match_it(shape, sampler):
    """Box facets and antipodal grasps of symmetric shapes: combinations centred on the origin (c = 0)
    and confocal roots at the pole are frequent there. The lane kernels settle all of them (no grasp
    left to the numpy reference) and agree with the reference: same verdicts, d_min to 1e-9."""
    from ellipgrasp.mesh import SHAPES, mesh_object
    from ellipgrasp.mesh.sampling import antipodal_grasps
    from ellipgrasp.methods.compiled import COUNTS, reference_share

    obj = mesh_object(SHAPES[shape](), shape)
    sample = facet_grasps if sampler == "facet" else antipodal_grasps
    g = sample(obj, 4, 3000, 0.5, 1.0, 0.0, 3)
    before = dict(COUNTS)
    fast = evaluate(g, early_rejection=True, kernel="numba")
    verdict = ellipsoid_force_closure(g)
    assert reference_share(before) == 0.0
    slow = evaluate(g, early_rejection=True, kernel="numpy")
    np.testing.assert_array_equal(fast.force_closure, slow.force_closure)
    np.testing.assert_array_equal(verdict, slow.force_closure)
    np.testing.assert_allclose(fast.quality, slow.quality, rtol=1e-9, atol=1e-12)
    # every value, where the exact distance's multiplier sits at a degenerate pole (box facets: about 8 %
    # of grasps), where the root search can settle on a wrong branch: the kernels must catch it and
    # solve it by deflation
    from ellipgrasp.studies.bench_workloads import sample

    few = sample(obj, sampler, 4, 400, 1000)  # the bench's grasps (box facets: several such grasps in these)
    before = dict(COUNTS)
    full = evaluate(few, kernel="numba")
    assert reference_share(before) == 0.0  # the multiplier at the pole is settled by deflation too
    assert_same(full, evaluate(few, kernel="numpy"))


def test_confocal_root_at_the_pole_by_deflation():
    """A diagonal ellipsoid S = diag(l) (its own tridiagonal form) whose centre has no component along
    the smallest axis: no confocal root on the branch, d2 along that axis, sqrt(l1 (m - e)) in closed
    form; with a small component the root sits next to the pole, and d2 equals the value from the
    secular equation solved independently (scipy's brentq in the gap x = l1 - s)."""
    from scipy.optimize import brentq

    from ellipgrasp.methods._kernels.pole import centre_distance, near_pole_d2

    lam = np.array([0.05, 0.3, 0.7, 1.1, 1.6, 2.4])
    level = 4.0
    for g1 in (0.0, 1e-9, 1e-5, 1e-3):
        c = np.array([g1, 0.2, -0.3, 0.25, 0.1, -0.4])
        e = float(np.sum(c * c / lam))
        d2 = near_pole_d2(lam.copy(), np.zeros(6), c, level)
        if g1 == 0.0:
            expected = np.sqrt(lam[0] * (level - e))
        else:
            def gap(x):
                return g1 * g1 / x + np.sum(c[1:] ** 2 / (lam[1:] - lam[0] + x)) - level

            x = brentq(gap, 1e-300, 10.0, xtol=1e-300, rtol=1e-15)
            u = c / (lam - lam[0] + x)
            u /= np.linalg.norm(u)
            a, b = np.sum(u * u / lam), np.sum(c / lam * u)
            expected = (np.sqrt(b * b + a * (level - e)) - b) / a
        assert d2 == pytest.approx(expected, rel=1e-9)
    S = np.diag(lam)
    assert centre_distance(S, level) == pytest.approx(np.sqrt(level * lam[0]), rel=1e-12)


def test_the_smallest_eigenpair_does_not_read_its_work_arrays():
    """The deflation's eigenpair gets work arrays from np.empty; whatever they hold (here NaN, which
    CI's fresh process once had, turning the pole test's d2 into -inf) the pair is that of
    diag(l): l1 and the first axis."""
    from ellipgrasp.methods._kernels.pole import _smallest_pair

    lam = np.array([0.05, 0.3, 0.7, 1.1, 1.6, 2.4])
    B, L, v, y = np.full((6, 6), np.nan), np.full((6, 6), np.nan), np.full(6, np.nan), np.full(6, np.nan)
    l1, ok = _smallest_pair(lam.copy(), np.zeros(5), B, L, v, y)
    assert ok and l1 == pytest.approx(lam[0], rel=1e-14)
    np.testing.assert_allclose(np.abs(v), np.eye(6)[0], atol=1e-12)


def test_a_tangent_line_gives_the_same_d1_on_both_sides_of_rounding():
    """A d1 line exactly tangent to the ellipsoid (diagonal S = diag(mu), level m = e - q^2 / p with
    q = c^T A u, p = u^T A u): one ulp more or less of m changes whether the line meets the ellipsoid
    in floating point, but both the kernel's and the reference's line distance give the tangent
    point's -q / p. And the grasp that showed it (four contacts on a cylinder's top face, normals
    along its axis: tangent lines by symmetry) has every value equal in the kernels and the reference."""
    from ellipgrasp.methods._kernels.linalg import tri_factor
    from ellipgrasp.methods._kernels.roots import line
    from ellipgrasp.methods._measures import line_distance

    mu = np.array([0.4, 0.9, 1.3, 2.0, 2.6, 3.1])
    c = np.array([0.7, -0.2, 0.5, 0.3, -0.6, 0.4])
    h = c / mu
    u = h / np.linalg.norm(h)
    p, q, e = np.sum(u * u / mu), np.sum(c * u / mu), np.sum(c * c / mu)
    tangent = e - q * q / p
    ip, lr = np.empty(6), np.empty(6)
    assert tri_factor(mu.copy(), np.zeros(6), 6, 0.0, 0.0, ip, lr)
    for level in (np.nextafter(tangent, 0.0), tangent, np.nextafter(tangent, np.inf)):
        got = line(mu, np.zeros(6), 6, level, e, h, np.linalg.norm(h), u, ip, lr, np.empty(6))
        assert got == pytest.approx(-q / p, rel=1e-12)
        ref = line_distance(1.0 / mu, c, h, e, level, np.array(99.0))
        assert ref == pytest.approx(-q / p, rel=1e-12)
    points = np.array([[-0.020479, 0.010946, 0.06], [0.020479, -0.010946, 0.06],
                       [-0.020479, -0.010946, 0.06], [0.002276, -0.023109, 0.06]])
    g = Grasp(points, np.tile([0.0, 0.0, -1.0], (4, 1)), 0.5, 5.0)
    assert_same(evaluate(g, kernel="numba"), evaluate(g, kernel="numpy"))


def test_exact_distance_at_the_pole_by_deflation_and_in_the_reference():
    """A diagonal S = diag(mu) whose centre has (almost) no component g1 along the smallest axis: the
    distance's multiplier sits at (or next to) the pole t = -mu1. With g1 = 0 the nearest point has
    the free component z1^2 = (m - R0) / mu1 (R0 = sum_k>1 mu_k g_k^2 / (mu_k - mu1)^2), distance
    mu1 sqrt(z1^2 + sum_k>1 (g_k / (mu_k - mu1))^2) in closed form; with a small g1 the root x = t + mu1
    of the secular equation solved independently (brentq). The kernel's deflation and the numpy
    reference (whose bracket once missed such roots, leaving its nearest point off the boundary) both
    give it, and the reference's point lies on the boundary."""
    from scipy.optimize import brentq

    from ellipgrasp.methods._kernels.pole import near_pole_distance
    from ellipgrasp.methods._measures import ellipsoid_distance, nearest_point

    mu = np.array([0.08, 1.9, 2.4, 3.9, 4.5, 6.5])
    level = 4.0
    for g1 in (0.0, 1e-34, 1e-9, 1e-6, 1e-3):
        g = np.array([g1, 0.0, 0.2, -1.25, 0.0, 0.0])
        rest = mu[1:] * g[1:] ** 2 / (mu[1:] - mu[0]) ** 2
        if g1 <= 1e-30:  # no root on the branch (1e-34: below rounding of |g|)
            z1 = np.sqrt((level - np.sum(rest)) / mu[0])
            expected = mu[0] * np.sqrt(z1**2 + np.sum((g[1:] / (mu[1:] - mu[0])) ** 2))
        else:
            def secular(x):
                return mu[0] * g1**2 / x**2 + np.sum(mu[1:] * g[1:] ** 2 / (mu[1:] - mu[0] + x) ** 2) - level

            x = brentq(secular, 1e-150, mu[0], xtol=1e-300, rtol=1e-15)
            expected = (mu[0] - x) * np.sqrt((g1 / x) ** 2 + np.sum((g[1:] / (mu[1:] - mu[0] + x)) ** 2))
        assert near_pole_distance(mu.copy(), np.zeros(6), g.copy(), level) == pytest.approx(expected, rel=1e-9)
        assert float(ellipsoid_distance(1.0 / mu, g, level)) == pytest.approx(expected, rel=1e-9)
        point = nearest_point(1.0 / mu, g, level)
        assert np.sum((point - g) ** 2 / mu) == pytest.approx(level, rel=1e-12)


def test_a_few_grasps_alone_equal_the_lanes_and_the_reference():
    """Fewer than LANES_FROM spatial grasps run one at a time (no lanes): their verdicts and d_min equal
    those of the same grasps inside a lane batch and the reference's, one grasp and a few."""
    from ellipgrasp.methods._kernels.driver import LANES_FROM

    g = random_grasps(400, 4, seed=77)
    batch = evaluate(g, early_rejection=True)
    verdicts = ellipsoid_force_closure(g)
    slow = evaluate(g, early_rejection=True, kernel="numpy")
    np.testing.assert_array_equal(batch.force_closure, slow.force_closure)
    np.testing.assert_allclose(batch.quality, slow.quality, rtol=1e-9, atol=1e-12)
    for first in range(0, 40, LANES_FROM - 1):
        part = slice(first, first + LANES_FROM - 1)
        few = evaluate(g[part], early_rejection=True)
        np.testing.assert_array_equal(few.force_closure, batch.force_closure[part])
        np.testing.assert_allclose(few.quality, batch.quality[part], rtol=1e-12, atol=1e-15)
        np.testing.assert_array_equal(ellipsoid_force_closure(g[part]), verdicts[part])
    one = evaluate(g[3], early_rejection=True)
    assert bool(one.force_closure) == bool(batch.force_closure[3])
    assert float(one.quality) == pytest.approx(float(batch.quality[3]), rel=1e-12, abs=1e-15)


def test_first_compilation_says_so_once(capsys):
    """A compilation of an ellipgrasp function prints one line on stderr, once per process; numba
    raises no such event for loads from its cache (nor for functions of other packages)."""
    import numba
    from numba.core import event

    from ellipgrasp.methods._kernels.notice import LISTENER, MESSAGE, FirstCompile

    def probe(x):
        return x + 1

    def other(x):
        return x + 2

    probe.__module__ = "ellipgrasp.probe"
    listener, said = FirstCompile(), LISTENER.said
    LISTENER.said = True  # the package's own listener stays quiet here
    event.register("numba:compile", listener)
    try:
        numba.njit(other)(1)
        assert MESSAGE not in capsys.readouterr().err
        numba.njit(probe)(1)
        numba.njit(probe)(2.0)
        assert capsys.readouterr().err.count(MESSAGE) == 1
    finally:
        event.unregister("numba:compile", listener)
        LISTENER.said = said


def test_reference_share_counts_since_a_snapshot(monkeypatch):
    """reference_share: deferred / grasps since the snapshot (all counted without one), 0 before any
    grasp; the counts here are set by hand."""
    from ellipgrasp.methods import compiled

    monkeypatch.setattr(compiled, "COUNTS", {"grasps": 100, "deferred": 3})
    assert compiled.reference_share() == pytest.approx(0.03, rel=1e-15)
    assert compiled.reference_share({"grasps": 40, "deferred": 1}) == pytest.approx(2 / 60, rel=1e-15)
    assert compiled.reference_share({"grasps": 100, "deferred": 3}) == 0.0
    monkeypatch.setattr(compiled, "COUNTS", {"grasps": 0, "deferred": 0})
    assert compiled.reference_share() == 0.0


def test_screening_scores_of_a_model_without_kernels_come_from_the_reference():
    """The "tight" cone model has no compiled terms: its screening scores are evaluate's (early
    rejection) values, verdict for verdict and d_min to rounding, with a reference point off the
    origin and max force 1 (the scores have no min force; this model takes one only up to 0.3768 of
    the max force)."""
    from ellipgrasp.methods.compiled import KERNEL_MODELS, screening_scores

    assert "tight" not in KERNEL_MODELS
    obj = demo_object()
    g = facet_grasps(obj, 4, 200, 0.6, 1.0, seed=5)
    center = obj.center + np.array([0.004, -0.003, 0.002])
    g = Grasp(g.points, g.normals, 0.6, 1.0, torque_scale=obj.torque_scale, center=center)
    exact = evaluate(g, cone="tight", early_rejection=True)
    quality, verdict = screening_scores(g.points, g.normals, center, obj.torque_scale, 0.6, 1.0, cone="tight")
    np.testing.assert_array_equal(verdict, exact.force_closure)
    np.testing.assert_allclose(quality, exact.quality, rtol=1e-12, atol=1e-12)
    assert 0 < verdict.sum() < len(verdict)


def test_grasps_the_kernels_flag_are_the_references_in_every_mode(monkeypatch):
    """Every other grasp flagged by hand (status 1, as the kernels flag a nearly singular matrix or an
    unsettled root): the batch equals the numpy reference, with early rejection too, where a flagged
    rejected grasp keeps its rejection margin (not its d_min), and the flagged grasps are counted."""
    from ellipgrasp.methods import _kernels, compiled

    real_run = _kernels.run

    def flagging_run(combos, mode, **inputs):
        res, per, _ = real_run(combos, mode, **inputs)
        res[-1, ::2] = 1.0
        res[:-1, ::2] = np.nan  # what the reference must replace
        if mode == _kernels.FULL:
            per[:, ::2] = np.nan
        return res, per, int(np.count_nonzero(res[-1] == 1.0))

    g = random_grasps(300, 4, seed=21)
    monkeypatch.setattr(_kernels, "run", flagging_run)
    monkeypatch.setattr(compiled, "COUNTS", {"grasps": 0, "deferred": 0})
    early = evaluate(g, early_rejection=True)
    reference = evaluate(g, early_rejection=True, kernel="numpy")
    np.testing.assert_array_equal(early.force_closure, reference.force_closure)
    np.testing.assert_allclose(early.quality, reference.quality, rtol=1e-9, atol=1e-12)
    rejected = ~reference.force_closure[::2]
    assert rejected.sum() > 50  # flagged rejected grasps: their margin differs from their d_min
    assert not np.allclose(reference.quality[::2][rejected], evaluate(g[::2][rejected], kernel="numpy").quality)
    assert compiled.COUNTS == {"grasps": 300, "deferred": 150}
    assert_same(evaluate(g), evaluate(g, kernel="numpy"))
