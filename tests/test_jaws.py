"""Parallel-jaw sampling: contacts on the surface, the closing line inside the object, widths
within the opening, soft pads."""

import numpy as np
import pytest

from ellipgrasp import evaluate
from ellipgrasp.mesh import resolve_object
from ellipgrasp.mesh.jaws import close_jaws, parallel_jaw_grasps


def test_box_jaws_grip_across_with_the_contacts_on_the_faces():
    """A 0.06 x 0.04 x 0.1 box with jaws opening 0.05: a line through the box shorter than 0.05 must
    enter and leave through faces at most 0.05 apart, never the x faces (0.06) head-on; every
    contact lies on the surface and the closing axis joins the contacts."""
    obj = resolve_object("box")
    jaws = parallel_jaw_grasps(obj, 300, max_width=0.05, torsion=0.002, seed=1)
    half = np.array([0.03, 0.02, 0.05])
    p = jaws.grasp.points - obj.mesh.bounds.mean(axis=0)
    assert np.allclose(np.max(np.abs(p) / half, axis=-1), 1.0, atol=1e-9)  # on the box's surface
    assert np.all(jaws.width <= 0.05) and np.all(jaws.width > 0.0)
    span = jaws.grasp.points[:, 1] - jaws.grasp.points[:, 0]
    assert np.allclose(span, jaws.width[:, None] * jaws.axis, atol=1e-12)
    assert np.allclose(np.einsum("bd,bd->b", jaws.axis, jaws.approach), 0.0, atol=1e-12)
    assert np.all(jaws.grasp.torsion == 0.002) and jaws.grasp.contact_count == 2
    head_on = np.abs(jaws.axis[:, 0]) > 0.999  # along x: would need width 0.06
    assert not np.any(head_on)


def test_torus_closing_lines_never_cross_the_hole():
    """Every closing segment's points lie inside the torus (major radius 0.05, minor 0.02; the mesh is
    inscribed in the analytic torus, so inside the mesh implies (rho - R)^2 + z^2 <= r^2): jaws never
    grip across the hole or around the outside."""
    obj = resolve_object("torus")
    jaws = parallel_jaw_grasps(obj, 200, max_width=0.15, seed=3)
    a, b = jaws.grasp.points[:, 0], jaws.grasp.points[:, 1]
    inner = np.concatenate([a + t * (b - a) for t in (0.25, 0.5, 0.75)])
    rho = np.hypot(inner[:, 0], inner[:, 1])
    assert np.all((rho - 0.05) ** 2 + inner[:, 2] ** 2 <= 0.02**2 * (1 + 1e-6))


def test_jaws_starting_inside_or_missing_the_object_do_not_grip():
    obj = resolve_object("icosphere")  # radius 0.05 about the origin
    starts = np.array([[0.0, 0.0, 0.0], [0.0, 0.2, -0.1], [0.0, 0.0, -0.1]])
    axes = np.array([[0.0, 0.0, 1.0], [0.0, 0.0, 1.0], [0.0, 0.0, 1.0]])
    rows, points, normals, width = close_jaws(obj, starts, axes, 0.2)
    assert list(rows) == [2]  # inside: meets an exit first; offset: misses
    assert width[0] == pytest.approx(0.1, rel=1e-3) and np.allclose(normals[0] @ [0, 0, 1.0], [1.0, -1.0], atol=1e-2)


def test_soft_pads_make_parallel_jaw_grasps_force_closure_where_hard_ones_cannot():
    jaws = parallel_jaw_grasps(resolve_object("capsule"), 200, max_width=0.2, torsion=0.005, seed=0)
    assert evaluate(jaws.grasp, early_rejection=True).force_closure.any()
    hard = jaws.grasp.with_forces()._replace(torsion=np.zeros_like(jaws.grasp.torsion))
    assert not evaluate(hard, early_rejection=True).force_closure.any()  # two hard contacts never


def test_embree_and_the_numpy_ray_caster_find_the_same_first_hits():
    """Where Embree is installed (the rays extra), its first hits equal the brute-force ones."""
    from ellipgrasp.mesh.sampling import embree_available, first_hits

    obj = resolve_object("torus")
    if not embree_available(obj.mesh):
        pytest.skip("embreex (the rays extra) is not installed")
    rng = np.random.default_rng(5)
    origins = 0.2 * rng.normal(size=(2000, 3))
    directions = -origins / np.linalg.norm(origins, axis=1, keepdims=True) + 0.3 * rng.normal(size=(2000, 3))
    directions /= np.linalg.norm(directions, axis=1, keepdims=True)
    fast, slow = first_hits(obj.mesh, origins, directions, embree=True), first_hits(obj.mesh, origins, directions, embree=False)
    common, i, j = np.intersect1d(fast[0], slow[0], return_indices=True)
    assert len(common) >= 0.99 * max(len(fast[0]), len(slow[0]))  # float32 may differ on a few grazing rays
    same_face = fast[1][i] == slow[1][j]
    assert same_face.mean() > 0.99
    assert np.allclose(fast[2][i][same_face], slow[2][j][same_face], rtol=1e-9, atol=1e-12)


def test_jaw_planner_returns_distinct_force_closure_grasps_with_their_jaws():
    from ellipgrasp.mesh.jaw_planning import JawOptions, plan_jaw_grasps

    obj = resolve_object("capsule")
    result = plan_jaw_grasps(obj, JawOptions(max_width=0.2, rounds=3, top=3, check=False, batch=1024, seed=2))
    assert result.rounds == 3 and len(result.grasps) == 3
    qualities = [p.quality for p in result.grasps]
    assert qualities == sorted(qualities, reverse=True) and all(p.force_closure for p in result.grasps)
    for p in result.grasps:
        a, b = p.grasp.points
        assert p.jaw["width"] == pytest.approx(np.linalg.norm(b - a), rel=1e-9) and p.jaw["width"] <= 0.2
        assert np.allclose(np.cross(b - a, p.jaw["axis"]), 0.0, atol=1e-9)
        assert float(evaluate(p.grasp).quality) == pytest.approx(p.quality, rel=1e-12)
    with pytest.raises(ValueError, match="^max_width"):
        JawOptions(max_width=-1.0)
    with pytest.raises(ValueError, match="^'fingers' is not a parallel-jaw planner option"):
        plan_jaw_grasps(obj, max_width=0.2, fingers=3)


def test_command_line_plans_parallel_jaw_grasps(tmp_path, capsys):
    import json

    from ellipgrasp.cli import main

    assert main(["plan", "capsule", "--gripper", "parallel", "--max-width", "0.2", "--pad-torsion", "0.004",
                 "--rounds", "2", "--top", "2", "--no-check", "--format", "json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["settings"]["gripper"] == "parallel" and len(out["grasps"]) == 2
    assert all(g["contact"] == "soft" and g["torsion"] == 0.004 and g["jaw"]["width"] <= 0.2 for g in out["grasps"])
    path = tmp_path / "jaws.json"
    path.write_text(json.dumps(out))
    assert main(["evaluate", str(path), "--method", "exact"]) == 0  # a plan's output is a grasps file
    capsys.readouterr()
    assert main(["plan", "capsule", "--gripper", "parallel", "--fingers", "3"]) == 2
    assert "--fingers is an option of --gripper fingertips" in capsys.readouterr().err
    assert main(["plan", "capsule", "--max-width", "0.1"]) == 2
    assert "--max-width is an option of --gripper parallel" in capsys.readouterr().err


def test_show_draws_the_jaws_of_a_parallel_jaw_plan(tmp_path, capsys):
    """The plan's jaw goes through the file to the scene: two boxes, each with a face through its contact
    and lying outside the gap between the contacts."""
    import json

    from ellipgrasp.cli import main
    from ellipgrasp.viz.scene import grasp_scene

    plan = tmp_path / "jaws.json"
    assert main(["plan", "capsule", "--gripper", "parallel", "--rounds", "1", "--top", "1", "--no-check",
                 "--format", "json"]) == 0
    plan.write_text(capsys.readouterr().out)
    assert main(["show", "capsule", "--grasp", str(plan), "--png", str(tmp_path / "jaws.png")]) == 0
    assert (tmp_path / "jaws.png").stat().st_size > 10_000
    item = json.loads(plan.read_text())["grasps"][0]
    from ellipgrasp.io import grasps_from_data

    (_, grasp), = grasps_from_data(item)
    scene = grasp_scene(resolve_object("capsule"), grasp, jaw=item["jaw"])
    assert len(scene.jaws) == 2
    axis = np.asarray(item["jaw"]["axis"])
    for (vertices, _), contact, outward in zip(scene.jaws, grasp.points, (-1.0, 1.0)):
        along = (vertices - contact) @ axis * outward  # distance beyond the contact, away from the other pad
        assert along.min() == pytest.approx(0.0, abs=1e-12) and along.max() > 0.0
    item["jaw"]["axis"] = [0.0, 0.0, 0.0]
    plan.write_text(json.dumps(item))
    assert main(["show", "capsule", "--grasp", str(plan), "--png", str(tmp_path / "bad.png")]) == 2
    assert "jaw 'axis' and 'approach' must be non-zero" in capsys.readouterr().err


@pytest.mark.parametrize("name, bad", [("max_width", 0.0), ("friction", -0.5), ("max_force", 0.0), ("top", 0),
                                       ("time_budget", -1.0), ("rounds", 0), ("batch", 63), ("parents", 0),
                                       ("children", 0), ("check", "yes"), ("seed", -1), ("rerank", 0),
                                       ("torsion", -0.001), ("objective", "best")])
def test_jaw_options_name_each_bad_value(name, bad):
    """Every JawOptions field is checked, and its error starts with the field's name."""
    from ellipgrasp.mesh.jaw_planning import JawOptions

    with pytest.raises(ValueError, match=rf"^{name} must"):
        JawOptions(**{"max_width": 0.2, name: bad})


def test_jaw_options_store_plain_python_values():
    """numpy scalars and ints given for floats are stored as the Python types the planner expects
    (they are written to JSON and compared), and the defaults are kept."""
    from ellipgrasp.mesh.jaw_planning import JawOptions

    given = {"max_width": np.float32(0.25), "friction": 1, "max_force": np.int64(4), "top": np.int64(3),
             "time_budget": 1, "rounds": np.int64(2), "batch": np.int64(128), "parents": np.int64(4),
             "children": np.int64(5), "check": np.bool_(False), "seed": np.int64(4), "rerank": np.int64(6)}
    o = JawOptions(**given)  # only stored and checked: no search runs
    expected = {"max_width": (float, 0.25), "friction": (float, 1.0), "max_force": (float, 4.0), "top": (int, 3),
                "time_budget": (float, 1.0), "rounds": (int, 2), "batch": (int, 128), "parents": (int, 4),
                "children": (int, 5), "check": (bool, False), "seed": (int, 4), "rerank": (int, 6)}
    for name, (kind, value) in expected.items():
        assert type(getattr(o, name)) is kind and getattr(o, name) == value, name
    default = JawOptions(max_width=0.2)
    assert (default.rounds, default.seed, default.batch, default.objective) == (None, 0, 4096, "refined")
    assert JawOptions(max_width=0.2, seed=None).seed is None  # a fresh random stream


def _moved_box():
    """The 0.06 x 0.04 x 0.1 box centred at (0.2, -0.1, 0.05): its centre of mass is that point and its
    torque scale 1 / half its diagonal."""
    import trimesh

    from ellipgrasp.mesh.objects import mesh_object

    mesh = trimesh.creation.box(extents=(0.06, 0.04, 0.1))
    mesh.apply_translation((0.2, -0.1, 0.05))
    return mesh_object(mesh, "moved box")


def test_jaws_along_the_normals_of_a_box_grip_across_its_narrow_side_only():
    """spread 0: each closing runs along its face's inward normal, so the pads are a face's whole
    thickness apart; jaws opening 0.045 span only the 0.04 (y) side. Every grasp then has axis +-y,
    width 0.04, contact A on the face the axis enters and B straight across, pad normals along and
    against the axis, the centre on the box's mid-plane; the defaults give friction 0.5, max force
    5, torsion 0.005, min force 0; the grasp's centre and torque scale are the object's. Only the y
    faces (48 % of the area) grip, so 100 grasps take several rounds of 2 x (still missing)."""
    obj = _moved_box()
    c = np.array([0.2, -0.1, 0.05])
    jaws = parallel_jaw_grasps(obj, 100, max_width=0.045, spread=0.0, seed=4)
    assert jaws.size == 100 and jaws.grasp.batch_shape == (100,)
    sign = jaws.axis[:, 1]
    assert np.allclose(jaws.axis, sign[:, None] * [0.0, 1.0, 0.0], atol=1e-12) and np.all(np.abs(sign) == 1.0)
    assert np.allclose(jaws.width, 0.04, atol=1e-12)
    a, b = jaws.grasp.points[:, 0], jaws.grasp.points[:, 1]
    assert np.allclose(a[:, 1], c[1] - 0.02 * sign, atol=1e-12) and np.allclose(b, a + 0.04 * jaws.axis, atol=1e-12)
    assert np.all(np.abs(a[:, [0, 2]] - c[[0, 2]]) <= [0.03, 0.05])
    assert np.allclose(jaws.grasp.normals[:, 0], jaws.axis) and np.allclose(jaws.grasp.normals[:, 1], -jaws.axis)
    assert np.allclose(jaws.center, (a + b) / 2) and np.allclose(jaws.center[:, 1], c[1], atol=1e-12)
    assert np.allclose(np.linalg.norm(jaws.approach, axis=1), 1.0, atol=1e-12)
    assert np.allclose(np.einsum("bd,bd->b", jaws.approach, jaws.axis), 0.0, atol=1e-12)
    g = jaws.grasp
    assert np.all(g.friction == 0.5) and np.all(g.max_force == 5.0) and np.all(g.min_force == 0.0)
    assert np.all(g.torsion == 0.005) and np.all(g.soft)
    assert np.allclose(g.center, c, atol=1e-12)
    assert np.allclose(g.torque_scale, 1.0 / np.sqrt(0.03**2 + 0.02**2 + 0.05**2), rtol=1e-12)


def test_a_sample_found_in_one_round_is_that_round_s_surface_points_in_order():
    """The first round closes 64 candidates drawn by surface_contacts from the seed's stream; with
    spread 0 on the box and jaws opening 0.045 exactly those on the y faces grip (previous test).
    Asking for exactly that many returns those points as contacts A, in order, after one round; and
    asking for one returns the first of them, with the same approach (drawn next from the stream)."""
    from ellipgrasp.mesh.sampling import surface_contacts

    obj = resolve_object("box")

    def on_y_faces(seed):
        p, n = surface_contacts(obj, 64, np.random.default_rng(seed))
        return p[np.abs(n[:, 1]) > 0.5]

    seed = next(s for s in range(50) if 2 <= len(on_y_faces(s)) <= 32)  # a batch of 64 for every count
    expected = on_y_faces(seed)
    all_of_them = parallel_jaw_grasps(obj, len(expected), max_width=0.045, spread=0.0, seed=seed)
    assert np.allclose(all_of_them.grasp.points[:, 0], expected, atol=1e-12)
    first = parallel_jaw_grasps(obj, 1, max_width=0.045, spread=0.0, seed=seed)
    for name in ("center", "axis", "width", "approach"):
        assert np.array_equal(getattr(first, name), getattr(all_of_them, name)[:1]), name


def test_jaw_sampling_seeds_reproduce_and_default_to_zero():
    """seed 0 is the default, an integer seed reproduces its grasps and another seed draws others,
    None draws fresh ones; a caller's Generator is drawn from (two calls: two samples)."""
    obj = resolve_object("capsule")

    def points(**kw):
        return parallel_jaw_grasps(obj, 10, max_width=0.2, **kw).grasp.points

    assert np.array_equal(points(), points(seed=0))
    assert np.array_equal(points(seed=5), points(seed=5)) and not np.allclose(points(seed=5), points(seed=6))
    assert points(seed=None).shape == (10, 2, 3)
    stream = np.random.default_rng(5)
    assert not np.allclose(points(seed=stream), points(seed=stream))


@pytest.mark.parametrize("kwargs, message", [
    ({"count": 0}, "count must be an integer between 1 and 10,000,000; got 0."),
    ({"max_width": 0.0}, "max_width must be a finite length > 0; got 0.0."),
    ({"friction": -0.5}, "friction must be a finite number > 0; got -0.5."),
    ({"max_force": 0.0}, "max_force must be a finite number > 0; got 0.0."),
    ({"torsion": -0.001}, "torsion must be a finite number >= 0 (length units); got -0.001."),
    ({"torsion": float("nan")}, "torsion must be a finite number >= 0 (length units); got nan."),
    ({"seed": -1}, "seed must be an integer >= 0; got -1."),
])
def test_jaw_sampling_names_each_bad_argument_word_for_word(kwargs, message):
    """The messages of ellipgrasp._validate's checks (and the torsion check), naming the argument."""
    arguments = {"count": 5, "max_width": 0.2, **kwargs}
    with pytest.raises(ValueError) as error:
        parallel_jaw_grasps(resolve_object("capsule"), **arguments)
    assert str(error.value) == message


def test_hard_pads_have_zero_torsion_and_jaws_too_narrow_say_what_they_found():
    """torsion 0 is allowed (hard pads). Jaws opening 0.03 along the normals (spread 0) never span the
    box (0.04, 0.06 and 0.1 across): none grips, and the message says so; the default of 50 rounds
    draws from a caller's stream exactly as max_rounds=50 does."""
    obj = resolve_object("box")
    assert np.all(parallel_jaw_grasps(obj, 3, max_width=0.05, torsion=0.0).grasp.torsion == 0.0)
    with pytest.raises(ValueError) as error:
        parallel_jaw_grasps(obj, 5, max_width=0.03, spread=0.0, max_rounds=3)
    assert str(error.value) == ("found only 0 parallel-jaw grasps of 5 on box (trimesh.creation) with max_width 0.03; "
                                "the object may be wider than the jaws open (0.1 across).")
    streams = [np.random.default_rng(2), np.random.default_rng(2)]
    for stream, rounds in zip(streams, ({}, {"max_rounds": 50})):
        with pytest.raises(ValueError, match="^found only 0"):
            parallel_jaw_grasps(obj, 5, max_width=0.03, spread=0.0, seed=stream, **rounds)
    assert streams[0].random() == streams[1].random()


def test_closings_are_tilted_independently_every_way():
    """spread 0.3 tilts each closing's axis from the sampled inward normal by its own Gaussian
    noise: on the sphere with jaws wider than it (every closing grips), the tangential parts of the
    axes (relative to contact A's normal) along a fixed direction take both signs about equally."""
    obj = resolve_object("icosphere")
    jaws = parallel_jaw_grasps(obj, 200, max_width=0.2, spread=0.3, seed=6)
    n = jaws.grasp.normals[:, 0]
    tangential = jaws.axis - np.einsum("bd,bd->b", jaws.axis, n)[:, None] * n
    share = np.mean(tangential @ np.array([1.0, 1.0, 1.0]) > 0.0)
    assert 0.3 < share < 0.7


def test_closings_that_clip_an_edge_or_reach_with_one_pad_do_not_grip():
    """On the box (half sizes 0.03, 0.02, 0.05): a line along (1, -1, 0)/sqrt2 through (0.03 - d,
    0.02 - d, z) enters the y face and leaves the x face after 2 sqrt2 d: with d = 3.5e-4 that is a
    grip of that width, contacts at -+sqrt2 d along the line; with d = 5e-6 it grazes the edge
    (under 0.1 % of the size, no grip). A closing with the box behind jaw A's start (only B reaches
    it) or beyond jaw B's start (only A) is no grip either; a closing across y beside it grips."""
    obj = resolve_object("box")
    d = np.array([1.0, -1.0, 0.0]) / np.sqrt(2.0)
    clips = [np.array([0.03 - delta, 0.02 - delta, 0.013]) for delta in (3.5e-4, 5e-6)]
    rows, points, normals, width = close_jaws(obj, np.array([c - 0.01 * d for c in clips]), np.array([d, d]), 0.02)
    assert list(rows) == [0] and width[0] == pytest.approx(2.0 * np.sqrt(2.0) * 3.5e-4, rel=1e-9)
    assert np.allclose(points[0], [clips[0] - np.sqrt(2.0) * 3.5e-4 * d, clips[0] + np.sqrt(2.0) * 3.5e-4 * d],
                       atol=1e-12)
    assert np.allclose(normals[0], [[0.0, -1.0, 0.0], [-1.0, 0.0, 0.0]])
    up, across = np.array([0.0, 0.0, 1.0]), np.array([0.0, -1.0, 0.0])
    for lonely in ([0.001, 0.002, 0.08], [0.001, 0.002, -0.3]):  # max_width 0.1: box behind A / beyond B
        starts, axes = np.array([lonely, [0.01, 0.03, 0.02]]), np.array([up, across])
        rows, points, normals, width = close_jaws(obj, starts, axes, 0.1 if lonely[2] < 0 else 0.2)
        assert list(rows) == [1] and width[0] == pytest.approx(0.04, rel=1e-9)
