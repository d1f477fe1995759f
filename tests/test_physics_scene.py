"""The MuJoCo scene against hand-computed values: the object's mass properties (closed forms of the
L prism's two boxes, of a box for the hull of an open mesh), every field of the MJCF text against
its inputs, contacts moved onto the convex hull (a concave corner, the clip of rounded normals), the
scene's fields, tolerances at their boundaries and the warnings and errors word for word."""

import warnings
import xml.etree.ElementTree as ET

import numpy as np
import pytest

pytest.importorskip("mujoco")

import trimesh  # noqa: E402
from test_mesh import L_BOXES, MOTION, l_prism, moved, points_at  # noqa: E402

import ellipgrasp as eg  # noqa: E402
from ellipgrasp.mesh import mesh_object, resolve_object  # noqa: E402
from ellipgrasp.physics import build_scene  # noqa: E402
from ellipgrasp.physics._mujoco import mujoco  # noqa: E402
from ellipgrasp.physics.scene import FINGER_MASS, NOSLIP_ITERATIONS, _mass_properties, _on_faces, scene_xml  # noqa: E402


def _box_inertia(mass, sides):
    """Inertia tensor of a uniform box about its centre: m/12 (b^2 + c^2, ...) on the diagonal."""
    a2 = np.asarray(sides, dtype=float) ** 2
    return mass / 12.0 * np.diag([a2[1] + a2[2], a2[0] + a2[2], a2[0] + a2[1]])


def _l_mass_properties(density):
    """Mass, centre and inertia tensor about it of the (unmoved) L prism from its two boxes: each box's
    own tensor plus the parallel-axis term m (|r|^2 E - r r^T), r from the common centre of mass."""
    low, high = np.array(L_BOXES).transpose(1, 0, 2)
    masses = density * np.prod(high - low, axis=1)
    centers = (low + high) / 2
    center = masses @ centers / masses.sum()
    inertia = np.zeros((3, 3))
    for m, sides, r in zip(masses, high - low, centers - center):
        inertia += _box_inertia(m, sides) + m * (r @ r * np.eye(3) - np.outer(r, r))
    return masses.sum(), center, inertia


def _moved_l_grasp():
    """The moved L prism and a soft + hard grasp on two of its hull faces: the bar's end (x = 3) and
    the arm's left side (x = 0), pushing along -x and +x of the L's own frame."""
    obj = mesh_object(l_prism(MOTION), "L")
    R = MOTION[:3, :3]
    grasp = eg.Grasp([moved([3.0, 0.5, 0.25]), moved([0.0, 1.5, 0.25])], [R @ [-1.0, 0.0, 0.0], R @ [1.0, 0.0, 0.0]],
                     [0.4, 0.6], [2.0, 3.0], torque_scale=obj.torque_scale, center=obj.center,
                     contact=["soft", "hard"], torsion=[0.02, 0.0])
    return obj, grasp


def _no_stray_text(root):
    """Every element of the MJCF holds only whitespace besides its children."""
    return all(not (e.text or "").strip() and not (e.tail or "").strip() for e in root.iter())


def test_mass_and_inertia_of_the_moved_l_prism_in_closed_form():
    """_mass_properties of the (watertight, not convex) moved L: density x volume 2 and the two-box
    tensor turned by the motion (R I R^T; every product of inertia non-zero), not its hull's; the
    compiled model reads the same mass and full tensor from the MJCF (principal axes turned back)."""
    obj, grasp = _moved_l_grasp()
    mass, center, inertia = _l_mass_properties(700.0)
    R = MOTION[:3, :3]
    expected = R @ inertia @ R.T
    assert mass == pytest.approx(1400.0) and np.all(np.abs(expected[np.triu_indices(3, 1)]) > 1.0)
    got_mass, got_inertia = _mass_properties(obj, 700.0)
    assert got_mass == pytest.approx(mass, rel=1e-12)
    np.testing.assert_allclose(got_inertia, expected, rtol=0, atol=1e-9 * np.max(np.abs(expected)))
    model = mujoco.MjModel.from_xml_string(scene_xml(obj, grasp, "ideal", 1e-3, 0.05, 700.0, 0.0))
    body = model.body("object").id
    Q = np.zeros(9)
    mujoco.mju_quat2Mat(Q, model.body_iquat[body])
    Q = Q.reshape(3, 3)
    assert model.body_mass[body] == pytest.approx(mass, rel=1e-10)
    np.testing.assert_allclose(Q @ np.diag(model.body_inertia[body]) @ Q.T, expected, rtol=0,
                               atol=1e-8 * np.max(np.abs(expected)))
    np.testing.assert_allclose(model.body_ipos[body], 0.0, atol=1e-12)
    np.testing.assert_allclose(obj.center, moved(center), atol=1e-12)


def test_mjcf_fields_match_the_grasp():
    """scene_xml of the moved L with position fingers: mesh vertices relative to the centre; a finger
    per contact a radius back along its normal from the contact (relative to the centre), sliding
    along the normal, of FINGER_MASS x the object's mass; pairs of condim 4 (soft: mu mu mu_tau) and
    3 (hard: mu mu 0), solref twice the time step; kp the stiffness, kv = 2 sqrt(kp m_finger)
    (critical damping), force range +-max force; no-slip iterations with a soft contact only."""
    obj, grasp = _moved_l_grasp()
    timestep, radius, stiffness = 1e-3, 0.05, 80.0
    root = ET.fromstring(scene_xml(obj, grasp, "preload", timestep, radius, 700.0, stiffness))
    assert _no_stray_text(root)
    option = root.find("option")
    assert float(option.get("timestep")) == timestep and int(option.get("noslip_iterations")) == NOSLIP_ITERATIONS
    vertices = np.array(root.find("asset/mesh").get("vertex").split(), dtype=float).reshape(-1, 3)
    np.testing.assert_allclose(vertices, obj.mesh.vertices - moved(_l_mass_properties(1.0)[1]), atol=1e-10)
    finger_mass = FINGER_MASS * 1400.0
    fingers = root.findall("worldbody/body")[1:]
    assert [f.get("name") for f in fingers] == ["finger0", "finger1"]
    for i, finger in enumerate(fingers):
        p, n = grasp.points[i] - obj.center, grasp.normals[i]
        np.testing.assert_allclose(np.array(finger.get("pos").split(), dtype=float), p - radius * n, atol=1e-10)
        np.testing.assert_allclose(np.array(finger.find("joint").get("axis").split(), dtype=float), n, atol=1e-10)
        tip = finger.find("geom")
        assert float(tip.get("size")) == radius and float(tip.get("mass")) == pytest.approx(finger_mass, rel=1e-8)
    pairs = root.findall("contact/pair")
    assert [p.get("condim") for p in pairs] == ["4", "3"]
    assert [p.get("friction") for p in pairs] == ["0.4 0.4 0.02 0 0", "0.6 0.6 0 0 0"]
    assert {p.get("solref") for p in pairs} == {"0.002 1"}
    actuators = root.findall("actuator/position")
    assert [float(a.get("kp")) for a in actuators] == [stiffness] * 2
    kv = 2.0 * np.sqrt(stiffness * finger_mass)
    assert [float(a.get("kv")) for a in actuators] == pytest.approx([kv, kv], rel=1e-8)
    assert [a.get("forcerange") for a in actuators] == ["-2 2", "-3 3"]
    hard = eg.Grasp(grasp.points, grasp.normals, 0.5, 5.0, torque_scale=obj.torque_scale, center=obj.center)
    root = ET.fromstring(scene_xml(obj, hard, "ideal", timestep, radius, 700.0, stiffness))
    assert _no_stray_text(root) and root.find("option").get("noslip_iterations") == "0"
    assert [a.get("joint") for a in root.findall("actuator/motor")] == ["slide0", "slide1"]


def test_an_open_mesh_takes_its_hull_mass_properties_with_a_warning_naming_the_caller():
    """A box of sides (0.2, 0.3, 0.4) with one face removed is not watertight: its mass properties are
    the full box's (hull) in closed form, with a warning naming it and pointing at scene_xml's caller."""
    sides = np.array([0.2, 0.3, 0.4])
    mesh = trimesh.creation.box(extents=sides)
    mesh.update_faces(np.arange(len(mesh.faces)) != 0)
    with pytest.warns(UserWarning, match="not watertight"):
        obj = mesh_object(mesh, "open box")
    grasp = eg.Grasp([[-0.1, 0.0, 0.0], [0.1, 0.0, 0.0]], [[1.0, 0.0, 0.0], [-1.0, 0.0, 0.0]], 0.5, 5.0)
    with pytest.warns(UserWarning) as caught:
        model = mujoco.MjModel.from_xml_string(scene_xml(obj, grasp, "ideal", 1e-3, 0.01, 500.0, 0.0))
    assert [str(w.message) for w in caught] == [
        "open box is not watertight: the physics model uses its convex hull's mass properties."]
    assert points_at(caught[0], __file__)
    mass = 500.0 * np.prod(sides)
    body = model.body("object").id
    assert model.body_mass[body] == pytest.approx(mass, rel=1e-10)
    np.testing.assert_allclose(np.sort(model.body_inertia[body]), np.sort(np.diag(_box_inertia(mass, sides))),
                               rtol=1e-9)


def test_the_open_mesh_warning_names_the_caller_of_build_scene():
    """Through build_scene (two package functions deeper than scene_xml) the not-watertight warning
    still names the user's line, not the package's."""
    mesh = trimesh.creation.box(extents=(0.2, 0.3, 0.4))
    mesh.update_faces(np.arange(len(mesh.faces)) != 0)
    with pytest.warns(UserWarning, match="not watertight"):
        obj = mesh_object(mesh, "open box")
    grasp = eg.Grasp([[-0.1, 0.0, 0.0], [0.1, 0.0, 0.0]], [[1.0, 0.0, 0.0], [-1.0, 0.0, 0.0]], 0.5, 5.0)
    with pytest.warns(UserWarning) as caught:
        build_scene(obj, grasp)
    watertight = [w for w in caught if "not watertight" in str(w.message)]
    assert len(watertight) == 1 and points_at(watertight[0], __file__)


def test_a_contact_in_a_concave_corner_moves_to_the_hull_face_bridging_it():
    """_on_faces on the L prism: a contact on the arm's inner side (x = 1) at y = 1.9 lies 0.2 / sqrt 5
    inside the hull face from (3, 1) to (1, 2) (outward normal (1, 2, 0) / sqrt 5): it moves along that
    normal to (1.04, 1.98) and takes its inward normal, arccos(1 / sqrt 5) = 63.43 degrees from (-1, 0, 0)."""
    obj = mesh_object(l_prism(), "L")
    grasp = eg.Grasp([[1.0, 1.9, 0.25], [3.0, 0.5, 0.25]], [[-1.0, 0.0, 0.0], [-1.0, 0.0, 0.0]], 0.5)
    simulated, deviation = _on_faces(obj, grasp, extent=3.0, tolerance=1e-4)
    np.testing.assert_allclose(simulated.points, [[1.04, 1.98, 0.25], [3.0, 0.5, 0.25]], atol=1e-12)
    np.testing.assert_allclose(simulated.normals[0], -np.array([1.0, 2.0, 0.0]) / np.sqrt(5), atol=1e-12)
    assert deviation == pytest.approx(np.degrees(np.arccos(1 / np.sqrt(5))), rel=1e-12)


def test_normals_equal_or_opposite_to_their_faces_deviate_by_0_and_180_degrees():
    """On the moved L's bar end the face normal's dot with itself rounds to 1 + 2^-52: the deviation is
    still 0 (not NaN), and an outward (opposite) normal there deviates by 180 degrees."""
    obj = mesh_object(l_prism(MOTION), "L")
    hull = obj.mesh.convex_hull
    face = int(np.argmax(hull.face_normals @ (MOTION[:3, :3] @ [1.0, 0.0, 0.0])))
    inward, point = -hull.face_normals[face], hull.triangles_center[face]
    other = [moved([0.0, 1.5, 0.25]), MOTION[:3, :3] @ [1.0, 0.0, 0.0]]
    for normal, expected in ((inward, 0.0), (-inward, 180.0)):
        grasp = eg.Grasp([point, other[0]], [normal, other[1]], 0.5)
        assert abs(np.einsum("d,d->", grasp.normals[0], inward)) > 1.0  # rounded past 1: arccos needs the clip
        assert _on_faces(obj, grasp, extent=3.0, tolerance=1e-4)[1] == pytest.approx(expected, abs=1e-6)


def _box_pair(obj, tilt_degrees=0.0, max_force=(4.0, 5.0)):
    """Two hard fingers on the box's x faces (the first normal tilted in the x-y plane)."""
    tilt = np.radians(tilt_degrees)
    return eg.Grasp([[-0.03, 0.0, 0.01], [0.03, 0.0, 0.01]], [[np.cos(tilt), np.sin(tilt), 0.0], [-1.0, 0.0, 0.0]],
                    0.5, list(max_force), torque_scale=obj.torque_scale, center=obj.center)


def test_scene_fields_of_a_box_pair_from_the_defaults():
    """build_scene of the (convex, watertight: no warning) 0.06 x 0.04 x 0.1 box: mass 500 kg/m^3 x its
    volume, fingertips 1 % of the largest extent (or the radius given), the scene's own data, object,
    preload, stiffness preload x largest max force / (1 % of the extent) = 0.3 x 5 / 0.001, and the
    normals' change 10 degrees (the first finger's normal tilted off its face)."""
    box = resolve_object("box")
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        scene = build_scene(box, _box_pair(box, 10.0))
    model = scene.model
    assert model.body_mass[scene.body] == pytest.approx(500.0 * 0.06 * 0.04 * 0.1, rel=1e-12)
    np.testing.assert_allclose(model.geom_size[[model.geom("tip0").id, model.geom("tip1").id], 0], 0.001, rtol=1e-9)
    assert isinstance(scene.data, mujoco.MjData) and scene.data.qpos.shape == (model.nq,)
    assert scene.obj is box and scene.controller == "ideal" and scene.timestep == 5e-4
    assert scene.preload == 0.3 and scene.stiffness == pytest.approx(1500.0, rel=1e-12)
    assert scene.normal_deviation == pytest.approx(10.0, rel=1e-9)
    np.testing.assert_allclose(scene.normals, [[1.0, 0.0, 0.0], [-1.0, 0.0, 0.0]], atol=1e-12)
    given = build_scene(box, _box_pair(box), controller="preload", preload=1.0, finger_radius=0.004)
    assert given.model.geom("tip1").size[0] == pytest.approx(0.004, rel=1e-9)
    assert given.preload == 1.0 and given.stiffness == pytest.approx(5.0 / 0.001, rel=1e-12)


def test_a_scene_of_a_concave_object_is_relative_to_its_centre_and_warns():
    """build_scene of the moved L (not convex): one warning, word for word, pointing at the caller; the
    contacts relative to the centre of mass (the two-box closed form), in the object's frame."""
    obj, grasp = _moved_l_grasp()
    with pytest.warns(UserWarning) as caught:
        scene = build_scene(obj, grasp)
    assert [str(w.message) for w in caught] == [
        "L is not convex: MuJoCo collides its convex hull (the contacts lie on it, so the fingertips touch them; "
        "the object's other concavities are filled)."]
    assert points_at(caught[0], __file__)
    center = _l_mass_properties(1.0)[1]
    R = MOTION[:3, :3]
    expected = (np.array([[3.0, 0.5, 0.25], [0.0, 1.5, 0.25]]) - center) @ R.T
    np.testing.assert_allclose(scene.points, expected, atol=1e-12)


def test_hull_and_surface_tolerances_hold_at_their_boundaries():
    """A 2 x 1.5 x 1 box (extent 2) with a contact 0.25 inside it (x = 0.75; its nearest face x = 1):
    0.25 / 2 = 0.125 of the extent below the hull and from the surface, so tolerances of 0.125 accept it
    ("at most") and move it onto the face; 0.1 refuses it."""
    obj = mesh_object(trimesh.creation.box(extents=[2.0, 1.5, 1.0]), "block")
    grasp = eg.Grasp([[0.75, 0.0, 0.0], [-1.0, 0.0, 0.0]], [[-1.0, 0.0, 0.0], [1.0, 0.0, 0.0]], 0.5, 5.0)
    scene = build_scene(obj, grasp, hull_tolerance=0.125, surface_tolerance=0.125)
    np.testing.assert_allclose(scene.grasp.points, [[1.0, 0.0, 0.0], [-1.0, 0.0, 0.0]], atol=1e-12)
    with pytest.raises(ValueError, match="inside its convex hull"):
        build_scene(obj, grasp, hull_tolerance=0.1, surface_tolerance=0.125)
    with pytest.raises(ValueError, match=r"^contact 1 lies 0\.25 from the surface of block \(at most 0\.1 x"):
        build_scene(obj, grasp, hull_tolerance=0.125, surface_tolerance=0.1)


def test_a_contact_below_the_hull_is_named_with_its_depth():
    """The L prism scaled to 0.3 x 0.2 x 0.05 (extent 0.3): a contact on the arm's inner side at
    (0.1, 0.19) lies 0.02 / sqrt 5 = 0.008944 below the hull face bridging the corner, 2.98 % of the
    extent; it is the second of three contacts."""
    obj = mesh_object(l_prism(np.diag([0.1, 0.1, 0.1, 1.0])), "small L")
    grasp = eg.Grasp([[0.3, 0.05, 0.025], [0.1, 0.19, 0.025], [0.0, 0.15, 0.025]],
                     [[-1.0, 0.0, 0.0], [-1.0, 0.0, 0.0], [1.0, 0.0, 0.0]], 0.5, 5.0)
    message = ("contact 2 lies 2.98% of the object's size inside its convex hull; MuJoCo collides the mesh by its "
               "hull, so the fingertip could not touch it there.")
    with pytest.raises(ValueError) as raised:
        build_scene(obj, grasp)
    assert str(raised.value) == message
