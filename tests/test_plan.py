"""Grasp planning on meshes: results are real grasps of the mesh, scored as evaluate() scores them,
and as good as a known symmetric optimum on a sphere."""

import itertools
import json

import numpy as np
import pytest
import trimesh

from ellipgrasp import Grasp, evaluate
from ellipgrasp.cli import main
from ellipgrasp.mesh import resolve_object
from ellipgrasp.mesh.cloud import SurfaceCloud, antipodal_partners, hull_depth
from ellipgrasp.mesh.objects import mesh_object
from ellipgrasp.mesh.planning import plan_grasps


def test_planned_grasps_are_on_the_sphere_distinct_and_scored_like_evaluate():
    obj = resolve_object("icosphere")  # radius 0.05 at the origin
    result = plan_grasps(obj, fingers=4, top=4, rounds=8, seed=1, sides=4, objective="dmin")
    assert len(result.grasps) == 4 and result.evaluated > 1000
    qualities = [p.quality for p in result.grasps]
    assert qualities == sorted(qualities, reverse=True) and all(p.force_closure for p in result.grasps)
    min_distance = result.settings["min_distance"]
    for planned in result.grasps:
        g = planned.grasp
        radius = np.linalg.norm(g.points - obj.center, axis=1)
        assert np.all((radius > 0.0495) & (radius <= 0.05 + 1e-12))  # on the faces of the icosphere
        assert np.all(np.sum(g.normals * (obj.center - g.points), axis=1) > 0.99 * radius)  # inward
        gaps = np.linalg.norm(g.points[:, None] - g.points[None], axis=-1) + np.eye(4)
        assert gaps.min() >= min_distance
        again = evaluate(g)
        assert bool(again.force_closure) and float(again.quality) == pytest.approx(planned.quality, rel=1e-9)
        assert planned.polyhedral_epsilon == pytest.approx(float(evaluate(g, "polyhedral", sides=4).quality), rel=1e-9)
    # no two returned grasps are near copies: some contact moved farther than min_distance
    for a in range(4):
        for b in range(a):
            pa, pb = result.grasps[a].grasp.points, result.grasps[b].grasp.points
            near = np.linalg.norm(pa[:, None] - pb[None], axis=-1).min(axis=1)
            assert near.max() > min_distance


def test_planner_reaches_the_tetrahedral_grasp_of_a_sphere():
    """Four fingers on a sphere: the regular tetrahedron (radial normals) is the symmetric optimum;
    the planner's best must come within 5 % of its d_min."""
    obj = resolve_object("icosphere")
    t = np.array([[1, 1, 1], [1, -1, -1], [-1, 1, -1], [-1, -1, 1]]) / np.sqrt(3.0)
    tetra = Grasp(obj.center + 0.05 * t, -t, 0.5, 5.0, torque_scale=obj.torque_scale, center=obj.center)
    reference = float(evaluate(tetra).quality)
    best = plan_grasps(obj, fingers=4, top=1, rounds=10, seed=2, check=False).grasps[0].quality
    assert 0.95 * reference <= best <= 1.01 * reference


def test_planner_reaches_the_closed_form_exact_epsilon_of_the_tetrahedral_grasp():
    """Four fingers on a sphere of radius R with torque scale 1/R (friction mu >= 1/(2 sqrt 2), max
    force F): the regular tetrahedron's exact epsilon is 4 mu F / sqrt(3). Derivation: for a unit
    wrench direction u = (a, b) contact i sees v_i = a + b x t_i (gamma R = 1) and adds
    F max(0, v_i.n_i + mu |tangential part of v_i|). Take the rotation about the edge through contacts 1
    and 2 (a = -b x t_1, |b|^2 = 3/4): v_1 = v_2 = 0, contacts 3 and 4 move with tangential speed
    4 |b| / 3 = 2 / sqrt(3) and normal parts -+1/sqrt(6) that cancel in the sum, so
    h(u) = 2 mu F (2 / sqrt 3). The planner's best grasp (fixed rounds) comes within 1 % of it."""
    obj = mesh_object(trimesh.creation.icosphere(subdivisions=5, radius=0.05), "fine sphere")
    assert obj.torque_scale == pytest.approx(20.0)
    closed_form = 4 * 0.5 * 5.0 / np.sqrt(3.0)
    t = np.array([[1, 1, 1], [1, -1, -1], [-1, 1, -1], [-1, -1, 1]]) / np.sqrt(3.0)
    tetra = Grasp(0.05 * t, -t, 0.5, 5.0, torque_scale=20.0)
    assert float(evaluate(tetra, "exact").quality) == pytest.approx(closed_form, rel=1e-6)  # no lower direction found
    planned = plan_grasps(obj, fingers=4, top=1, rounds=10, seed=0, check=False).grasps[0]
    assert 0.99 * closed_form <= planned.exact_epsilon <= 1.01 * closed_form
    assert planned.exact_epsilon == pytest.approx(float(evaluate(planned.grasp, "exact").quality), rel=1e-9)


def _box_grid_best(obj, share: float, friction: float = 0.5, max_force: float = 5.0) -> float:
    """The largest exact epsilon of any 4-contact grasp on a grid of face points of the box ``obj``
    (3 x 3 points a face, at 0 and +-``share`` of the half extents, face normals), by branch and
    bound: every tuple's support function, summed over its contacts from a per-point table, at 1,500
    random unit wrench directions and the 12 axis directions is an upper bound of its epsilon (the
    support function in any direction is); tuples go to ``method="exact"`` in the order of their
    bounds until the best exact epsilon found beats the next bound."""
    half, gamma = obj.mesh.extents / 2.0, obj.torque_scale
    points, normals = [], []
    for axis in range(3):
        u, v = [k for k in range(3) if k != axis]
        for sign in (-1.0, 1.0):
            for a in (-share, 0.0, share):
                for b in (-share, 0.0, share):
                    p = np.zeros(3)
                    p[axis], p[u], p[v] = sign * half[axis], a * half[u], b * half[v]
                    points.append(p)
                    normals.append(-sign * np.eye(3)[axis])
    points, normals = np.array(points), np.array(normals)
    rng = np.random.default_rng(0)
    directions = rng.normal(size=(1500, 6))
    directions = np.vstack([directions / np.linalg.norm(directions, axis=1, keepdims=True), np.eye(6), -np.eye(6)])
    v = directions[None, :, :3] + gamma * np.cross(directions[None, :, 3:], points[:, None])  # u . wrench(f) = f . v
    normal = np.einsum("nuk,nk->nu", v, normals)
    tangential = np.linalg.norm(v - normal[..., None] * normals[:, None], axis=-1)
    support = max_force * np.maximum(0.0, normal + friction * tangential)  # (points, directions)
    tuples = np.array(list(itertools.combinations(range(len(points)), 4)))
    bound = np.concatenate([np.min(sum(support[t[:, i]] for i in range(4)), axis=1)
                            for t in np.array_split(tuples, 40)])
    order, best, k = np.argsort(-bound), -np.inf, 0
    while k < len(order) and bound[order[k]] > best:
        chunk = tuples[order[k:k + 16]]
        ev = evaluate(Grasp(points[chunk], normals[chunk], friction, max_force, torque_scale=gamma, center=obj.center),
                      "exact")
        best = max(best, float(np.max(np.where(ev.force_closure, ev.quality, -np.inf))))
        k += 16
    return best


def test_planner_reaches_the_best_grasp_of_a_brute_force_grid_on_the_box():
    """The box (6 x 4 x 10 cm): the planner's top grasp (fixed rounds) is within 5 % of the most
    stable grasp of a coarse grid of face points, by the exact epsilon."""
    obj = resolve_object("box")
    grid_best = _box_grid_best(obj, 0.9)  # 4.446: near the corners, where the box's best grasps are
    planned = plan_grasps(obj, fingers=4, rounds=10, seed=0, check=False).grasps[0]
    assert planned.force_closure and planned.exact_epsilon >= 0.95 * grid_best


def test_antipodal_partners_lie_in_both_cones():
    obj = resolve_object("box")
    rng = np.random.default_rng(0)
    cloud = SurfaceCloud(obj, 2000, rng)
    pairs = antipodal_partners(cloud, 0.3, 20000, rng)
    assert len(pairs) > 20
    d = cloud.points[pairs[:, 1]] - cloud.points[pairs[:, 0]]
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    limit = 1.0 / np.sqrt(1.0 + 0.3**2)
    assert np.all(np.sum(d * cloud.normals[pairs[:, 0]], axis=1) >= limit - 1e-12)
    assert np.all(np.sum(-d * cloud.normals[pairs[:, 1]], axis=1) >= limit - 1e-12)


@pytest.mark.parametrize("kwargs, message", [({"fingers": 1}, "fingers"), ({"time_budget": 0.0}, "time_budget"),
                                             ({"friction": -0.1}, "friction"), ({"max_force": np.nan}, "max_force"),
                                             ({"min_distance": -1.0}, "min_distance"), ({"reach": -0.1}, "reach"),
                                             ({"rounds": 0}, "rounds"), ({"objective": "magic"}, "objective"),
                                             ({"rerank": 0}, "rerank")])
def test_bad_plan_arguments_name_themselves(kwargs, message):
    with pytest.raises(ValueError, match=message):
        plan_grasps(resolve_object("box"), **kwargs)


def test_plan_cli_json_is_a_grasp_file(tmp_path, capsys):
    assert main(["plan", "box", "--fingers", "3", "--top", "2", "--rounds", "3", "--sides", "4",
                 "--format", "json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["units"] == "metres" and len(out["grasps"]) == 2
    for item in out["grasps"]:
        assert set(item) >= {"points", "normals", "force_closure", "quality", "polyhedral_epsilon", "exact_epsilon"}
        assert np.shape(item["points"]) == (3, 3)
    path = tmp_path / "plan.json"
    path.write_text(json.dumps(out))
    assert main(["evaluate", str(path), "--format", "json"]) == 0  # the result keys are ignored
    again = json.loads(capsys.readouterr().out)["grasps"]
    assert [g["quality"] for g in again] == pytest.approx([g["quality"] for g in out["grasps"]], rel=1e-9)
    verdicts = [g["force_closure"] for g in out["grasps"]]  # closing grasps come first; with seed 0 both top ones close
    assert verdicts == [g["force_closure"] for g in again] and all(verdicts)


def test_plan_cli_table_and_bad_mesh(tmp_path, capsys):
    assert main(["plan", "capsule", "--top", "1", "--rounds", "3", "--no-check"]) == 0
    text = capsys.readouterr().out
    assert "units guessed: metres" in text and "grasp 1:" in text
    bad = tmp_path / "broken.stl"
    bad.write_text("not a mesh")
    assert main(["plan", str(bad)]) == 2
    assert "mesh must be a readable mesh file" in capsys.readouterr().err
    assert main(["plan", "teapot"]) == 2
    assert "mesh must be a mesh or URDF file, 'bunny' or one of" in capsys.readouterr().err


def test_hull_depth_of_points_in_a_box_is_the_distance_to_the_nearest_face():
    """Points inside a box, 9,000 of them: more than one chunk of 4,096 points."""
    obj = resolve_object("box")  # trimesh.creation.box: 0.06 x 0.04 x 0.1 at the origin
    half = obj.mesh.extents / 2.0
    p = np.random.default_rng(0).uniform(-half, half, size=(9000, 3))
    np.testing.assert_allclose(hull_depth(obj, p), np.min(half - np.abs(p), axis=1), atol=1e-12)


def test_the_reachable_cloud_keeps_to_the_outside_of_a_torus():
    """A torus's hole lies inside its convex hull: with a reach the cloud keeps only points near
    the hull (the outer rim), as many as asked; without one it covers the hole's side too."""
    obj = resolve_object("torus")
    extent = float(np.max(obj.mesh.extents))
    anywhere = SurfaceCloud(obj, 3000, np.random.default_rng(0))
    outside = SurfaceCloud(obj, 3000, np.random.default_rng(0), 0.01 * extent)
    assert len(outside) == 3000 and np.all(outside.depth <= 0.01 * extent * (1 + 1e-9))
    assert np.allclose(outside.depth, hull_depth(obj, outside.points))
    # the hole side is 0.02 (the minor radius) deep below the flat top and bottom of the hull
    assert np.mean(anywhere.depth > 0.01 * extent) > 0.2 and anywhere.depth.max() > 0.019
    # major radius 0.05, minor 0.02: the hole's side (down to 0.03 from the axis) is left out; the
    # points near the flat top and bottom of the hull come within sqrt(2 x 0.02 x reach) of 0.05
    radial = np.linalg.norm(outside.points[:, :2], axis=1)
    assert radial.min() > 0.04 and np.linalg.norm(anywhere.points[:, :2], axis=1).min() < 0.031
    result = plan_grasps(obj, fingers=3, top=1, rounds=5, check=False)
    assert np.all(hull_depth(obj, result.grasps[0].grasp.points) <= 0.01 * extent * (1 + 1e-9))
    assert result.settings["reach"] == 0.01


def test_a_fixed_number_of_rounds_gives_the_same_grasps_every_time():
    obj = resolve_object("cone")
    runs = [plan_grasps(obj, fingers=3, top=3, rounds=12, seed=4, check=False) for _ in range(2)]
    assert runs[0].rounds == runs[1].rounds == 12 and runs[0].evaluated == runs[1].evaluated
    for a, b in zip(runs[0].grasps, runs[1].grasps):
        np.testing.assert_array_equal(a.grasp.points, b.grasp.points)
        assert a.quality == b.quality
    screened = plan_grasps(obj, fingers=3, top=1, rounds=10, seed=4, check=False, screen="single", screen_share=0.6)
    assert screened.rounds == 10


def test_a_reach_that_leaves_too_few_points_names_itself():
    """A cube whose six faces are dented inwards: only its corners and edges touch the hull, so
    a zero reach leaves no surface to grasp."""
    import trimesh

    from ellipgrasp.mesh import mesh_object

    corners = np.array([[x, y, z] for x in (-1, 1) for y in (-1, 1) for z in (-1, 1)], dtype=float)
    faces, vertices = [], list(corners)
    for axis in range(3):
        for side in (-1, 1):
            centre = np.zeros(3)
            centre[axis] = 0.7 * side
            vertices.append(centre)
            ring = [i for i in range(8) if corners[i, axis] == side]
            a, b = [k for k in range(3) if k != axis]
            ring.sort(key=lambda i: np.arctan2(corners[i, b], corners[i, a]))
            for k in range(4):
                tri = [len(vertices) - 1, ring[k], ring[(k + 1) % 4]]
                p = np.array([vertices[i] for i in tri])
                if np.cross(p[1] - p[0], p[2] - p[0])[axis] * side < 0:  # wind it outwards
                    tri = tri[::-1]
                faces.append(tri)
    obj = mesh_object(trimesh.Trimesh(np.array(vertices), np.array(faces), process=False), "dented cube")
    assert obj.watertight and obj.mesh.volume > 0
    with pytest.raises(ValueError, match="^reach 0.0 leaves"):
        plan_grasps(obj, reach=0.0, check=False, rounds=1)
    assert plan_grasps(obj, fingers=3, top=1, reach=None, check=False, rounds=3).grasps


def test_planner_options_are_checked_once_and_named():
    """PlanOptions refuses bad values with the option's name; an unknown setting is named too, with the
    options (PlanOptions' fields, in order)."""
    from ellipgrasp.mesh import PlanOptions

    obj = resolve_object("icosphere")
    with pytest.raises(ValueError, match="^fingers"):
        PlanOptions(fingers=1)
    with pytest.raises(ValueError, match="^screen_share"):
        plan_grasps(obj, screen_share=0.0)
    with pytest.raises(ValueError, match="^'finger' is not a planner option; expected some of fingers, top, time_budget,"):
        plan_grasps(obj, finger=3)
    options = PlanOptions(fingers=3, rounds=2, check=False, top=1)
    assert plan_grasps(obj, options).settings["fingers"] == 3
    assert plan_grasps(obj, options, fingers=2).settings["fingers"] == 2  # settings replace the options' values


@pytest.mark.parametrize("objective, quality", [("exact", lambda g: evaluate(g, "exact").quality),
                                                ("refined", lambda g: evaluate(g, refine=True).refined_quality)])
def test_an_objective_reranks_the_same_search_and_never_loses_to_d_min(objective, quality):
    """With fixed rounds the search is the same; the objective reorders its best distinct candidates,
    so the top grasp is at least as good by the objective as the d_min top grasp, which is among them."""
    obj = resolve_object("box")
    by_dmin = plan_grasps(obj, fingers=4, top=3, rounds=4, seed=3, check=False, objective="dmin")
    by_objective = plan_grasps(obj, fingers=4, top=3, rounds=4, seed=3, check=False, objective=objective)
    assert by_objective.settings["objective"] == objective and by_objective.settings["rerank"] >= 1
    chosen = [float(quality(p.grasp)) for p in by_objective.grasps]
    assert max(chosen) >= float(quality(by_dmin.grasps[0].grasp)) - 1e-9  # the d_min top was a candidate
    listed = [p.exact_epsilon for p in by_objective.grasps]
    assert listed == sorted(listed, reverse=True)  # listed by the exact epsilon (exact: its own objective)
    for planned in by_dmin.grasps + by_objective.grasps:  # every returned grasp carries its exact epsilon
        assert planned.exact_epsilon == pytest.approx(float(evaluate(planned.grasp, "exact").quality), rel=1e-9)


@pytest.mark.parametrize("objective, quality", [("exact", lambda g: evaluate(g, "exact").quality),
                                                ("refined", lambda g: evaluate(g, refine=True).refined_quality)])
def test_the_jaw_planner_reranks_by_the_objective_too(objective, quality):
    """Parallel jaws with soft pads: the same law as for fingertips (fixed rounds, same search)."""
    from ellipgrasp.mesh.jaw_planning import plan_jaw_grasps

    obj = resolve_object("cylinder")
    common = dict(max_width=0.1, torsion=0.005, top=3, rounds=2, batch=512, seed=4, check=False)
    by_dmin = plan_jaw_grasps(obj, objective="dmin", **common)
    by_objective = plan_jaw_grasps(obj, objective=objective, **common)
    assert by_objective.settings["objective"] == objective
    chosen = [float(quality(p.grasp)) for p in by_objective.grasps]
    assert max(chosen) >= float(quality(by_dmin.grasps[0].grasp)) - 1e-9
    listed = [p.exact_epsilon for p in by_objective.grasps]
    assert listed == sorted(listed, reverse=True)  # listed by the exact epsilon
    assert all(p.grasp.has_soft_contacts for p in by_objective.grasps)
    with pytest.raises(ValueError, match="^objective must be one of"):
        plan_jaw_grasps(obj, objective="epsilon", **common)
    assert main(["plan", "box", "--gripper", "parallel", "--objective", "magic"]) == 2  # argparse's choices




def test_opposed_candidates_alternate_between_opposite_sides_and_spread_out():
    """On the box nearly every contact after the first faces the first one's normal or its opposite
    (alternately: odd contacts the opposite side), and same-side contacts lie farther apart than two
    random points of the same face do."""
    from ellipgrasp.mesh.search import opposed

    rng = np.random.default_rng(5)
    cloud = SurfaceCloud(resolve_object("box"), 3000, rng)
    tuples = opposed(cloud, 2000, 4, rng)
    n = cloud.normals[tuples]  # (2000, 4, 3)
    facing = np.einsum("bkd,bd->bk", n, n[:, 0])
    assert np.mean(facing[:, [1, 3]] <= -0.9) > 0.9 and np.mean(facing[:, 2] >= 0.9) > 0.9
    same = facing[:, 2] >= 0.9
    p = cloud.points[tuples]
    spread = np.linalg.norm(p[same, 2] - p[same, 0], axis=1).mean()
    first = tuples[same, 0]
    partner = np.array([rng.choice(np.flatnonzero(cloud.normals @ cloud.normals[i] >= 0.9)) for i in first[:300]])
    random_gap = np.linalg.norm(cloud.points[partner] - cloud.points[first[:300]], axis=1).mean()
    assert spread > 1.15 * random_gap  # farthest of the qualifying samples: 1.33 here; any one of them: about 1


def test_objective_values_are_each_methods_quality_and_minus_infinity_where_open():
    """The planners' objectives, against the methods called directly: d_min of the paper cone (the
    default), the refined quality, the exact epsilon; -inf where a grasp is not force closure."""
    from ellipgrasp.mesh.objectives import objective_values
    from ellipgrasp.methods.ellipsoid import evaluate_ellipsoid
    from ellipgrasp.methods.exact import evaluate_exact
    from ellipgrasp.testing import random_grasps

    g = random_grasps(12, contacts=3, seed=2)
    plain, refined, exact = evaluate_ellipsoid(g, "paper"), evaluate_ellipsoid(g, "paper", refine=True), evaluate_exact(g)
    assert exact.force_closure.any() and not exact.force_closure.all()
    for objective, ev, value in (("dmin", plain, plain.quality), ("refined", refined, refined.refined_quality),
                                 ("exact", exact, exact.quality)):
        expected = np.where(ev.force_closure, value, -np.inf)
        np.testing.assert_allclose(objective_values(g, objective), expected, rtol=1e-12)
    assert not np.allclose(refined.refined_quality[refined.force_closure], plain.quality[plain.force_closure])


def test_reranked_orders_the_scored_head_stably_and_keeps_the_rest():
    """The first 30 of 40 candidates scored with many ties (values 0, 1 or -inf): by value, high
    first, ties in their given order (Python's sorted, which is stable), then the 10 unscored rows
    as given; the values in that order, NaN for the unscored."""
    from ellipgrasp.mesh.objectives import reranked

    order = np.random.default_rng(3).permutation(40)
    values = np.array([(0.0, 1.0, -np.inf)[k % 3] for k in range(30)])
    rows, got = reranked(order, values)
    ranking = sorted(range(30), key=lambda k: -values[k])
    np.testing.assert_array_equal(rows, np.concatenate([order[ranking], order[30:]]))
    np.testing.assert_array_equal(got, np.concatenate([values[ranking], np.full(10, np.nan)]))
