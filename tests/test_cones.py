"""Cone models: the paper's ellipsoids, the single inscribed one, custom lists, pyramids."""

import numpy as np
import pytest

from ellipgrasp import EllipsoidCone, Grasp
from ellipgrasp.cones import (
    contact_ellipsoids,
    ellipsoid_support,
    inscribed_ellipsoid,
    pyramid_edges,
    pyramid_vertices,
    resolve_cone,
)

MU, F = 0.5, 5.0


def one_contact(mu=MU, fmax=F, fmin=0.0):
    return Grasp([[0.0, 0.0, 0.0]], [[0.0, 0.0, 1.0]], mu, fmax, fmin)


def test_paper_model_matches_eqs_15_16():
    """S1 = (fmax, mu fmax / sqrt 2, fmax / sqrt 2), S2 = (fmax / 2, fmax, fmax / 2)."""
    o, a, c = EllipsoidCone("paper").parameters(np.array([MU]), np.array([F]), np.array([0.0]))
    np.testing.assert_allclose(o[0], [F, F / 2])
    np.testing.assert_allclose(a[0], [MU * F / np.sqrt(2), F])
    np.testing.assert_allclose(c[0], [F / np.sqrt(2), F / 2])


def side_direction(mu, phi=0.3):
    """Outward unit normal of the cone's side plane at azimuth phi (contact frame n = z)."""
    t = np.array([np.cos(phi), np.sin(phi), 0.0])
    v = t - mu * np.array([0.0, 0.0, 1.0])
    return v / np.linalg.norm(v)


def test_paper_ellipsoids_touch_cone_side_and_planes():
    """S1's support on the side plane is 0 (tangent); S2 touches f_n = 0 and f_n = fmax."""
    centers, shapes = contact_ellipsoids(one_contact(), EllipsoidCone("paper"))
    h_side = ellipsoid_support(centers[0, 0], shapes[0, 0], side_direction(MU))
    assert abs(h_side) < 1e-12
    down, up = np.array([0.0, 0, -1.0]), np.array([0.0, 0, 1.0])
    assert abs(ellipsoid_support(centers[0, 1], shapes[0, 1], down)) < 1e-12
    assert abs(ellipsoid_support(centers[0, 1], shapes[0, 1], up) - F) < 1e-12


def sample_common_set(centers, shapes, count, rng):
    """Rejection samples of the common set of ellipsoids (one contact)."""
    box = F * 2.0
    pts = rng.uniform(-box, box, size=(count, 3))
    inside = np.ones(count, dtype=bool)
    for c, Q in zip(centers, shapes):
        d = pts - c
        inside &= np.einsum("bi,ij,bj->b", d, np.linalg.inv(Q), d) <= 1.0
    return pts[inside]


@pytest.mark.parametrize("name", ["paper", "single"])
def test_common_set_lies_inside_truncated_cone(name):
    """Every point of the model's common set satisfies |f_t| <= mu f_n, 0 <= f_n <= fmax."""
    rng = np.random.default_rng(0)
    centers, shapes = contact_ellipsoids(one_contact(), EllipsoidCone(name))
    pts = sample_common_set(centers[0], shapes[0], 1_000_000, rng)
    assert len(pts) > 1000
    fn, ft = pts[:, 2], np.linalg.norm(pts[:, :2], axis=1)
    assert np.all(ft <= MU * fn + 1e-9) and np.all(fn >= -1e-9) and np.all(fn <= F + 1e-9)


def test_paper_model_excludes_small_normal_forces():
    """The paper's common set starts at f_n = (1 - 1/sqrt 2) fmax (docs/method.md#paper-two-ellipsoid-model)."""
    rng = np.random.default_rng(1)
    centers, shapes = contact_ellipsoids(one_contact(), EllipsoidCone("paper"))
    pts = sample_common_set(centers[0], shapes[0], 400_000, rng)
    assert pts[:, 2].min() >= (1 - 2 ** -0.5) * F - 1e-9
    assert pts[:, 2].min() < (1 - 2 ** -0.5) * F + 0.05 * F


def test_single_model_is_largest_inscribed_ellipsoid():
    """Brute force over the normal semi-axis: the volume a^2 c of top- and side-tangent ellipsoids peaks at fmax/4."""
    c = np.linspace(1e-4, F / 2, 20001)
    a2 = MU**2 * ((F - c) ** 2 - c**2)
    best = c[np.argmax(a2 * c)]
    o, a, cc = inscribed_ellipsoid(np.array(MU), np.array(F), np.array(0.0))
    assert abs(cc - best) < 1e-3 and abs(o - (F - best)) < 1e-3
    np.testing.assert_allclose(a, MU * F / np.sqrt(2))
    # planar: area a c peaks at fmax / 3
    best2 = c[np.argmax(np.sqrt(a2) * c)]
    assert abs(inscribed_ellipsoid(np.array(MU), np.array(F), np.array(0.0), dim=2)[2] - best2) < 1e-3


def test_single_model_respects_min_force():
    """With a large min_force the single ellipsoid sits between min_force and max_force."""
    o, a, c = inscribed_ellipsoid(np.array(MU), np.array(F), np.array(0.8 * F))
    np.testing.assert_allclose([o - c, o + c], [0.8 * F, F])
    assert a**2 + MU**2 * c**2 <= MU**2 * o**2 + 1e-12


def test_custom_list_is_used_for_every_contact():
    """A list of triples becomes a custom model with k = len(list)."""
    cone = resolve_cone([(1.0, 0.2, 0.5), (2.0, 0.3, 0.4), (1.5, 0.1, 0.1)])
    assert cone.name == "custom" and cone.count == 3
    o, a, c = cone.parameters(np.ones((2, 4)), np.ones((2, 4)), np.zeros((2, 4)))
    assert o.shape == (2, 4, 3)
    np.testing.assert_array_equal(a[1, 2], [0.2, 0.3, 0.1])


@pytest.mark.parametrize(
    "name, ellipsoids, message",
    [
        ("cubic", (), r"^cone must be one of 'paper' \| 'single' \| 'tight' \| a list of \(offset, tangential, normal\) "
                      r"triples; got 'cubic'\.$"),
        ("paper", ((1.0, 0.2, 0.5),), r"^cone 'paper' takes no ellipsoids; name a list of triples 'custom'\.$"),
        ("custom", (), r"^cone must be a non-empty list of \(offset, tangential, normal\) triples; got shape \(0,\)\.$"),
        ("custom", ((1.0, 0.2),), r"^cone must be a non-empty list of .* triples; got shape \(1, 2\)\.$"),
        ("custom", (1.0, 0.2, 0.5), r"^cone must be a non-empty list of .* triples; got shape \(3,\)\.$"),
        ("custom", (("a", 1.0, 2.0),), r"^cone must be an array of real numbers; got"),
        ("custom", ((1.0, 0.2, 0.5),) * 17, r"^cone must list at most 16 ellipsoids; got 17\.$"),
        ("custom", ((1.0, np.inf, 0.5),), r"^cone must hold finite \(offset, tangential, normal\) values; got NaN or inf\.$"),
        ("custom", ((1.0, 0.2, 0.0),), r"^cone semi-axes \(tangential, normal\) must be > 0; got a value <= 0\.$"),
        ("custom", ((1.0, 0.0, 0.5),), r"^cone semi-axes"),
    ],
)
def test_cone_models_built_directly_are_checked_as_lists_are(name, ellipsoids, message):
    """EllipsoidCone(...) itself refuses what resolve_cone refuses, with the same messages."""
    with pytest.raises(ValueError, match=message):
        EllipsoidCone(name, ellipsoids)


def test_custom_triples_are_kept_as_float_tuples():
    """Integers, numpy arrays and lists become a tuple of float triples (hashable, so the model can be
    compared and cached); sixteen ellipsoids are allowed."""
    cone = EllipsoidCone("custom", np.array([[1, 2, 3], [4, 5, 6]]))
    assert cone.ellipsoids == ((1.0, 2.0, 3.0), (4.0, 5.0, 6.0)) and type(cone.ellipsoids[0][0]) is float
    assert hash(cone) == hash(EllipsoidCone("custom", [[1.0, 2.0, 3.0], [4.0, 5.0, 6.0]]))
    assert EllipsoidCone("custom", ((1.0, 0.2, 0.5),) * 16).count == 16


def test_the_tight_model_needs_a_small_minimum_force():
    """Its side ellipsoid reaches down to f_n = o - c = 1.3768 - 1 = 0.3768 max_force: a larger
    min_force is refused (naming the bound and the alternative); 0.37 and the bound itself are
    accepted. Its parameters are TIGHT_TRIPLES in units of (max_force, friction max_force, max_force)."""
    tight = EllipsoidCone("tight")
    offset, tangential, normal = tight.parameters(np.array([0.5]), np.array([2.0]), np.array([0.74]))
    np.testing.assert_allclose(offset, [[2.0 * 1.3768, 2.0 * 0.6984]])
    np.testing.assert_allclose(tangential, [[0.5 * 2.0 * 0.9463, 0.5 * 2.0 * 1.5]])
    np.testing.assert_allclose(normal, [[2.0 * 1.0, 2.0 * 0.3016]])
    tight.parameters(np.array([0.5]), np.array([1.0]), np.array([1.3768 - 1.0]))  # the bound itself
    with pytest.raises(ValueError, match=r"^cone 'tight' needs min_force <= 0\.377 x max_force; use cone='single'\.$"):
        tight.parameters(np.array([0.5, 0.5]), np.array([2.0, 2.0]), np.array([0.0, 0.76]))


@pytest.mark.parametrize(
    "cone, message",
    [
        ("cubic", r"cone must be one of 'paper' \| 'single'"),
        ([(1.0, 0.2)], r"cone must be a non-empty list of \(offset, tangential, normal\) triples"),
        ([], r"cone must be a non-empty list"),
        ([(1.0, -0.2, 0.5)], r"semi-axes \(tangential, normal\) must be > 0"),
        ([(1.0, np.nan, 0.5)], r"finite"),
        ([("a", 1, 2)], r"cone must be an array of real numbers; got"),
        (3.0, r"^cone must be one of .* triples; got float\.$"),
        ([(1.0, 0.2, 0.5)] * 17, r"^cone must list at most 16 ellipsoids; got 17\.$"),
    ],
)
def test_bad_cone_models_are_rejected(cone, message):
    """Unknown names and malformed ellipsoid lists raise ValueError."""
    with pytest.raises(ValueError, match=message):
        resolve_cone(cone)


def test_inscribed_pyramid_edges_lie_on_cone():
    """Each inscribed edge has normal component 1 and tangential length mu."""
    g = one_contact()
    e = pyramid_edges(g, 6)[0]
    np.testing.assert_allclose(e[:, 2], 1.0)
    np.testing.assert_allclose(np.linalg.norm(e[:, :2], axis=1), MU)


def test_pyramid_edges_go_round_from_the_first_tangent_towards_the_second():
    """With the first tangent x about the normal z (the second is n x t1 = y), edge k is (mu cos th_k, mu sin th_k, 1) for
    th_k = 2 pi k / sides, in that order (five sides: the set has no mirror symmetry to hide a
    flipped direction); six sides unless told."""
    g = Grasp([[0.0, 0.0, 0.0]], [[0.0, 0.0, 1.0]], MU, F, tangents=[[1.0, 0.0, 0.0]])
    theta = 2.0 * np.pi * np.arange(5) / 5
    expected = np.stack([MU * np.cos(theta), MU * np.sin(theta), np.ones(5)], axis=-1)
    np.testing.assert_allclose(pyramid_edges(g, 5)[0], expected, atol=1e-15)
    assert pyramid_edges(g).shape == (1, 6, 3)


def test_circumscribed_pyramid_faces_touch_cone():
    """Mid-points of adjacent circumscribed edges lie on the circular cone."""
    e = pyramid_edges(one_contact(), 6, circumscribed=True)[0]
    mid = 0.5 * (e + np.roll(e, -1, axis=0))
    np.testing.assert_allclose(np.linalg.norm(mid[:, :2], axis=1), MU * mid[:, 2])


def test_pyramid_vertices_apex_or_truncated():
    """min_force 0 gives the apex plus the tops; min_force > 0 both ends of each edge; six sides
    unless told."""
    assert pyramid_vertices(one_contact(), 6).shape == (1, 7, 3)
    assert pyramid_vertices(one_contact()).shape == (1, 7, 3)
    np.testing.assert_allclose(np.linalg.norm(pyramid_vertices(one_contact())[0, 1:, :2], axis=1), MU * F)  # inscribed
    v = pyramid_vertices(one_contact(fmin=1.0), 6)
    assert v.shape == (1, 12, 3)
    np.testing.assert_allclose(v[0, :6, 2], 1.0)
    np.testing.assert_allclose(v[0, 6:, 2], F)


def test_planar_pyramid_is_two_edges():
    """A planar cone is exactly the two edges n +- mu t."""
    g = Grasp([[0.0, 0.0]], [[0.0, 1.0]], MU)
    np.testing.assert_allclose(pyramid_edges(g, 6)[0], [[-MU, 1.0], [MU, 1.0]])


@pytest.mark.parametrize("name", ["single", "paper", "tight"])
def test_common_set_lies_inside_the_truncated_cone(name):
    # rejection-sample the box around the cone; every point inside all the model's ellipsoids must
    # satisfy |f_t| <= mu f_n <= mu max_force
    from ellipgrasp.cones import resolve_cone

    mu, fmax = 0.6, 2.0
    offset, tangential, normal = resolve_cone(name).parameters(np.array([mu]), np.array([fmax]), np.zeros(1))
    rng = np.random.default_rng(4)
    f = rng.uniform([-mu * fmax, -mu * fmax, -0.2], [mu * fmax, mu * fmax, 1.2 * fmax], size=(200000, 3))
    ft2 = f[:, 0] ** 2 + f[:, 1] ** 2
    inside_all = np.all(ft2[:, None] / tangential[0] ** 2 + (f[:, 2:3] - offset[0]) ** 2 / normal[0] ** 2 <= 1.0, axis=1)
    assert inside_all.sum() > 1000
    fin = f[inside_all]
    assert np.all(np.sqrt(fin[:, 0] ** 2 + fin[:, 1] ** 2) <= mu * fin[:, 2] + 1e-9)
    assert np.all(fin[:, 2] <= fmax + 1e-9)


def test_model_fit_closed_forms():
    from ellipgrasp.cones import model_fit

    single = model_fit("single", 0.5)  # (4/3 pi a^2 c) / (pi mu^2 fmax^3 / 3) with a^2 = mu^2 / 2, c = 1/4
    assert single["volume_share"] == pytest.approx(0.5, abs=1e-6)
    assert single["lowest_force"] == pytest.approx(0.5, abs=1e-4)
    paper = model_fit("paper", 0.5)
    assert paper["lowest_force"] == pytest.approx(1 - 1 / np.sqrt(2), abs=1e-4)  # S1's bottom
    tight = model_fit("tight", 0.5)
    assert tight["volume_share"] > paper["volume_share"] > single["volume_share"]
    assert tight["outside_share"] == 0.0 and paper["outside_share"] == 0.0


def test_ellipsoid_support_batched_and_thin():
    """h(u) = u.c + sqrt(u^T Q u) for a batch of ellipsoids and directions at once (each row its own
    value, not a sum over the batch), including a thin ellipsoid with u^T Q u < 1 (its square
    root, not clipped at 1)."""
    centers = np.array([[1.0, 0.0, 0.0], [0.0, 2.0, -1.0]])
    shapes = np.array([np.diag([0.04, 0.01, 0.09]), np.diag([4.0, 1.0, 0.25])])
    directions = np.array([[0.0, 0.0, 1.0], [0.6, 0.8, 0.0]])
    expected = [0.0 + np.sqrt(0.09), 1.6 + np.sqrt(0.36 * 4.0 + 0.64 * 1.0)]
    np.testing.assert_allclose(ellipsoid_support(centers, shapes, directions), expected, rtol=1e-14)


def _section_radius(triples, h):
    """Radius of the common set's section at normal force h: the smallest ellipse half-width."""
    widths = [a * np.sqrt(max(1.0 - ((h - o) / c) ** 2, 0.0)) if abs(h - o) <= c else -np.inf for o, a, c in triples]
    return min(widths)


def test_model_fit_shares_by_quadrature():
    """volume_share and outside_share of a custom model that sticks out of the cone, against scipy's
    adaptive quadrature of the section areas (pi r^2 inside and outside the cone's disc of radius
    mu h); shares and gaps do not depend on the max force, and a model inside the cone has none
    outside."""
    from scipy.integrate import quad

    from ellipgrasp.cones import model_fit

    mu, fmax = 0.8, 2.0
    triples = [(1.2, 1.1, 0.8)]  # in units of the max force: from f_n = 0.4 up, wider than the cone at every f_n up to 1
    scaled = EllipsoidCone("custom", tuple((o * fmax, a * fmax, c * fmax) for o, a, c in triples))
    inside = quad(lambda h: min(max(_section_radius(triples, h), 0.0), mu * h) ** 2, 0, 1, points=[0.4, 1.0], limit=200)[0]
    outside = quad(lambda h: max(_section_radius(triples, h) ** 2 - (mu * h) ** 2, 0.0) if _section_radius(triples, h) > 0
                   else 0.0, 0, 1, points=[0.4], limit=200)[0]
    cone = mu**2 / 3
    fit = model_fit(scaled, mu, max_force=fmax)
    assert fit["ellipsoids"] == 1
    assert fit["volume_share"] == pytest.approx(inside / cone, rel=1e-5)
    assert fit["outside_share"] == pytest.approx(outside / cone, rel=1e-5) and fit["outside_share"] > 0.05
    assert fit["lowest_force"] == pytest.approx(0.4, abs=1e-4)  # o - c in units of the max force
    unit = model_fit(EllipsoidCone("custom", tuple(triples)), mu, max_force=1.0)
    for key in ("volume_share", "outside_share", "largest_gap", "lowest_force"):
        assert fit[key] == pytest.approx(unit[key], rel=1e-6)


def _largest_gap_brute(o, a, c, mu, count=20001):
    """Largest distance from the cone's section outline (side f_t = mu f_n and top f_n = 1) to the
    ellipse (f_n - o)^2 / c^2 + f_t^2 / a^2 <= 1, by the distance to a dense sampling of its
    boundary (points inside the ellipse have gap 0)."""
    angles = np.linspace(0.0, np.pi, count)
    boundary = np.stack([o + c * np.cos(angles), a * np.sin(angles)], axis=1)
    edge = np.linspace(0.0, 1.0, 801)[:, None]
    outline = np.concatenate([edge * [1.0, mu], [1.0, 0.0] + edge * [0.0, mu]])
    inside = ((outline[:, 0] - o) / c) ** 2 + (outline[:, 1] / a) ** 2 <= 1.0
    gaps = np.min(np.linalg.norm(outline[:, None, :] - boundary[None], axis=-1), axis=1)
    return float(np.max(np.where(inside, 0.0, gaps)))


@pytest.mark.parametrize("mu", [0.5, 1.2])
def test_model_fit_largest_gap_of_the_single_ellipsoid(mu):
    """The single inscribed ellipsoid (o = 3/4, c = 1/4, a = mu / sqrt 2 at max force 1): its largest
    gap is the distance from the cone's apex region to the ellipse, found here by brute force."""
    from ellipgrasp.cones import model_fit

    expected = _largest_gap_brute(0.75, mu / np.sqrt(2), 0.25, mu)
    assert model_fit("single", mu, max_force=3.0)["largest_gap"] == pytest.approx(expected, rel=2e-3)


def test_model_fit_of_models_that_hold_or_miss_the_cone():
    """A custom ellipsoid that holds the whole truncated cone fills it (share 1, no gap, some of it
    outside); one entirely above the max force holds nothing of it (share 0, gap 1, no lowest force);
    the defaults are friction 0.5, max force 1 and 20,001 samples."""
    from ellipgrasp.cones import model_fit

    holds = model_fit(EllipsoidCone("custom", ((0.5, 2.0, 0.75),)), 0.5)  # covers f_n in [-0.25, 1.25], radius >= 1.1
    assert holds["volume_share"] == pytest.approx(1.0, abs=1e-12) and holds["largest_gap"] == 0.0
    assert holds["outside_share"] > 1.0 and holds["lowest_force"] == 0.0
    misses = model_fit(EllipsoidCone("custom", ((3.0, 1.0, 1.0),)), 0.5)  # f_n in [2, 4]: above the cone
    assert misses["volume_share"] == 0.0 and misses["largest_gap"] == 1.0 and misses["lowest_force"] is None
    assert model_fit("paper") == model_fit("paper", 0.5, max_force=1.0, samples=20001)
    assert model_fit("paper") != model_fit("paper", 0.6) and model_fit("single", max_force=1.0) == model_fit("single", 0.5)


@pytest.mark.parametrize("a", [0.6, 1.5])
def test_model_fit_largest_gap_at_the_top_corner(a):
    """A low ellipsoid (o = 0.3, c = 0.5 in units of the max force) holds the apex but falls short of
    the cone's top corner (1, mu): the largest gap is that corner's distance to the ellipse, by brute
    force; at max force 2 the same share (the gap is reported / max_force). The wide one (a = 1.5)
    is wider than mu at f_n = mu, which must not count the corner as inside."""
    from ellipgrasp.cones import model_fit

    o, c, mu, fmax = 0.3, 0.5, 0.7, 2.0
    expected = _largest_gap_brute(o, a, c, mu)
    fit = model_fit(EllipsoidCone("custom", ((o * fmax, a * fmax, c * fmax),)), mu, max_force=fmax)
    assert fit["largest_gap"] == pytest.approx(expected, rel=1e-3) and expected > 0.25  # profile sampled every 50th h
    assert fit["lowest_force"] == 0.0  # the ellipsoid reaches below f_n = 0


def test_model_fit_lowest_force_on_the_grid():
    """The single ellipsoid's bottom o - c = 1/2 is a grid point of the 20,001 samples (its section
    radius is exactly 0 there, and still counts as present)."""
    from ellipgrasp.cones import model_fit

    assert model_fit("single", 0.5)["lowest_force"] == pytest.approx(0.5, abs=1e-12)
