"""URDF files: where their mesh file names point (relative, absolute, file://, package://), which
meshes an object's link uses, and the whole messages for files that cannot be objects."""

import os
import re

import pytest
import trimesh

from ellipgrasp.mesh import load_urdf, urdf
from ellipgrasp.mesh.urdf import mesh_file_path, referenced_meshes

BOX = "<box size='1 1 1'/>"


def _write(path, links):
    """A URDF at ``path`` whose links hold ``links`` (a list of the inner XML of each link)."""
    os.makedirs(os.path.dirname(path), exist_ok=True)
    body = "".join(f"<link name='l{k}'>{inner}</link>" for k, inner in enumerate(links))
    with open(path, "w") as file:
        file.write(f"<robot>{body}</robot>")
    return str(path)


def test_mesh_file_names_relative_absolute_and_file_urls(tmp_path):
    path = str(tmp_path / "objects" / "o.urdf")
    folder = str(tmp_path / "objects")
    assert mesh_file_path("m.obj", path) == os.path.join(folder, "m.obj")
    assert mesh_file_path("sub/m.obj", path) == os.path.join(folder, "sub/m.obj")
    assert mesh_file_path("/abs/m.obj", path) == "/abs/m.obj"
    assert mesh_file_path("file:///abs/m.obj", path) == "/abs/m.obj"
    assert mesh_file_path("file://rel/m.obj", path) == "rel/m.obj"
    assert mesh_file_path("FILE://abs/m.obj", path) == os.path.join(folder, "FILE://abs/m.obj")  # the scheme is lower case


def test_package_paths_use_the_nearest_folder_of_that_name(tmp_path):
    """package://NAME/rest: the nearest folder above the URDF that is called NAME (rest under it, even
    where that folder lacks it and a farther one has it), else the nearest with a child called NAME."""
    inside = str(tmp_path / "a" / "pkg" / "urdf" / "o.urdf")
    os.makedirs(tmp_path / "pkg" / "sub")  # a farther pkg that holds sub/: not the nearest
    assert mesh_file_path("package://pkg/sub/m.obj", inside) == os.path.join(tmp_path, "a", "pkg", "sub/m.obj")
    beside = str(tmp_path / "robots" / "urdf" / "o.urdf")
    os.makedirs(tmp_path / "robots" / "pkg")
    assert mesh_file_path("package://pkg/meshes/m.obj", beside) == os.path.join(tmp_path, "robots", "pkg", "meshes/m.obj")
    assert mesh_file_path("package://pkg", beside) == os.path.join(tmp_path, "robots", "pkg", "")
    lost = str(tmp_path / "robots" / "urdf" / "lost.urdf")
    message = (f"urdf {lost!r}: mesh 'package://nowhere/m.obj' names package 'nowhere', and no folder of that name "
               "lies above the URDF.")
    with pytest.raises(ValueError, match=f"^{re.escape(message)}$"):
        mesh_file_path("package://nowhere/m.obj", lost)


def test_referenced_meshes_are_the_object_links_mesh_files_that_resolve(tmp_path):
    """Absolute paths, in the link's order; primitives and a package that cannot be found are left
    out (a later mesh is still listed); an unreadable URDF has none."""
    path = _write(tmp_path / "o" / "o.urdf", [
        f"<collision><geometry>{BOX}</geometry></collision>"
        "<collision><geometry><mesh filename='package://nowhere/x.obj'/></geometry></collision>"
        "<collision><geometry><mesh filename='parts/a.obj'/></geometry></collision>"
        "<collision><geometry><mesh filename=''/></geometry></collision>"
        "<collision><geometry><mesh filename='file:///abs/b.obj'/></geometry></collision>"])
    assert referenced_meshes(path) == [str(tmp_path / "o" / "parts" / "a.obj"), "/abs/b.obj"]
    visual = _write(tmp_path / "v" / "v.urdf", ["<visual><geometry><mesh filename='m.obj'/></geometry></visual>"])
    assert referenced_meshes(visual) == [str(tmp_path / "v" / "m.obj")]
    assert referenced_meshes(str(tmp_path / "missing.urdf")) == []
    assert referenced_meshes(_write(tmp_path / "two.urdf", [f"<visual><geometry>{BOX}</geometry></visual>"] * 2)) == []


def test_files_that_are_not_objects_get_whole_messages(tmp_path, monkeypatch):
    missing = str(tmp_path / "missing.urdf")
    for path in (missing, str(tmp_path)):
        message = f"urdf must be a readable URDF file; got {path!r}, which does not exist or is not a file."
        with pytest.raises(ValueError, match=f"^{re.escape(message)}$"):
            load_urdf(path)
    two = _write(tmp_path / "two.urdf", [f"<visual><geometry>{BOX}</geometry></visual>"] * 2)
    message = (f"urdf {two!r} has geometry in 2 links; an object to grasp is one rigid link (articulated robots are "
               "not objects).")
    with pytest.raises(ValueError, match=f"^{re.escape(message)}$"):
        load_urdf(two)
    one = _write(tmp_path / "one.urdf", [f"<visual><geometry>{BOX}</geometry></visual>"])
    size = os.path.getsize(one)
    monkeypatch.setattr(urdf, "MAX_URDF_BYTES", size)  # a file of exactly the cap is read
    assert load_urdf(one).mesh.volume == pytest.approx(1.0, rel=1e-12)
    monkeypatch.setattr(urdf, "MAX_URDF_BYTES", size - 1)
    message = f"urdf {one!r} has over {size - 1:,} bytes (MAX_URDF_BYTES); object URDFs are small."
    with pytest.raises(ValueError, match=f"^{re.escape(message)}$"):
        load_urdf(one)


def test_a_package_mesh_loads_from_a_folder_beside_the_urdfs(tmp_path):
    (tmp_path / "robots" / "pkg" / "meshes").mkdir(parents=True)
    trimesh.creation.box(extents=(1.0, 2.0, 3.0)).export(tmp_path / "robots" / "pkg" / "meshes" / "m.obj")
    path = _write(tmp_path / "robots" / "urdf" / "o.urdf",
                  ["<visual><geometry><mesh filename='package://pkg/meshes/m.obj'/></geometry></visual>"])
    assert load_urdf(path).mesh.volume == pytest.approx(6.0, rel=1e-12)
