"""Reading mesh files: the checks made before trimesh loads a file, glTF, Latin-1 text, memory.

Each file is written by hand (or by trimesh's exporters) so that the expected answer is known: the
faces a header counts, a box's 12 faces and its torque scale 1 / |(0.5, 1, 1.5)|.
"""

import numpy as np
import pytest
import trimesh

import ellipgrasp.mesh.loading as loading
from ellipgrasp.mesh import load_mesh

BOX_FACES = ((1, 3, 4), (1, 4, 2), (5, 6, 8), (5, 8, 7), (1, 2, 6), (1, 6, 5),
             (3, 7, 8), (3, 8, 4), (1, 5, 7), (1, 7, 3), (2, 4, 8), (2, 8, 6))


def obj_box(shift: float = 0.0, first: int = 1) -> str:
    """OBJ lines of a unit cube moved by ``shift`` along x, its vertices numbered from ``first``."""
    vertices = "".join(f"v {x + shift:g} {y} {z}\n" for x in (0, 1) for y in (0, 1) for z in (0, 1))
    return vertices + "".join("f " + " ".join(str(i + first - 1) for i in face) + "\n" for face in BOX_FACES)


def ply_header(faces: int) -> bytes:
    """An ASCII PLY header for 3 vertices and ``faces`` triangles, with no data after it."""
    return (b"ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\n"
            b"element face %d\nproperty list uchar int vertex_indices\nend_header\n" % faces)


def test_a_ply_header_over_the_face_limit_is_refused_before_loading(tmp_path, monkeypatch):
    """A PLY whose header counts 6 faces, with no data: refused for its count (limit 5), not left to
    trimesh, which reads no faces from it (as it does with the limit at 6)."""
    path = tmp_path / "head.ply"
    path.write_bytes(ply_header(6))
    monkeypatch.setattr(loading, "MAX_MESH_FACES", 5)
    with pytest.raises(ValueError, match=r"^mesh '.*head\.ply' has 6 faces; at most 5 are read \(MAX_MESH_FACES\)\.$"):
        load_mesh(path)
    monkeypatch.setattr(loading, "MAX_MESH_FACES", 6)
    with pytest.raises(ValueError, match=r"'.*head\.ply' holds none"):
        load_mesh(path)


@pytest.mark.parametrize("file_type", ["stl", "ply", "obj"])
def test_a_mesh_with_exactly_the_face_limit_loads(tmp_path, monkeypatch, file_type):
    """MAX_MESH_FACES is the most faces read: a box (12 faces) loads with the limit at 12, in a
    binary STL and a PLY (counted from the header) and an OBJ (counted after loading)."""
    path = tmp_path / f"box.{file_type}"
    data = trimesh.creation.box(extents=[1.0, 2.0, 3.0]).export(file_type=file_type)
    path.write_bytes(data.encode() if isinstance(data, str) else data)
    monkeypatch.setattr(loading, "MAX_MESH_FACES", 12)
    assert len(load_mesh(path).mesh.faces) == 12
    monkeypatch.setattr(loading, "MAX_MESH_FACES", 11)
    with pytest.raises(ValueError, match=rf"^mesh '.*box\.{file_type}' has 12 faces; at most 11 are read"):
        load_mesh(path)


def test_a_gltf_with_embedded_buffers_loads(tmp_path):
    """A box written as one glTF file (its buffers inside as data URIs) loads: 12 faces, and the
    torque scale of a 1 x 2 x 3 box, 1 / |(0.5, 1, 1.5)|."""
    from trimesh.exchange.gltf import export_gltf

    files = export_gltf(trimesh.Scene(trimesh.creation.box(extents=[1.0, 2.0, 3.0])), embed_buffers=True)
    assert list(files) == ["model.gltf"]
    path = tmp_path / "box.gltf"
    path.write_bytes(files["model.gltf"])
    obj = load_mesh(path)
    assert len(obj.mesh.faces) == 12
    assert obj.torque_scale == pytest.approx(1.0 / np.linalg.norm([0.5, 1.0, 1.5]))


@pytest.mark.parametrize("content, message", [
    (b"hello", r"'.*doc\.gltf' is not glTF \(JSON text\): Expecting value: line 1 column 1 \(char 0\)$"),
    (b"[1, 2]", r"'.*doc\.gltf' is not glTF \(a JSON object\)\.$"),
])
def test_a_gltf_that_is_not_a_json_object_is_refused(tmp_path, content, message):
    """Text that is not JSON says what json found; JSON that is not an object says so."""
    path = tmp_path / "doc.gltf"
    path.write_bytes(content)
    with pytest.raises(ValueError, match=message):
        load_mesh(path)


def test_latin1_text_with_two_materials_loads_as_one_mesh(tmp_path):
    """A Latin-1 OBJ (read through the Latin-1 fallback) with two cubes in two materials: trimesh
    would give a scene of two; one mesh of 24 faces comes back, spanning x from 0 to 4."""
    text = "# caf\xe9\nusemtl red\n" + obj_box() + "usemtl blue\n" + obj_box(3.0, 9)
    path = tmp_path / "two.obj"
    path.write_bytes(text.encode("latin-1"))
    obj = load_mesh(path)
    assert len(obj.mesh.faces) == 24
    np.testing.assert_allclose(obj.mesh.bounds, [[0.0, 0.0, 0.0], [4.0, 1.0, 1.0]])


def test_latin1_text_with_a_nan_vertex_is_refused(tmp_path):
    """The Latin-1 fallback reads without processing too, so a NaN vertex is seen (processing
    would drop it silently)."""
    path = tmp_path / "nan.obj"
    path.write_bytes(("# caf\xe9\n" + obj_box().replace("v 1 1 1", "v nan 1 1")).encode("latin-1"))
    with pytest.raises(ValueError, match=r"must have finite vertex coordinates"):
        load_mesh(path)


def test_a_file_of_exactly_the_size_limit_loads_and_its_object_is_named_by_the_file(tmp_path, monkeypatch):
    """MAX_MESH_BYTES is the largest size read: a file of exactly that many bytes loads, one more
    byte is refused. The object is named after the file."""
    path = tmp_path / "box.stl"
    path.write_bytes(trimesh.creation.box().export(file_type="stl"))
    monkeypatch.setattr(loading, "MAX_MESH_BYTES", path.stat().st_size)
    assert load_mesh(path).name == "box.stl"
    monkeypatch.setattr(loading, "MAX_MESH_BYTES", path.stat().st_size - 1)
    with pytest.raises(ValueError, match=r"at most 683 are read \(MAX_MESH_BYTES\)"):
        load_mesh(path)


def test_an_ascii_stl_may_start_with_blank_lines(tmp_path):
    """'solid' is looked for after leading whitespace, which ASCII STL writers sometimes leave."""
    path = tmp_path / "blank.stl"
    path.write_text("\n  " + trimesh.creation.box().export(file_type="stl_ascii"))
    assert len(load_mesh(path).mesh.faces) == 12


def test_an_84_byte_stl_is_a_binary_header(tmp_path):
    """84 bytes are a whole binary STL header: counting 0 triangles it is a binary STL with no faces;
    counting 5 it is cut short, and the message gives the count."""
    path = tmp_path / "head.stl"
    path.write_bytes(bytes(80) + (0).to_bytes(4, "little"))
    with pytest.raises(ValueError, match=r"'.*head\.stl' holds none"):
        load_mesh(path)
    path.write_bytes(bytes(80) + (5).to_bytes(4, "little"))
    with pytest.raises(ValueError, match=r"it has 84 bytes, its header counts 5\) nor an ASCII STL"):
        load_mesh(path)


def test_vertex_errors_name_the_file(tmp_path):
    """The geometry checks of a file's mesh name the file (its path as given)."""
    path = tmp_path / "nan.obj"
    path.write_text(obj_box().replace("v 1 1 1", "v nan 1 1"))
    with pytest.raises(ValueError, match=r"^mesh '.*nan\.obj' must have finite vertex coordinates"):
        load_mesh(path)


@pytest.mark.parametrize("where", ["process", "mesh_object"])
def test_running_out_of_memory_after_loading_is_a_value_error(tmp_path, monkeypatch, where):
    """A MemoryError while the loaded mesh is processed (duplicate vertices merged) or checked:
    ValueError naming the file."""
    def fail(*args, **kwargs):
        raise MemoryError

    if where == "process":  # on the loaded mesh only (trimesh's loaders process meshes of their own)
        read = loading._read_mesh

        def read_then_fail(path, kind):
            loaded = read(path, kind)
            loaded.process = fail
            return loaded

        monkeypatch.setattr(loading, "_read_mesh", read_then_fail)
    else:
        monkeypatch.setattr(loading, "mesh_object", fail)
    path = tmp_path / "box.obj"
    path.write_text(obj_box())
    with pytest.raises(ValueError, match=r"^mesh '.*box\.obj' is too large to check in memory\.$"):
        load_mesh(path)
