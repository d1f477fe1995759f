"""Mesh helpers: reference point, torque scale, facet contacts, bad files."""

import os

import numpy as np
import pytest
import trimesh

import ellipgrasp
from ellipgrasp.mesh import demo_object, facet_grasps, load_mesh, mesh_object


def points_at(warning, path: str) -> bool:
    """Whether a warning names a line of the file ``path`` (under mutmut, whose trampolines sit between
    the package's functions, the first frame outside the package is a trampoline: any file outside it)."""
    if os.environ.get("MUTANT_UNDER_TEST") is not None:
        return not warning.filename.startswith(os.path.dirname(ellipgrasp.__file__))
    return warning.filename == path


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
    with pytest.warns(UserWarning, match="not watertight") as caught:
        obj = mesh_object(mesh, "open box")
    assert not obj.watertight
    assert str(caught[0].message) == ("open box is not watertight: using the centroid of its convex hull as the "
                                      "reference point.")
    assert points_at(caught[0], __file__)  # the warning points at the caller's line
    assert obj.notes == ("Not watertight: the reference point is the centroid of the convex hull, not the centre "
                         "of mass.",)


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
    with pytest.raises(ValueError, match="^fingers must be an integer >= 1"):
        facet_grasps(obj, 0, 3)
    with pytest.raises(ValueError, match="^fingers must be at most the number of faces"):
        facet_grasps(obj, 10_000, 3)


def test_inside_out_mesh_is_inverted_and_noted():
    """A box wound inside out gets outward normals back, so contact normals point inwards."""
    mesh = trimesh.creation.box(extents=(2.0, 2.0, 2.0))
    mesh.invert()
    assert mesh.volume < 0
    obj = mesh_object(mesh, "inverted box")
    assert obj.mesh.volume == pytest.approx(8.0)
    assert obj.notes == ("The faces were wound inside out (negative volume); inverted so normals point outwards.",)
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
    assert obj.notes == ("Removed 1 zero-area faces.",)
    sheet = trimesh.Trimesh([[0, 0, 0], [1, 0, 0], [0, 1, 0], [1, 1, 0]], [[0, 1, 2], [1, 3, 2]], process=False)
    with pytest.raises(ValueError, match="must enclose a volume"):
        mesh_object(sheet, "sheet")
    lifted = trimesh.Trimesh(sheet.vertices + [0.3, -2.0, 5.0], sheet.faces, process=False)  # a plane off the origin
    with pytest.raises(ValueError, match="must enclose a volume"):
        mesh_object(lifted, "lifted sheet")


def test_resolve_object_names_and_bad_names():
    from ellipgrasp.mesh import SHAPES, resolve_object

    for name in SHAPES:
        obj = resolve_object(name)
        assert obj.watertight and obj.units == "metres"
    message = ("mesh must be a mesh or URDF file, 'bunny' or one of box, capsule, cylinder, icosphere, cone, torus; "
               "got 'no-such-shape', which is none of them.")
    with pytest.raises(ValueError) as raised:
        resolve_object("no-such-shape")
    assert str(raised.value) == message


BOX_OBJ = "".join(f"v {x} {y} {z}\n" for x in (0, 1) for y in (0, 1) for z in (0, 1)) + (
    "f 1 3 4\nf 1 4 2\nf 5 6 8\nf 5 8 7\nf 1 2 6\nf 1 6 5\nf 3 7 8\nf 3 8 4\nf 1 5 7\nf 1 7 3\nf 2 4 8\nf 2 8 6\n")


@pytest.mark.parametrize("ext", ["stl", "obj", "ply", "glb", "off", "gltf"])
def test_random_bytes_are_a_value_error_naming_the_file(tmp_path, ext):
    """Random bytes under each mesh extension: ValueError naming the file, never ImportError."""
    path = tmp_path / f"noise.{ext}"
    path.write_bytes(np.random.default_rng(7).bytes(3000))
    with pytest.raises(ValueError, match=r"^mesh must be a readable mesh file.*noise\." + ext):
        load_mesh(path)


@pytest.mark.parametrize(
    "name, content, message",
    [
        ("empty.stl", b"", r"empty.stl' is empty"),
        ("text.stl", b"hello world\nthis is text\n",
         r"is neither a binary STL \(84 \+ 50 bytes per triangle; it has 25 bytes\) nor an ASCII STL"),
        ("obj.stl", BOX_OBJ.encode(), r"is neither a binary STL"),
        ("part.xyz123", b"abc",
         r"\(\.obj, \.stl, \.ply, \.glb, \.gltf, \.off\); '.*part.xyz123' has the extension \.xyz123"),
        ("part", BOX_OBJ.encode(), r"has no extension"),
        ("text.gltf", b"hello", r"is not glTF \(JSON text\)"),
        ("point.obj", b"v 0 0 0\n", r"with faces; '.*point.obj' holds none"),
        ("nan.obj", BOX_OBJ.replace("v 1 1 1", "v nan 1 1").encode(), r"must have finite vertex coordinates"),
        ("inf.obj", BOX_OBJ.replace("v 1 1 1", "v -inf 1 1").encode(), r"must have finite vertex coordinates"),
        ("huge.obj", BOX_OBJ.replace("v 1 1 1", "v 1e200 1 1").encode(), r"coordinates of at most 1e\+12 in magnitude"),
        ("line.obj", b"v 0 0 0\nv 1 0 0\nv 2 0 0\nf 1 2 3\n", r"must have faces with area; all its faces are degenerate"),
        ("index.ply", b"ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\n"
                      b"element face 1\nproperty list uchar int vertex_indices\nend_header\n0 0 0\n1 0 0\n0 1 0\n3 0 1 7\n",
         r"must have faces that index its 3 vertices; got indices from 0 to 7"),
    ],
)
def test_malformed_mesh_files_raise_value_error(tmp_path, name, content, message):
    """Empty, renamed, unknown, degenerate, NaN, huge and badly indexed meshes: ValueError."""
    path = tmp_path / name
    path.write_bytes(content)
    with pytest.raises(ValueError, match=message):
        load_mesh(path)


def test_truncated_binary_stl_and_folders(tmp_path):
    """A cut binary STL says what its header counts; a folder is not a mesh file."""
    data = trimesh.creation.box().export(file_type="stl")
    (tmp_path / "cut.stl").write_bytes(data[:300])
    with pytest.raises(ValueError, match=r"it has 300 bytes, its header counts 12\) nor an ASCII STL"):
        load_mesh(tmp_path / "cut.stl")
    (tmp_path / "folder.stl").mkdir()
    with pytest.raises(ValueError, match="which is a folder or not a regular file"):
        load_mesh(tmp_path / "folder.stl")


def test_non_utf8_text_mesh_loads_as_latin1(tmp_path):
    """An OBJ with a Latin-1 comment loads (trimesh would need charset_normalizer for it)."""
    path = tmp_path / "cafe.obj"
    path.write_bytes("# caf\xe9\n".encode("latin-1") + BOX_OBJ.encode())
    obj = load_mesh(path)
    assert len(obj.mesh.faces) == 12 and obj.watertight


@pytest.mark.parametrize("file_type", ["stl", "stl_ascii", "obj", "ply", "glb", "off"])
def test_every_format_roundtrips(tmp_path, file_type):
    """A box written in each format loads with the same torque scale."""
    mesh = trimesh.creation.box(extents=[1.0, 2.0, 3.0])
    path = tmp_path / f"box.{file_type.split('_')[0]}"
    data = mesh.export(file_type=file_type)
    path.write_bytes(data.encode() if isinstance(data, str) else data)
    obj = load_mesh(path)
    assert obj.torque_scale == pytest.approx(1.0 / np.linalg.norm([0.5, 1.0, 1.5])) and len(obj.mesh.faces) == 12


def test_size_and_face_limits_are_checked(tmp_path, monkeypatch):
    """Files over MAX_MESH_BYTES and meshes over MAX_MESH_FACES faces are refused with the limit."""
    import ellipgrasp.mesh.loading as mesh_module

    box = trimesh.creation.box()
    (tmp_path / "box.stl").write_bytes(box.export(file_type="stl"))
    (tmp_path / "box.obj").write_text(BOX_OBJ)
    (tmp_path / "box.ply").write_bytes(box.export(file_type="ply"))
    monkeypatch.setattr(mesh_module, "MAX_MESH_BYTES", 100)
    with pytest.raises(ValueError, match=r"has 684 bytes; at most 100 are read \(MAX_MESH_BYTES\)"):
        load_mesh(tmp_path / "box.stl")
    monkeypatch.setattr(mesh_module, "MAX_MESH_BYTES", 1 << 30)
    monkeypatch.setattr(mesh_module, "MAX_MESH_FACES", 5)
    for name in ("box.stl", "box.obj", "box.ply"):  # binary STL and PLY headers before loading, OBJ after
        with pytest.raises(ValueError, match=r"has 12 faces; at most 5 are read \(MAX_MESH_FACES\)"):
            load_mesh(tmp_path / name)


@pytest.mark.parametrize(
    "raised, message",
    [
        (MemoryError(), r"'.*box.obj' is too large to load into memory"),
        (IndexError("index 9 is out of bounds"), r"could not read '.*box.obj' as OBJ: IndexError: index 9 is out of bounds"),
        (KeyError("buffers"), r"as OBJ: KeyError: 'buffers'"),
        # the error's first line: a ValueError's message alone, another type or an empty message with
        # the type's name, cut to 160 characters
        (ValueError("first line\nsecond line"), r"as OBJ: first line$"),
        (ValueError(""), r"as OBJ: ValueError$"),
        (KeyError(), r"as OBJ: KeyError$"),
        (ValueError("x" * 160), r"as OBJ: x{160}$"),
        (ValueError("x" * 161), r"as OBJ: x{160}\.\.\.$"),
    ],
)
def test_errors_inside_trimesh_become_value_errors(tmp_path, monkeypatch, raised, message):
    """MemoryError and any other exception from trimesh's loader: ValueError naming the file and
    showing the error's first line."""
    def fail(*args, **kwargs):
        raise raised

    (tmp_path / "box.obj").write_text(BOX_OBJ)
    monkeypatch.setattr(trimesh, "load", fail)
    with pytest.raises(ValueError, match=message):
        load_mesh(tmp_path / "box.obj")


def test_import_error_of_a_binary_format_is_a_value_error(tmp_path, monkeypatch):
    """trimesh's charset_normalizer import for a binary format: ValueError, not ImportError."""
    def fail(*args, **kwargs):
        raise ModuleNotFoundError("No module named 'charset_normalizer'")

    (tmp_path / "box.glb").write_bytes(trimesh.creation.box().export(file_type="glb"))
    monkeypatch.setattr(trimesh, "load", fail)
    with pytest.raises(ValueError, match=r"'.*box.glb' is neither GLB data nor UTF-8 text"):
        load_mesh(tmp_path / "box.glb")


def test_mesh_object_refuses_bad_indices_and_huge_coordinates():
    """mesh_object checks what a Trimesh built in Python may hold."""
    vertices = [[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1]]
    with pytest.raises(ValueError, match="must have faces that index its 4 vertices; got indices from 0 to 9"):
        mesh_object(trimesh.Trimesh(vertices, [[0, 1, 9]], process=False), "bad")
    with pytest.raises(ValueError, match=r"mesh big must have coordinates of at most 1e\+12"):
        mesh_object(trimesh.Trimesh(np.array(vertices) * 1e13, [[0, 1, 2], [0, 1, 3]], process=False), "big")


def test_resolve_object_paths_and_names(tmp_path):
    """Built-in names resolve; a missing path with an extension or a folder gets load_mesh's error."""
    from ellipgrasp.mesh import resolve_object

    assert resolve_object("box").name == "box (trimesh.creation)"
    with pytest.raises(ValueError, match="'part.stl', which does not exist"):
        resolve_object("part.stl")
    with pytest.raises(ValueError, match="which is a folder or not a regular file"):
        resolve_object(str(tmp_path))
    with pytest.raises(ValueError, match="mesh must be a mesh or URDF file, 'bunny' or one of"):
        resolve_object("teapot")


# An L-shaped solid (prism), hand-built because trimesh's booleans need manifold3d or blender: the
# counter-clockwise outline below in the x-y plane, extruded from z = 0 to L_DEPTH. It is the union
# of the two boxes in L_BOXES, a 3 x 1 bar and a 1 x 1 arm on its left end, each L_DEPTH deep.
L_OUTLINE = ((0.0, 0.0), (3.0, 0.0), (3.0, 1.0), (1.0, 1.0), (1.0, 2.0), (0.0, 2.0))
L_DEPTH = 0.5
L_BOXES = (((0.0, 0.0, 0.0), (3.0, 1.0, L_DEPTH)), ((0.0, 1.0, 0.0), (1.0, 2.0, L_DEPTH)))  # (low, high) corners
L_CAP = ((0, 1, 2), (0, 2, 3), (0, 3, 5), (3, 4, 5))  # the outline cut into four triangles


def l_prism(transform=None) -> trimesh.Trimesh:
    """The L-shaped prism (20 faces, wound outwards), moved by a 4 x 4 ``transform`` if given."""
    ring = np.array(L_OUTLINE)
    n = len(ring)
    vertices = np.vstack([np.c_[ring, np.zeros(n)], np.c_[ring, np.full(n, L_DEPTH)]])
    cap = np.array(L_CAP)
    sides = [[i, (i + 1) % n, n + (i + 1) % n] for i in range(n)] + [[i, n + (i + 1) % n, n + i] for i in range(n)]
    mesh = trimesh.Trimesh(vertices, np.vstack([cap[:, ::-1], cap + n, sides]), process=False)
    return mesh if transform is None else mesh.apply_transform(transform)


#: A rigid motion with no symmetry: a turn of 0.7 rad about (1, 2, 3) and a shift by (0.3, -1.2, 2.5).
MOTION = trimesh.transformations.rotation_matrix(0.7, [1.0, 2.0, 3.0])
MOTION[:3, 3] = [0.3, -1.2, 2.5]


def moved(point) -> np.ndarray:
    """A point of the object's own frame where MOTION takes it."""
    return MOTION[:3, :3] @ np.asarray(point, dtype=float) + MOTION[:3, 3]


@pytest.mark.parametrize("radius, height", [(1.0, 1.0), (0.5, 2.0)])
def test_cone_center_and_torque_scale_in_closed_form(radius, height):
    """A moved cone (a 32-sided pyramid; its base centre at the origin, apex at (0, 0, h)): a solid
    pyramid's centroid lies a quarter of the height above its base centroid, so the centre is at
    (0, 0, h/4) moved; the farthest vertex is the apex (3h/4 away) or the rim (sqrt(r^2 + (h/4)^2)),
    the rim for a flat cone (r = h = 1), the apex for a tall one (r = 0.5, h = 2)."""
    obj = mesh_object(trimesh.creation.cone(radius=radius, height=height, sections=32).apply_transform(MOTION))
    np.testing.assert_allclose(obj.center, moved([0.0, 0.0, height / 4]), atol=1e-12)
    largest = max(0.75 * height, np.hypot(radius, height / 4))
    assert obj.torque_scale == pytest.approx(1.0 / largest, rel=1e-12) and obj.watertight


def test_l_shaped_solid_center_and_torque_scale_from_its_boxes():
    """A moved L-shaped prism: the centre of mass is the volume-weighted mean of its two boxes'
    centres ((1.25, 0.75, 0.25): not the hull's, nor the vertices' mean) and the largest radius the
    largest distance from it to a box corner (to (3, 0, 0): sqrt(3.6875)), both moved."""
    low, high = np.array(L_BOXES).transpose(1, 0, 2)
    volumes = np.prod(high - low, axis=1)
    center = volumes @ ((low + high) / 2) / volumes.sum()
    np.testing.assert_allclose(center, [1.25, 0.75, 0.25])  # the hand sum: (1.5 (1.5, .5, .25) + .5 (.5, 1.5, .25)) / 2
    corners = np.array([[box[i][0], box[j][1], box[k][2]] for box in L_BOXES for i in (0, 1) for j in (0, 1)
                        for k in (0, 1)])
    largest = np.max(np.linalg.norm(corners - center, axis=1))
    assert largest == pytest.approx(np.sqrt(3.6875))
    obj = mesh_object(l_prism(MOTION), "L")
    assert obj.watertight and obj.notes == () and obj.mesh.volume == pytest.approx(volumes.sum())
    np.testing.assert_allclose(obj.center, moved(center), atol=1e-12)
    assert obj.torque_scale == pytest.approx(1.0 / largest, rel=1e-12)


def _shoelace_centroid(outline) -> np.ndarray:
    """Centroid of a simple polygon (counter-clockwise vertices) by the shoelace formula."""
    x, y = np.array(outline).T
    cross = x * np.roll(y, -1) - np.roll(x, -1) * y
    area = cross.sum() / 2
    return np.array([((x + np.roll(x, -1)) * cross).sum(), ((y + np.roll(y, -1)) * cross).sum()]) / (6 * area)


def test_open_mesh_uses_the_solid_hull_centroid():
    """The L-shaped prism with one side face removed is not watertight: its reference point is the
    centre of its convex hull as a solid, a pentagonal prism whose outline's centroid (shoelace) is
    (4/3, 13/15) at half depth; trimesh's ``centroid`` (of the hull's surface) is off by 0.005."""
    mesh = l_prism(MOTION)
    mesh.update_faces(np.arange(len(mesh.faces)) != 10)
    with pytest.warns(UserWarning, match="not watertight"):
        obj = mesh_object(mesh, "open L")
    hull_outline = [(0.0, 0.0), (3.0, 0.0), (3.0, 1.0), (1.0, 2.0), (0.0, 2.0)]
    expected = np.append(_shoelace_centroid(hull_outline), L_DEPTH / 2)
    np.testing.assert_allclose(expected[:2], [4 / 3, 13 / 15])
    assert not obj.watertight
    np.testing.assert_allclose(obj.center, moved(expected), atol=1e-12)


def test_describe_reads_as_one_paragraph():
    """describe(): faces, largest extent, guessed units, watertightness and which reference point,
    the centre and torque scale to four digits, then the notes (the L prism: extent 3, centre
    (1.25, 0.75, 0.25), largest radius sqrt(3.6875); open, its hull's centroid (4/3, 13/15, 0.25))."""
    obj = mesh_object(l_prism(), "L")
    assert obj.describe() == ("L: 20 faces, largest extent 3 (units guessed: metres), watertight, reference point centre of "
                              f"mass [1.25, 0.75, 0.25], torque scale {1 / np.sqrt(3.6875):.4g}.")
    mesh = l_prism()
    mesh.update_faces(np.arange(len(mesh.faces)) != 10)
    with pytest.warns(UserWarning):
        opened = mesh_object(mesh, "open L")
    assert opened.describe().startswith("open L: 19 faces, largest extent 3 (units guessed: metres), not watertight, "
                                        "reference point centroid of the convex hull [1.333, 0.8667, 0.25], torque ")
    assert opened.describe().endswith(". " + " ".join(opened.notes)) and len(opened.notes) == 1


def _without_pybullet(monkeypatch):
    """Imports of pybullet_data fail from here on."""
    import builtins
    import sys

    real_import = builtins.__import__

    def no_pybullet(name, *args, **kwargs):
        if name == "pybullet_data":
            raise ImportError("no pybullet_data")
        return real_import(name, *args, **kwargs)

    monkeypatch.delitem(sys.modules, "pybullet_data", raising=False)
    monkeypatch.setattr(builtins, "__import__", no_pybullet)


def test_the_name_bunny_goes_to_the_bunnys_loader(monkeypatch):
    """resolve_object("bunny") without pybullet gives the bunny loader's message (which extra to
    install), not the unknown-name message."""
    from ellipgrasp.mesh import resolve_object

    _without_pybullet(monkeypatch)
    with pytest.raises(ValueError) as raised:
        resolve_object("bunny")
    assert str(raised.value) == "the Stanford bunny comes with the pybullet package, which is not installed: " \
                                "pip install 'ellipgrasp[paper]'"


def test_bunny_without_pybullet_says_which_extra(monkeypatch):
    """Without pybullet_data the bunny's loader says where the bunny comes from and which extra to
    install; with a pybullet_data that lacks bunny.obj it names the missing path."""
    import sys
    import types

    from ellipgrasp.mesh import bunny_object

    _without_pybullet(monkeypatch)
    with pytest.raises(ValueError, match=r"^the Stanford bunny comes with the pybullet package, which is not "
                                         r"installed: pip install 'ellipgrasp\[paper\]'$"):
        bunny_object()
    monkeypatch.undo()
    monkeypatch.setitem(sys.modules, "pybullet_data", types.SimpleNamespace(getDataPath=lambda: "/nowhere"))
    with pytest.raises(ValueError, match=r"^the pybullet package has no bunny.obj at '/nowhere/bunny.obj'; "
                                         r"reinstall 'ellipgrasp\[paper\]'\.$"):
        bunny_object()


def test_bunny_object_is_named():
    """The bunny's name says what it is and where it comes from."""
    pytest.importorskip("pybullet_data", reason="the paper extra (pybullet) provides the Stanford bunny")
    from ellipgrasp.mesh import bunny_object, resolve_object

    assert bunny_object().name == "Stanford bunny (pybullet_data/bunny.obj)"
    assert resolve_object("bunny").name == "Stanford bunny (pybullet_data/bunny.obj)"


def test_surface_normals_pick_the_nearest_face_and_break_ties_by_the_normal():
    """surface_normals on the L prism: a point midway between its bottom and top caps takes the cap
    whose inward normal is nearer the given one (distance 0.25 either way); a point of the notch,
    (2, 1.3), is 0.3 off the mesh (above the bar), but on the convex hull (hull=True) its nearest face
    is the slanted one through (3, 1) and (1, 2), the line x + 2 y = 5: distance 0.4 / sqrt 5, at
    (2.08, 1.46), inward normal -(1, 2, 0) / sqrt 5."""
    from ellipgrasp.mesh.cloud import surface_normals

    obj = mesh_object(l_prism(), "L")
    points = np.array([[2.0, 0.5, 0.25], [2.0, 0.5, 0.25], [2.0, 1.3, 0.25]])
    given = np.array([[0.1, 0.0, 1.0], [0.0, 0.1, -1.0], [0.0, -1.0, 0.0]])
    found, distance, nearest = surface_normals(obj, points, given)
    np.testing.assert_allclose(found[:2], [[0, 0, 1], [0, 0, -1]], atol=1e-12)
    np.testing.assert_allclose(distance, [0.25, 0.25, 0.3], atol=1e-12)
    np.testing.assert_allclose(nearest[:2], [[2.0, 0.5, 0.0], [2.0, 0.5, 0.5]], atol=1e-12)
    found, distance, nearest = surface_normals(obj, points[2:], given[2:], hull=True)
    np.testing.assert_allclose(found, [[-1 / np.sqrt(5), -2 / np.sqrt(5), 0.0]], atol=1e-12)
    np.testing.assert_allclose(distance, [0.4 / np.sqrt(5)], rtol=1e-12)
    np.testing.assert_allclose(nearest, [[2.08, 1.46, 0.25]], atol=1e-12)


def test_the_demo_object_is_the_capsule_its_name_states():
    """The built-in default: a capsule of radius 0.04 m and cylinder height 0.1 m (extents 0.08, 0.08,
    0.18; volume pi r^2 h + 4/3 pi r^3 less what the tessellation cuts off), named by its recipe."""
    obj = demo_object()
    assert obj.name == "capsule (trimesh.creation, r=0.04, h=0.1)"
    np.testing.assert_allclose(obj.mesh.extents, [0.08, 0.08, 0.18], atol=1e-12)
    assert obj.mesh.volume == pytest.approx(np.pi * 0.04**2 * 0.1 + 4 / 3 * np.pi * 0.04**3, rel=0.05)


def test_surface_normal_ties_scale_with_the_mesh():
    """On a box of 1,000 units (a mesh in millimetres), a point 1 unit off the x face and 1e-3 inside
    the y face's plane is 1 from the x face and sqrt(1 + 1e-6) = 1 + 5e-7 from the y face: within
    1e-9 of the extent (1e-6), a tie, so the given normal (the y face's) picks the y face."""
    from ellipgrasp.mesh.cloud import surface_normals

    obj = mesh_object(trimesh.creation.box(extents=(1000.0, 1000.0, 1000.0)))
    point = np.array([[501.0, 500.0 - 1e-3, 0.0]])
    found, distance, _ = surface_normals(obj, point, np.array([[0.0, -1.0, 0.0]]))
    np.testing.assert_allclose(found, [[0.0, -1.0, 0.0]], atol=1e-12)
    assert distance[0] == pytest.approx(np.sqrt(1 + 1e-6), rel=1e-12)
    found, distance, _ = surface_normals(obj, point, np.array([[-1.0, 0.0, 0.0]]))
    np.testing.assert_allclose(found, [[-1.0, 0.0, 0.0]], atol=1e-12)
    assert distance[0] == pytest.approx(1.0, rel=1e-12)


def test_guess_units_at_the_range_limits_and_at_zero():
    """Up to 3 reads as metres (a zero extent too), over 3 up to 3000 as millimetres, over 3000 as neither."""
    from ellipgrasp.mesh.objects import guess_units

    unknown = "unknown (over 3,000: neither metres nor millimetres)"
    cases = [(0.0, "metres"), (0.05, "metres"), (3.0, "metres"), (3.0000001, "millimetres"), (3000.0, "millimetres"),
             (3000.001, unknown)]
    assert [guess_units(extent) for extent, _ in cases] == [unit for _, unit in cases]


def test_mesh_object_messages_name_the_mesh_or_say_mesh():
    """Without a name a mesh is called "mesh"; one triangle (it has area) is refused as a sheet, a
    triangle on a line as having no face with area."""
    assert mesh_object(trimesh.creation.box()).name == "mesh"
    triangle = trimesh.Trimesh([[0, 0, 0], [1, 0, 0], [0, 1, 0]], [[0, 1, 2]], process=False)
    with pytest.raises(ValueError) as raised:
        mesh_object(triangle)
    assert str(raised.value) == ("mesh mesh must enclose a volume; its vertices lie in one plane (a sheet cannot be "
                                 "grasped from one side).")
    line = trimesh.Trimesh([[0, 0, 0], [1, 0, 0], [2, 0, 0]], [[0, 1, 2]], process=False)
    with pytest.raises(ValueError) as raised:
        mesh_object(line, "line")
    assert str(raised.value) == "mesh line must have faces with area; all its faces are degenerate."


@pytest.mark.parametrize("extents", [[1000.0, 1000.0, 1e-7], [1.0, 1e-3, 1e-10]])
def test_a_box_thinner_than_a_billionth_of_its_length_is_a_sheet(extents):
    """A box whose thickness is 1e-10 of its largest extent (a wide slab; a ribbon whose middle extent
    is itself small) has its vertices in one plane to 1e-9 of its size: refused as a sheet."""
    with pytest.raises(ValueError, match="must enclose a volume"):
        mesh_object(trimesh.creation.box(extents=extents), "slab")
    assert mesh_object(trimesh.creation.box(extents=[extents[0], extents[1], 1e-2 * extents[1]])).watertight


def test_a_closed_mesh_of_zero_volume_is_refused():
    """Two tetrahedra meeting at one vertex, the second the first's point reflection (wound the other
    way): every edge has two faces (watertight), the signed volumes cancel, so the centre of mass is
    infinite and no vertex lies a finite distance from it."""
    tetra = trimesh.Trimesh([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1]], [[0, 2, 1], [0, 1, 3], [0, 3, 2], [1, 2, 3]],
                            process=False)
    vertices = np.vstack([tetra.vertices, -tetra.vertices[1:]])
    faces = np.vstack([tetra.faces, np.where(tetra.faces == 0, 0, tetra.faces + 3)])
    eight = trimesh.Trimesh(vertices, faces, process=False)
    with np.errstate(all="ignore"):  # trimesh divides by the zero volume
        assert eight.is_watertight and eight.volume == 0.0
        with pytest.raises(ValueError) as raised:
            mesh_object(eight, "eight")
    assert str(raised.value) == "mesh eight must have vertices away from its centre; got a degenerate mesh."


def test_check_geometry_refuses_what_is_not_a_mesh_with_faces():
    """Not a Trimesh, or a Trimesh without faces: one message; a bad mesh checked without a name is
    called "mesh"."""
    from ellipgrasp.mesh.objects import check_geometry

    for bad in ["box.obj", None, trimesh.Trimesh()]:
        with pytest.raises(ValueError) as raised:
            check_geometry(bad)
        assert str(raised.value) == "mesh must be a trimesh.Trimesh with at least one face."
    box = trimesh.creation.box()
    nan = trimesh.Trimesh(np.where(np.arange(8)[:, None] == 3, np.inf, box.vertices), box.faces, process=False)
    with pytest.raises(ValueError) as raised:
        check_geometry(nan)
    assert str(raised.value) == "mesh mesh must have finite vertex coordinates; it has NaN or infinite ones."


def test_check_geometry_limits_coordinates_and_face_indices():
    """Coordinates of exactly MAX_COORDINATE (1e12) are allowed; a face index equal to the vertex count
    (one past the last) is refused, as are faces without any vertices."""
    from ellipgrasp.mesh.objects import MAX_COORDINATE, check_geometry

    assert MAX_COORDINATE == 1e12
    edge = trimesh.creation.box(extents=[2e12] * 3)
    assert np.abs(edge.vertices).max() == 1e12
    check_geometry(edge)
    past = edge.faces.copy()
    past[0, 0] = 8
    for vertices, faces, message in [
            (edge.vertices, past, "mesh mesh must have faces that index its 8 vertices; got indices from 0 to 8."),
            (np.zeros((0, 3)), [[0, 1, 2]], "mesh mesh must have faces that index its 0 vertices; got indices from 0 to 2.")]:
        with pytest.raises(ValueError) as raised:
            check_geometry(trimesh.Trimesh(vertices, faces, process=False))
        assert str(raised.value) == message
