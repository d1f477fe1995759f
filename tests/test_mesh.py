"""Mesh helpers: reference point, torque scale, facet contacts, bad files."""

import numpy as np
import pytest
import trimesh

from ellipgrasp.mesh import demo_object, facet_grasps, load_mesh, mesh_object


def test_sphere_torque_scale_and_center():
    """An icosphere of radius 2 at (1, 2, 3): centre there, torque scale 1/2."""
    mesh = trimesh.creation.icosphere(subdivisions=2, radius=2.0)
    mesh.apply_translation([1.0, 2.0, 3.0])
    obj = mesh_object(mesh)
    np.testing.assert_allclose(obj.center, [1.0, 2.0, 3.0], atol=1e-9)
    assert obj.torque_scale == pytest.approx(0.5) and obj.watertight


def test_facet_grasps_are_inward_seeded_and_distinct():
    """Facet contacts on a convex shape point towards the centre; the seed fixes them."""
    obj = demo_object()
    g = facet_grasps(obj, 4, 50, friction=0.5, max_force=5.0, seed=3)
    assert g.batch_shape == (50,) and g.contact_count == 4
    inward = np.sum((obj.center - g.points) * g.normals, axis=-1)
    assert np.all(inward > 0)
    np.testing.assert_array_equal(g.points, facet_grasps(obj, 4, 50, 0.5, 5.0, seed=3).points)
    for row in g.points:
        assert len(np.unique(row, axis=0)) == 4
    assert g.torque_scale[0] == pytest.approx(obj.torque_scale)


def test_non_watertight_mesh_warns_and_uses_hull_centroid():
    """An open mesh falls back to its hull centroid, with a warning."""
    mesh = trimesh.creation.box()
    mesh.update_faces(np.arange(len(mesh.faces) - 2))
    with pytest.warns(UserWarning, match="not watertight"):
        obj = mesh_object(mesh, "open box")
    assert not obj.watertight


def test_unreadable_mesh_files_raise(tmp_path):
    """Missing and garbage files give a ValueError naming the file."""
    with pytest.raises(ValueError, match="does not exist"):
        load_mesh(tmp_path / "none.obj")
    bad = tmp_path / "bad.stl"
    bad.write_bytes(b"\x00\x01garbage")
    with pytest.raises(ValueError, match="mesh must be a readable mesh file"):
        load_mesh(bad)


def test_load_mesh_roundtrip(tmp_path):
    """A mesh written as STL loads with the same torque scale."""
    mesh = trimesh.creation.box(extents=[1.0, 2.0, 3.0])
    path = tmp_path / "box.stl"
    mesh.export(path)
    obj = load_mesh(path)
    assert obj.torque_scale == pytest.approx(1.0 / np.linalg.norm([0.5, 1.0, 1.5]))


def test_facet_grasps_rejects_bad_counts():
    """fingers and count must be positive integers, fingers at most the faces."""
    obj = demo_object()
    with pytest.raises(ValueError, match="fingers must be an integer >= 1"):
        facet_grasps(obj, 0, 3)
    with pytest.raises(ValueError, match="fingers must be at most the number of faces"):
        facet_grasps(obj, 10_000, 3)


def test_inside_out_mesh_is_inverted_and_noted():
    """A box wound inside out gets outward normals back, so contact normals point inwards."""
    mesh = trimesh.creation.box(extents=(2.0, 2.0, 2.0))
    mesh.invert()
    assert mesh.volume < 0
    obj = mesh_object(mesh, "inverted box")
    assert obj.mesh.volume == pytest.approx(8.0)
    assert any("inside out" in note for note in obj.notes)
    g = facet_grasps(obj, 3, 10, seed=1)
    assert np.all(np.sum((obj.center - g.points) * g.normals, axis=-1) > 0)


@pytest.mark.parametrize("extent, units", [(0.12, "metres"), (2.5, "metres"), (60.0, "millimetres"),
                                           (2500.0, "millimetres"), (5e4, "unknown")])
def test_units_guessed_from_the_largest_extent(extent, units):
    obj = mesh_object(trimesh.creation.box(extents=(extent, extent / 2, extent / 3)))
    assert obj.units.startswith(units)
    assert f"units guessed: {obj.units}" in obj.describe()


def test_nan_vertices_and_degenerate_faces():
    mesh = trimesh.creation.box()
    bad = trimesh.Trimesh(np.where(np.arange(8)[:, None] == 0, np.nan, mesh.vertices), mesh.faces, process=False)
    with pytest.raises(ValueError, match="finite vertex"):
        mesh_object(bad)
    # a zero-area sliver added to a box is dropped and noted; the rest is untouched
    vertices = np.vstack([mesh.vertices, [[0.5, 0.5, 0.5]]])
    faces = np.vstack([mesh.faces, [[0, 0, 8]]])
    obj = mesh_object(trimesh.Trimesh(vertices, faces, process=False), "box with a sliver")
    assert len(obj.mesh.faces) == 12 and obj.watertight
    assert any("zero-area" in note for note in obj.notes)
    sheet = trimesh.Trimesh([[0, 0, 0], [1, 0, 0], [0, 1, 0], [1, 1, 0]], [[0, 1, 2], [1, 3, 2]], process=False)
    with pytest.raises(ValueError, match="must enclose a volume"):
        mesh_object(sheet, "sheet")


def test_resolve_object_names_and_bad_names():
    from ellipgrasp.mesh import SHAPES, resolve_object

    for name in SHAPES:
        obj = resolve_object(name)
        assert obj.watertight and obj.units == "metres"
    with pytest.raises(ValueError, match="mesh must be a mesh file, 'bunny' or one of"):
        resolve_object("no-such-shape")
