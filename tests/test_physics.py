"""The MuJoCo check: simulated resistance against the exact prediction on a box and a sphere (the
ideal controller), an antipodal pair that fails its axis torque with hard contacts and holds it
with soft ones, the preload controller against the exact resistance of its squeeze, the scene's
checks and the command line."""

import json

import numpy as np
import pytest

pytest.importorskip("mujoco")

import ellipgrasp as eg  # noqa: E402
from ellipgrasp.cli import main  # noqa: E402
from ellipgrasp.mesh import resolve_object  # noqa: E402
from ellipgrasp.physics import AXES, build_scene, simulate_directions  # noqa: E402

#: The issue's agreement: within 3 % of the prediction.
AGREEMENT = 0.03


@pytest.fixture(scope="module")
def box():
    return resolve_object("box")


def _pair(obj, contact):
    """Two fingers on the box's x faces, 1 cm above the centre."""
    points = np.array([[-0.03, 0.0, 0.01], [0.03, 0.0, 0.01]])
    normals = np.array([[1.0, 0.0, 0.0], [-1.0, 0.0, 0.0]])
    return eg.Grasp(points, normals, 0.5, 5.0, torque_scale=obj.torque_scale, center=obj.center, contact=contact,
                    torsion=0.005 if contact == "soft" else None)


def test_antipodal_pair_fails_its_axis_torque_with_hard_contacts_and_holds_it_with_soft_ones(box):
    axis_torque = AXES[[3, 9]]  # +tx, -tx
    hard = simulate_directions(build_scene(box, _pair(box, "hard")), axis_torque)
    np.testing.assert_array_equal(hard.predicted, 0.0)
    assert np.all(hard.zero_failed) and np.all(hard.simulated == 0.0)
    soft = simulate_directions(build_scene(box, _pair(box, "soft")), axis_torque)
    np.testing.assert_allclose(soft.predicted, 2 * 0.005 * 5.0 * box.torque_scale, rtol=1e-6)  # 2 mu_tau fmax gamma
    assert np.all(np.abs(soft.ratio - 1) <= AGREEMENT)


def test_force_closure_grasp_of_the_box_matches_the_prediction_in_every_axis(box):
    result = simulate_directions(build_scene(box, _pair(box, "soft")))
    assert np.all(result.predicted > 0)
    assert np.all(np.abs(result.ratio - 1) <= AGREEMENT), result.ratio


def test_tetrahedral_grasp_of_a_sphere_matches_the_prediction():
    sphere = resolve_object("icosphere")
    mesh = sphere.mesh
    directions = np.array([[1, 1, 1], [1, -1, -1], [-1, 1, -1], [-1, -1, 1]]) / np.sqrt(3)
    faces = [int(np.argmax(mesh.face_normals @ d)) for d in directions]  # the faces facing the tetrahedron's corners
    grasp = eg.Grasp(mesh.triangles_center[faces], -mesh.face_normals[faces], 0.5, 5.0,
                     torque_scale=sphere.torque_scale, center=sphere.center)
    result = simulate_directions(build_scene(sphere, grasp), AXES[[0, 1, 5, 6, 10]])
    assert np.all(result.predicted > 0)
    assert np.all(np.abs(result.ratio - 1) <= AGREEMENT), result.ratio


def test_preload_fingers_hold_what_their_squeeze_predicts(box):
    """Position fingers squeezing with 0.3 x max force hold, across the pair's axis, what the exact
    model predicts for contacts whose max force is that squeeze."""
    grasp = _pair(box, "soft")
    across = AXES[[1, 2, 3]]  # +fy, +fz, +tx: the fingers' forces stay at the squeeze
    result = simulate_directions(build_scene(box, grasp, controller="preload", preload=0.3), across)
    squeezed = eg.resistance(grasp.with_forces(max_force=0.3 * 5.0), across).resistance
    np.testing.assert_allclose(result.simulated, squeezed, rtol=0.05)


@pytest.mark.parametrize("make, message", [
    (lambda o, g: build_scene(o, eg.Grasp(np.stack([g.points] * 2), np.stack([g.normals] * 2), 0.5, 5.0)),
     r"^grasp must be one spatial ellipgrasp\.Grasp \(batch shape \(\)\); index a batch first\.$"),
    (lambda o, g: build_scene(o, g, controller="magic"), r"^controller must be one of 'ideal', 'preload'; got 'magic'\.$"),
    (lambda o, g: build_scene(o, g, controller="preload", preload=1.5),
     r"^preload must be a share of max force in \(0, 1\]; got 1\.5\.$"),
    (lambda o, g: build_scene(o, g, preload=0.0), r"^preload must be a share of max force in \(0, 1\]; got 0\.0\.$"),
    (lambda o, g: build_scene(o, eg.Grasp(g.points * 1.5, g.normals, 0.5, 5.0)), "from the surface"),
])
def test_bad_scenes_are_named(box, make, message):
    with pytest.raises(ValueError, match=message):
        make(box, _pair(box, "hard"))


def test_a_contact_inside_the_convex_hull_is_refused():
    torus = resolve_object("torus")
    mesh = torus.mesh
    inner = int(np.argmin(np.linalg.norm(mesh.triangles_center[:, :2], axis=1)))  # a face of the hole
    outer = int(np.argmax(np.linalg.norm(mesh.triangles_center[:, :2], axis=1)))
    faces = [inner, outer]
    grasp = eg.Grasp(mesh.triangles_center[faces], -mesh.face_normals[faces], 0.5, 5.0, torque_scale=torus.torque_scale,
                     center=torus.center)
    with pytest.raises(ValueError, match="inside its convex hull"):
        build_scene(torus, grasp)


def test_command_line(tmp_path, capsys, box):
    path = tmp_path / "pair.json"
    path.write_text(json.dumps({"defaults": {"friction": 0.5, "max_force": 5.0, "torque_scale": box.torque_scale,
                                             "contact": "soft", "torsion": 0.005},
                                "grasps": [{"name": "pair", "points": [[-0.03, 0.0, 0.01], [0.03, 0.0, 0.01]],
                                            "normals": [[1, 0, 0], [-1, 0, 0]]}]}))
    assert main(["simulate", "box", "--grasp", str(path), "--format", "json"]) == 0
    out = json.loads(capsys.readouterr().out)
    directions = out["grasps"][0]["directions"]
    assert len(directions) == 12 and {"u", "predicted", "simulated"} <= set(directions[0])
    assert all(abs(d["simulated"] / d["predicted"] - 1) <= AGREEMENT for d in directions)
    assert main(["simulate", "box", "--grasp", str(path), "--preload", "2", "--controller", "preload"]) == 2
    assert "--preload must be a share" in capsys.readouterr().err


def _result(predicted, simulated, zero_failed, fc):
    return {"ideal": {"predicted": predicted, "simulated": simulated, "zero_failed": zero_failed},
            "fc": {"ellipsoid": fc[0], "exact": fc[1], "sound": fc[2], "polyhedral": fc[3]}}


def test_study_verdicts_and_ratios_from_results():
    from ellipgrasp.studies.physics_study import _ratios, _verdict_rows, simulation_holds

    holds = _result([2.0, 1.0], [2.02, 0.9], [False, False], (True, True, True, True))
    fails = _result([2.0, 0.0], [1.98, 0.0], [False, True], (True, False, False, True))
    assert simulation_holds(holds) and not simulation_holds(fails)
    ratios = _ratios([holds, fails])
    assert ratios["directions"] == 3 and ratios["within_3_percent"] == pytest.approx(2 / 3)
    assert ratios["zero_directions"] == 1 and ratios["zero_failed"] == 1 and ratios["min"] == pytest.approx(0.9)
    rows = {row[0]: row[1:] for row in _verdict_rows([holds, fails])}
    assert rows["exact"] == ["2 / 2", 0, 0] and rows["ellipsoid"] == ["1 / 2", 1, 0]


def _rotation(axis, angle):
    """Rotation matrix about a coordinate axis (0, 1, 2) by angle (right-handed)."""
    c, s = np.cos(angle), np.sin(angle)
    i, j = [k for k in range(3) if k != axis]
    R = np.eye(3)
    R[i, i], R[i, j], R[j, i], R[j, j] = c, -s, s, c
    return R


def test_slip_and_motion_of_poses_in_closed_form():
    """contact_slip and contact_motion on hand-made poses of a two-contact scene (a soft contact at the
    origin pushing along +z, a hard one at (1, 0, 0) pushing along -x; extent 2): a translation v
    slips each contact by v's part across its normal (largest |(0, 0.2, 0.3)| = 0.3606) and moves them
    by |v|; a turn by 0.1 about z (after a first pose turned about x) spins the soft contact by 0.1
    (times the extent) and slips the hard one by sin 0.1; a turn about x moves neither contact."""
    from types import SimpleNamespace

    from ellipgrasp.physics.check import contact_motion, contact_slip

    scene = SimpleNamespace(points=np.array([[0.0, 0.0, 0.0], [1.0, 0.0, 0.0]]),
                            normals=np.array([[0.0, 0.0, 1.0], [-1.0, 0.0, 0.0]]), extent=2.0,
                            grasp=SimpleNamespace(soft=np.array([True, False])))
    R0, p0, v = _rotation(0, 0.4), np.array([0.3, -0.2, 0.1]), np.array([0.1, 0.2, 0.3])
    # a translation of the posed object: every material point moves by v
    assert contact_slip(scene, p0, R0, p0 + v, R0) == pytest.approx(np.hypot(0.2, 0.3) / 2, rel=1e-12)
    assert contact_motion(scene, p0, R0, p0 + v, R0) == pytest.approx(np.linalg.norm(v) / 2, rel=1e-12)
    # from the identity pose, a turn by 0.1 about z (the soft contact's normal, through it)
    Rz = _rotation(2, 0.1)
    assert contact_slip(scene, np.zeros(3), np.eye(3), np.zeros(3), Rz) == pytest.approx(0.1, rel=1e-9)
    assert contact_motion(scene, np.zeros(3), np.eye(3), np.zeros(3), Rz) == pytest.approx(0.1, rel=1e-9)
    hard_only = SimpleNamespace(**{**vars(scene), "grasp": SimpleNamespace(soft=np.array([False, False]))})
    assert contact_slip(hard_only, np.zeros(3), np.eye(3), np.zeros(3), Rz) == pytest.approx(np.sin(0.1) / 2, rel=1e-9)
    # a turn about x leaves both contact points where they are and spins no normal
    assert contact_slip(scene, np.zeros(3), np.eye(3), np.zeros(3), _rotation(0, 0.3)) == pytest.approx(0.0, abs=1e-15)
    # the turn is measured from the first pose: R = Rz(0.2) R0 turns by 0.2 about z, not by R's own angle
    assert contact_slip(scene, np.zeros(3), R0, np.zeros(3), Rz @ Rz @ R0) == pytest.approx(0.2, rel=1e-9)


def test_contacts_moved_onto_the_hull_faces_keep_the_grasp_and_report_the_normals_change():
    """_on_faces on the L prism: contacts on its faces keep their points, take the faces' inward
    normals (the largest change, 10 degrees, reported), and keep friction, bounds, torque scale,
    centre, contact kinds and torsion; a contact 0.25 inside the solid is named with its distance."""
    from test_mesh import l_prism

    from ellipgrasp.mesh import mesh_object
    from ellipgrasp.physics.scene import _on_faces

    obj = mesh_object(l_prism(), "L")
    tilt = np.radians(10.0)
    grasp = eg.Grasp([[3.0, 0.5, 0.25], [0.0, 1.0, 0.25]], [[-np.cos(tilt), np.sin(tilt), 0.0], [1.0, 0.0, 0.0]],
                     [0.4, 0.6], [2.0, 3.0], [0.1, 0.0], torque_scale=0.7, center=[1.0, 0.5, 0.2],
                     contact=["soft", "hard"], torsion=[0.02, 0.0])
    moved, deviation = _on_faces(obj, grasp, extent=3.0, tolerance=1e-4)
    assert deviation == pytest.approx(10.0, rel=1e-9)
    np.testing.assert_allclose(moved.points, grasp.points, atol=1e-12)
    np.testing.assert_allclose(moved.normals, [[-1.0, 0.0, 0.0], [1.0, 0.0, 0.0]], atol=1e-12)
    for name in ("friction", "max_force", "min_force", "torque_scale", "center", "soft", "torsion"):
        np.testing.assert_array_equal(getattr(moved, name), getattr(grasp, name), err_msg=name)
    inside = eg.Grasp([[3.0, 0.5, 0.25], [1.5, 0.5, 0.25]], [[-1.0, 0.0, 0.0], [0.0, 0.0, -1.0]], 0.5)
    with pytest.raises(ValueError, match=r"^contact 2 lies 0\.25 from the surface of L \(at most 0\.0001 x its "
                                         r"extent\); the fingertip would not touch it there\.$"):
        _on_faces(obj, inside, extent=3.0, tolerance=1e-4)
