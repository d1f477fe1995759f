"""Contact sampling: surface points, interpolated normals, area weighting, antipodal pairs."""

import numpy as np
import pytest
import trimesh
from test_mesh import L_BOXES, l_prism

from ellipgrasp import evaluate
from ellipgrasp.mesh import demo_object, facet_grasps, mesh_object
from ellipgrasp.mesh.sampling import (
    antipodal_grasps,
    antipodal_pairs,
    embree_available,
    first_hits,
    in_both_cones,
    surface_contacts,
    surface_grasps,
)


def sphere():
    return mesh_object(trimesh.creation.icosphere(subdivisions=4, radius=0.05), "sphere")


def test_surface_points_on_the_mesh_with_inward_normals():
    obj = sphere()
    g = surface_grasps(obj, 3, 200, seed=1)
    assert g.batch_shape == (200,)
    r = np.linalg.norm(g.points - obj.center, axis=-1)
    assert np.all(np.abs(r - 0.05) < 0.05 * 2e-3)  # on the faceted sphere (chord depth < 0.1 %)
    radial = (g.points - obj.center) / r[..., None]
    assert np.all(np.sum(g.normals * radial, axis=-1) < -0.999)  # interpolated normals point inward
    again = surface_grasps(obj, 3, 200, seed=1)
    assert np.array_equal(again.points, g.points)


def test_area_weighting():
    # a 1 x 1 x 4 box: the four long faces hold 16 of the 18 area units
    obj = mesh_object(trimesh.creation.box(extents=(1.0, 1.0, 4.0)), "box")
    p, n = surface_contacts(obj, 20000, np.random.default_rng(2))
    on_ends = np.abs(np.abs(p[:, 2]) - 2.0) < 1e-9
    assert on_ends.mean() == pytest.approx(2 / 18, abs=0.01)
    assert np.allclose(np.abs(n[on_ends, 2]), 1.0)


def assert_pairs_in_both_cones(g, friction):
    """The line between each grasp's first two contacts lies within atan(friction) of both inward normals."""
    d = g.points[:, 1] - g.points[:, 0]
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    limit = 1 / np.sqrt(1 + friction**2)
    assert np.all(np.sum(d * g.normals[:, 0], axis=1) >= limit - 1e-9)
    assert np.all(np.sum(-d * g.normals[:, 1], axis=1) >= limit - 1e-9)


def test_antipodal_pairs_lie_in_both_cones():
    obj = sphere()
    g = antipodal_grasps(obj, 2, 50, friction=0.3, seed=3)
    assert_pairs_in_both_cones(g, 0.3)
    # on a sphere the ray along the inward normal exits diametrically opposite
    assert np.allclose(np.linalg.norm(g.points[:, 1] - g.points[:, 0], axis=1), 0.1, rtol=2e-3)
    four = antipodal_grasps(obj, 4, 40, friction=0.5, seed=4)
    assert four.contact_count == 4
    # an antipodal pair already balances forces; with two more contacts many are force closure
    assert evaluate(four, "exact").force_closure.mean() > evaluate(surface_grasps(obj, 4, 40, 0.5, seed=4),
                                                                   "exact").force_closure.mean()


def test_bad_input_names_the_argument():
    obj = sphere()
    with pytest.raises(ValueError, match="^fingers must be"):
        antipodal_grasps(obj, 1, 5)
    with pytest.raises(ValueError, match="^friction must be"):
        antipodal_grasps(obj, 2, 5, friction=0.0)


def test_too_few_antipodal_pairs_is_a_value_error_saying_what_to_do():
    """With friction 1e-6 a pair must meet a facet of the sphere within a micro-radian of its normal:
    none does in 50 rounds, and the message says how many were found and what to change."""
    with pytest.raises(ValueError, match=r"^found only 0 antipodal pairs of 5 on sphere with friction 1e-06; raise "
                                         r"the friction or sample surface grasps instead\.$"):
        antipodal_grasps(sphere(), 2, 5, friction=1e-6)


def test_antipodal_pairs_found_over_many_rounds_add_up():
    """With friction 0.01 few rays meet a facet of the sphere within atan(0.01) of its normal, so
    the pairs are gathered over several rounds; all of them count, and each lies in both cones."""
    g = antipodal_grasps(sphere(), 2, 40, friction=0.01, seed=5)
    assert g.batch_shape == (40,)
    assert_pairs_in_both_cones(g, 0.01)


@pytest.mark.parametrize("fingers", [2, 3, 4])
def test_antipodal_grasps_defaults_shape_reference_and_seed(fingers):
    """Friction 0.5, max force 1, no min force and seed 0 by default; the pair plus fingers - 2
    surface contacts; the object's centre and torque scale; the same seed gives the same grasps
    (the extra contacts too), seed None fresh ones."""
    obj = mesh_object(trimesh.creation.box(extents=(1.0, 2.0, 3.0)).apply_translation([0.5, -1.0, 2.0]), "box")
    g = antipodal_grasps(obj, fingers, 6)
    assert g.batch_shape == (6,) and g.contact_count == fingers
    np.testing.assert_array_equal(g.friction, 0.5)
    np.testing.assert_array_equal(g.max_force, 1.0)
    np.testing.assert_array_equal(g.min_force, 0.0)
    np.testing.assert_allclose(g.center, np.broadcast_to([0.5, -1.0, 2.0], (6, 3)), atol=1e-12)
    np.testing.assert_allclose(g.torque_scale, 1.0 / np.linalg.norm([0.5, 1.0, 1.5]))
    np.testing.assert_array_equal(g.points, antipodal_grasps(obj, fingers, 6, seed=0).points)
    fresh = antipodal_grasps(obj, fingers, 6, seed=None)
    assert fresh.batch_shape == (6,) and not np.array_equal(fresh.points, g.points)


@pytest.mark.parametrize("options, words", [({"seed": "x"}, r"seed must be an integer >= 0"),
                                            ({"seed": -1}, r"seed must be an integer >= 0"),
                                            ({"count": 10**9}, r"count must be an integer between 1 and 10,000,000"),
                                            ({"count": 2.5}, r"count must be an integer")])
def test_sampling_options_are_validated(options, words):
    """Seeds and counts are checked before anything is drawn (no 10^9-grasp allocation)."""
    obj = demo_object()
    for sampler in (surface_grasps, antipodal_grasps, facet_grasps):
        with pytest.raises(ValueError, match=words):
            sampler(obj, **{"fingers": 3, "count": 10, **options})


#: first_hits' two ways of casting rays: Moller-Trumbore in numpy, and Embree where embreex is installed.
CASTERS = [pytest.param(False, id="numpy"),
           pytest.param(True, id="embree", marks=pytest.mark.skipif(not embree_available(trimesh.creation.box()),
                                                                   reason="embreex is not installed"))]

# One triangle off the axes, in the plane 6x + 3y + 2z = 6: (v1 - v0) x (v2 - v0) = (6, 3, 2), of length 7.
TRIANGLE = np.array([[1.0, 0.0, 0.0], [0.0, 2.0, 0.0], [0.0, 0.0, 3.0]])
TRIANGLE_NORMAL = np.array([6.0, 3.0, 2.0]) / 7.0
# Barycentric weights of targets: inside, 5 % inside each edge, then 5 % outside each edge and past a corner.
INSIDE = ((0.2, 0.3, 0.5), (1 / 3, 1 / 3, 1 / 3), (0.05, 0.475, 0.475), (0.475, 0.05, 0.475), (0.475, 0.475, 0.05))
OUTSIDE = ((-0.05, 0.525, 0.525), (0.525, -0.05, 0.525), (0.525, 0.525, -0.05), (1.5, -0.25, -0.25))


def unit(vectors) -> np.ndarray:
    vectors = np.asarray(vectors, dtype=float)
    return vectors / np.linalg.norm(vectors, axis=-1, keepdims=True)


def triangle_rays():
    """Rays at each target from 2 units in front of the triangle and from a point behind it, one
    pointing away from the triangle and one parallel to its plane; the expected distances (inf: a
    miss) are those from the origins to the targets."""
    targets = np.array(INSIDE + OUTSIDE) @ TRIANGLE
    behind = np.array([-0.4, 0.3, -0.2])  # 6x + 3y + 2z = -1.9 < 6: the back side
    origins = np.vstack([targets + 2.0 * TRIANGLE_NORMAL, np.broadcast_to(behind, targets.shape)])
    directions = np.vstack([np.broadcast_to(-TRIANGLE_NORMAL, targets.shape), unit(targets - behind)])
    expected = np.r_[np.full(len(INSIDE), 2.0), np.full(len(OUTSIDE), np.inf),
                     np.linalg.norm(targets[:len(INSIDE)] - behind, axis=1), np.full(len(OUTSIDE), np.inf)]
    centroid = TRIANGLE.mean(axis=0)
    away = (centroid + 0.5 * TRIANGLE_NORMAL, TRIANGLE_NORMAL)  # the triangle is 0.5 behind the origin
    parallel = (centroid + 0.5 * TRIANGLE_NORMAL, unit(TRIANGLE[1] - TRIANGLE[0]))
    origins = np.vstack([origins, away[0], parallel[0]])
    directions = np.vstack([directions, away[1], parallel[1]])
    return origins, directions, np.r_[expected, np.inf, np.inf], np.vstack([targets, targets])


@pytest.mark.parametrize("embree", CASTERS)
def test_first_hits_on_one_triangle(embree):
    """Rays at points inside a triangle (two well inside, three 5 % inside an edge) hit it there,
    from both sides, at the distance to the aimed point, on the face whose normal is the hand-computed
    (6, 3, 2) / 7; rays at points 5 % outside an edge or past a corner, pointing away from the
    triangle or parallel to its plane miss."""
    mesh = trimesh.Trimesh(TRIANGLE, [[0, 1, 2]], process=False)
    origins, directions, expected, targets = triangle_rays()
    rays, faces, distance = first_hits(mesh, origins, directions, embree=embree)
    np.testing.assert_array_equal(rays, np.flatnonzero(np.isfinite(expected)))
    np.testing.assert_allclose(distance, expected[rays], rtol=1e-9)
    np.testing.assert_allclose(origins[rays] + distance[:, None] * directions[rays], targets[rays], atol=1e-9)
    assert np.all(faces == 0)
    np.testing.assert_allclose(mesh.face_normals[0], TRIANGLE_NORMAL, atol=1e-12)


def test_rays_through_a_triangles_edges_and_corners_hit_it():
    """The numpy caster counts a triangle's boundary in (a closed mesh's ray through a shared edge
    must hit one of its faces): rays straight down at the dyadic points (0, 1/4), (1/4, 0),
    (1/2, 1/2) on its three edges and at its three corners hit at distance 1, exactly."""
    mesh = trimesh.Trimesh([[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]], [[0, 1, 2]], process=False)
    at = np.array([[0.0, 0.25], [0.25, 0.0], [0.5, 0.5], [0.0, 0.0], [1.0, 0.0], [0.0, 1.0]])
    origins = np.column_stack([at, np.ones(len(at))])
    rays, faces, distance = first_hits(mesh, origins, np.tile([0.0, 0.0, -1.0], (len(at), 1)), embree=False)
    np.testing.assert_array_equal(rays, np.arange(len(at)))
    np.testing.assert_array_equal(distance, np.ones(len(at)))
    assert np.all(faces == 0)


def test_embree_is_not_available_where_a_mesh_has_no_ray_caster():
    class NoRays:
        @property
        def ray(self):
            raise ImportError("trimesh's fallback intersector needs rtree")

    assert embree_available(NoRays()) is False


# Walks along rays through the L-shaped prism at the height z = 0.2 (in its 0.5 depth): the surfaces
# crossed, in order, as (point, outward normal), found by hand from the outline. The first ray, along
# (-1, 0.8) from (3.2, -0.5), enters the bar at y = 0, leaves it at y = 1 into the notch, enters the
# arm at x = 1 and leaves it at y = 2, at the parameters 0.625, 1.875, 2.2 and 3.125.
WALKS = [
    ((3.2, -0.5, 0.2), (-1.0, 0.8, 0.0), [((2.575, 0.0, 0.2), (0, -1, 0)), ((1.325, 1.0, 0.2), (0, 1, 0)),
                                          ((1.0, 1.26, 0.2), (1, 0, 0)), ((0.075, 2.0, 0.2), (0, 1, 0))]),
    ((2.0, 5.0, 0.2), (0.0, -1.0, 0.0), [((2.0, 1.0, 0.2), (0, 1, 0)), ((2.0, 0.0, 0.2), (0, -1, 0))]),
    ((5.0, 1.5, 0.2), (-1.0, 0.0, 0.0), [((1.0, 1.5, 0.2), (1, 0, 0)), ((0.0, 1.5, 0.2), (-1, 0, 0))]),
    ((2.0, 0.5, 3.0), (0.0, 0.0, -1.0), [((2.0, 0.5, 0.5), (0, 0, 1)), ((2.0, 0.5, 0.0), (0, 0, -1))]),
]


def walk(mesh, origin, direction, embree):
    """Every surface a ray crosses, as (point, face normal): first_hits again and again, each time
    from 1e-5 past the last hit (Embree, in float32, sees a nearer origin as on the surface)."""
    crossed = []
    origin, direction = np.array([origin], dtype=float), unit([direction])
    while len(crossed) <= 8:
        rays, faces, distance = first_hits(mesh, origin, direction, embree=embree)
        if len(rays) == 0:
            return crossed
        crossed.append((origin[0] + distance[0] * direction[0], mesh.face_normals[faces[0]]))
        origin = crossed[-1][0] + 1e-5 * direction
    raise AssertionError(f"the walk crossed more than 8 surfaces: {crossed}")


@pytest.mark.parametrize("embree", CASTERS)
@pytest.mark.parametrize("origin, direction, surfaces", WALKS)
def test_first_hits_walk_through_the_l_shaped_solid(embree, origin, direction, surfaces):
    """Through a non-convex solid each first hit is the nearest surface ahead, from outside, from
    inside and from the notch between the arms: the walk meets the hand-listed surfaces in order."""
    crossed = walk(l_prism(), origin, direction, embree)
    assert len(crossed) == len(surfaces)
    for (point, normal), (want_point, want_normal) in zip(crossed, surfaces):
        np.testing.assert_allclose(point, want_point, atol=1e-9)
        np.testing.assert_allclose(normal, want_normal, atol=1e-12)


def inside_l(point) -> bool:
    """Whether a point lies in the L-shaped solid (in one of its two closed boxes)."""
    return any(np.all(np.asarray(low) <= point) and np.all(point <= np.asarray(high)) for low, high in L_BOXES)


def brute_first_hit(origin, direction):
    """The nearest surface of the L-shaped solid along a ray, by brute force: of the box faces' planes
    ahead, the first where being inside changes. (distance, outward normal), or (inf, None)."""
    for t, axis in sorted((float(c - origin[k]) / direction[k], k) for k in range(3) if direction[k] != 0
                          for c in {box[side][k] for box in L_BOXES for side in (0, 1)}):
        before, after = inside_l(origin + (t - 1e-7) * direction), inside_l(origin + (t + 1e-7) * direction)
        if t > 1e-7 and before != after:
            normal = np.zeros(3)
            normal[axis] = np.sign(direction[axis]) * (1.0 if before else -1.0)
            return t, normal
    return np.inf, None


@pytest.mark.parametrize("embree", CASTERS)
def test_first_hits_match_brute_force_on_the_l_shaped_solid(embree):
    """300 random rays from in and around the L-shaped solid (seed 5): first_hits' hits, distances
    and face normals are brute_first_hit's, misses included."""
    rng = np.random.default_rng(5)
    origins = rng.uniform([-0.5, -0.5, -0.25], [3.5, 2.5, 0.75], size=(300, 3))
    directions = unit(rng.normal(size=(300, 3)))
    mesh = l_prism()
    rays, faces, distance = first_hits(mesh, origins, directions, embree=embree)
    expected = [brute_first_hit(o, d) for o, d in zip(origins, directions)]
    hit = np.array([np.isfinite(t) for t, _ in expected])
    assert 50 < hit.sum() < 250  # both hits and misses are checked
    np.testing.assert_array_equal(rays, np.flatnonzero(hit))
    np.testing.assert_allclose(distance, [expected[i][0] for i in rays], rtol=1e-9, atol=1e-9)
    np.testing.assert_allclose(mesh.face_normals[faces], [expected[i][1] for i in rays], atol=1e-12)


@pytest.mark.parametrize("embree", CASTERS)
def test_antipodal_pairs_on_the_l_shaped_solid_exit_first(embree, monkeypatch):
    """On a non-convex solid each antipodal pair's second contact is where the inward normal's ray
    first leaves it (brute_first_hit from the sampler's origin, 1e-6 x the largest extent inside),
    with the inward normal of that face."""
    import ellipgrasp.mesh.sampling as sampling

    monkeypatch.setattr(sampling, "embree_available", lambda mesh: embree)
    points, normals = antipodal_pairs(mesh_object(l_prism(), "L"), 40, 0.5, np.random.default_rng(6))
    for (p1, p2), (n1, n2) in zip(points, normals):
        origin = p1 + 3e-6 * n1
        t, outward = brute_first_hit(origin, n1)
        np.testing.assert_allclose(p2, origin + t * n1, atol=1e-9)
        np.testing.assert_allclose(n2, -outward, atol=1e-12)


@pytest.mark.parametrize("embree", CASTERS)
def test_first_hits_never_report_the_surface_behind_the_origin(embree):
    """Rays that start on a face of the L-shaped solid, or 1e-9 inside it, heading in: the face at
    the origin (distance 0 or -1e-9) is no hit; numpy gives the far side (brute_first_hit: 1, 1 and
    0.5 away), Embree, in float32 there, the far side or nothing, never a distance <= 0."""
    on = np.array([[2.0, 1.0, 0.2], [1.0, 1.5, 0.2], [2.0, 0.5, 0.0]])
    directions = np.array([[0.0, -1.0, 0.0], [-1.0, 0.0, 0.0], [0.0, 0.0, 1.0]])
    origins, directions = np.vstack([on, on + 1e-9 * directions]), np.vstack([directions, directions])
    mesh = l_prism()
    rays, faces, distance = first_hits(mesh, origins, directions, embree=embree)
    assert np.all(distance > 0.0)
    if not embree:
        np.testing.assert_array_equal(rays, np.arange(6))
    expected = [brute_first_hit(origins[i], directions[i]) for i in rays]
    np.testing.assert_allclose(distance, [t for t, _ in expected], rtol=1e-9)
    np.testing.assert_allclose(mesh.face_normals[faces], [n for _, n in expected], atol=1e-12)


def test_surface_grasps_carry_the_object_and_the_documented_defaults():
    """surface_grasps on a moved L prism: every grasp's reference point is the object's centre (the
    box-weighted centre moved), its torque scale the object's, friction 0.5 and max force 1 by
    default, seed 0 by default (the same grasps as seed=0), and seed=None allowed."""
    from test_mesh import MOTION, moved

    obj = mesh_object(l_prism(MOTION), "L")
    g = surface_grasps(obj, fingers=3, count=5)
    np.testing.assert_allclose(g.center, np.broadcast_to(moved([1.25, 0.75, 0.25]), (5, 3)), atol=1e-12)
    np.testing.assert_allclose(g.torque_scale, obj.torque_scale)
    assert np.all(g.friction == 0.5) and np.all(g.max_force == 1.0) and np.all(g.min_force == 0.0)
    np.testing.assert_array_equal(g.points, surface_grasps(obj, fingers=3, count=5, seed=0).points)
    assert surface_grasps(obj, fingers=3, count=5, seed=None).points.shape == (5, 3, 3)
    with pytest.raises(ValueError, match=r"^fingers must"):
        surface_grasps(obj, fingers=0, count=5)


def test_facet_grasps_defaults_seed_and_as_many_fingers_as_faces():
    """Friction 0.5, max force 1 and seed 0 by default, seed None fresh grasps; a box's 12 facets
    take 12 fingers, one per facet."""
    obj = mesh_object(trimesh.creation.box(extents=(1.0, 2.0, 3.0)), "box")
    g = facet_grasps(obj, 3, 5)
    np.testing.assert_array_equal(g.friction, 0.5)
    np.testing.assert_array_equal(g.max_force, 1.0)
    np.testing.assert_array_equal(g.points, facet_grasps(obj, 3, 5, seed=0).points)
    assert not np.array_equal(facet_grasps(obj, 3, 5, seed=None).points, g.points)
    every = facet_grasps(obj, 12, 2)
    assert every.contact_count == 12 and all(len(np.unique(row, axis=0)) == 12 for row in every.points)


def test_a_chord_on_the_cone_edge_is_in_both_cones():
    """Friction 3/4: the cone's half-angle has cosine 1 / sqrt(1 + 9/16) = 4/5 exactly, and the chord
    (4, 3, 0) makes exactly that with the normal (1, 0, 0): at most atan(friction), so inside; the
    same with the second contact's normal on the edge; a chord (4, 3.001, 0) is outside."""
    p1, p2 = np.zeros((1, 3)), np.array([[4.0, 3.0, 0.0]])
    axis, edge = np.array([[1.0, 0.0, 0.0]]), np.array([[0.8, 0.6, 0.0]])
    assert in_both_cones(p1, axis, p2, -edge, 0.75).tolist() == [True]  # on the first cone's edge
    assert in_both_cones(p1, edge, p2, -axis, 0.75).tolist() == [True]  # on the second cone's edge
    assert in_both_cones(p1, axis, np.array([[4.0, 3.001, 0.0]]), -edge, 0.75).tolist() == [False]
    assert in_both_cones(p1, edge, np.array([[4.0, 3.001, 0.0]]), -axis, 0.75).tolist() == [False]


def test_coincident_points_are_in_no_cone():
    """Points at most 1e-12 x max(1, the largest coordinate of p1) apart count as one point (no
    chord): 1e-12 apart at the origin, 1e-7 apart at 1e6; 1.5e-12 apart at the origin is a chord.
    The normals point along the chord, so any chord would be inside; an empty batch gives (0,)."""
    n1, n2 = np.array([[1.0, 0.0, 0.0]]), np.array([[-1.0, 0.0, 0.0]])
    at = lambda x, gap: (np.array([[x, 0.0, 0.0]]), np.array([[x + gap, 0.0, 0.0]]))
    for x, gap, expected in [(0.0, 1e-12, False), (0.0, 1.5e-12, True), (1e6, 1e-7, False), (1e6, 2e-6, True)]:
        p1, p2 = at(x, gap)
        assert in_both_cones(p1, n1, p2, n2, 0.5).tolist() == [expected], (x, gap)
    empty = in_both_cones(np.zeros((0, 3)), np.zeros((0, 3)), np.zeros((0, 3)), np.zeros((0, 3)), 0.5)
    assert empty.shape == (0,) and empty.dtype == bool


def test_a_vertex_normal_over_30_degrees_from_its_face_gives_way_to_the_faces_normal():
    """One triangle (0,0,0), (1,0,0), (0,1,0) with outward normal +z and vertex normals tilted 29.5
    degrees (kept), 30.5 degrees (a sharp edge: the face's normal instead) and 0: each point's inward
    normal is minus the barycentric blend, (1 - x - y) t(29.5) + x z + y z, made unit."""
    from types import SimpleNamespace

    mesh = trimesh.Trimesh([[0, 0, 0], [1, 0, 0], [0, 1, 0]], [[0, 1, 2]], process=False)
    tilted = lambda degrees: np.array([np.sin(np.radians(degrees)), 0.0, np.cos(np.radians(degrees))])
    mesh.vertex_normals = np.array([tilted(29.5), tilted(-30.5), [0.0, 0.0, 1.0]])
    points, normals = surface_contacts(SimpleNamespace(mesh=mesh), 50, np.random.default_rng(0))
    x, y = points[:, :1], points[:, 1:2]
    blend = (1 - x - y) * tilted(29.5) + (x + y) * np.array([0.0, 0.0, 1.0])
    np.testing.assert_allclose(normals, -blend / np.linalg.norm(blend, axis=1, keepdims=True), atol=1e-12)
    np.testing.assert_array_equal(points[:, 2], 0.0)
