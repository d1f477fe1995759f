r"""Objects described by URDF files (pybullet's ``random_urdfs``, ROS object models): the link's
collision geometry (its visual geometry when it has none), placed by each element's ``<origin>``
and ``scale``, read into one checked :class:`MeshObject`.

An object is one link: a URDF whose geometry spans several links is an articulated robot, which
has no single rigid pose to grasp, and is refused. Meshes are read by :func:`read_mesh_file` (the
same checks as :func:`load_mesh`); ``box``, ``sphere`` and ``cylinder`` elements are built with
trimesh. Mesh file names are relative to the URDF's folder, absolute, ``file://`` paths, or
``package://NAME/...`` paths found in the nearest folder called NAME above the URDF.
"""

from __future__ import annotations

import os
import xml.etree.ElementTree as ElementTree

import numpy as np
import trimesh

from ellipgrasp.mesh.loading import read_mesh_file
from ellipgrasp.mesh.objects import MeshObject, mesh_object

#: Largest URDF file read (bytes): object descriptions are a few kilobytes.
MAX_URDF_BYTES = 1 << 24


def _root(path: str) -> ElementTree.Element:
    """The parsed ``<robot>`` element of a URDF file; ValueError naming the path otherwise."""
    if not os.path.isfile(path):
        raise ValueError(f"urdf must be a readable URDF file; got {path!r}, which does not exist or is not a file.")
    if os.path.getsize(path) > MAX_URDF_BYTES:
        raise ValueError(f"urdf {path!r} has over {MAX_URDF_BYTES:,} bytes (MAX_URDF_BYTES); object URDFs are small.")
    try:
        root = ElementTree.parse(path).getroot()
    except ElementTree.ParseError as error:
        raise ValueError(f"urdf must be a readable URDF file; {path!r} is not well-formed XML: {error}.") from None
    if root.tag != "robot":
        raise ValueError(f"urdf must be a URDF file (a <robot> element); {path!r} holds <{root.tag}>.")
    return root


def _numbers(text: str | None, count: int, default: tuple[float, ...], where: str) -> np.ndarray:
    """``count`` finite numbers from a URDF attribute (``default`` when absent; an empty ``default``: the
    attribute is required); a scale may be one number."""
    expected = f"{count} finite number{'s' if count > 1 else ''}"
    if text is None:
        if not default:
            raise ValueError(f"{where} must be {expected}; the attribute is missing.")
        return np.asarray(default, dtype=float)
    try:
        values = np.asarray([float(word) for word in text.split()], dtype=float)
    except ValueError:
        values = np.empty(0)
    if count == 3 and values.shape == (1,):
        values = np.repeat(values, 3)
    if values.shape != (count,) or not np.all(np.isfinite(values)):
        raise ValueError(f"{where} must be {expected}; got {text!r}.")
    return values


def _origin(element: ElementTree.Element, where: str) -> np.ndarray:
    """The 4x4 pose of a ``<collision>`` or ``<visual>`` element: translation ``xyz``, then fixed-axis
    roll, pitch, yaw ``rpy`` (R = Rz(yaw) Ry(pitch) Rx(roll), as URDF defines it)."""
    origin = element.find("origin")
    xyz = _numbers(None if origin is None else origin.get("xyz"), 3, (0.0, 0.0, 0.0), f"{where} origin xyz")
    rpy = _numbers(None if origin is None else origin.get("rpy"), 3, (0.0, 0.0, 0.0), f"{where} origin rpy")
    pose = trimesh.transformations.euler_matrix(rpy[0], rpy[1], rpy[2], "sxyz")
    pose[:3, 3] = xyz
    return pose


def mesh_file_path(filename: str, urdf_path: str) -> str:
    """Where a URDF's mesh ``filename`` is: relative to the URDF's folder, absolute, ``file://``, or
    ``package://NAME/rest`` in the nearest folder called NAME above the URDF."""
    folder = os.path.dirname(os.path.abspath(urdf_path))
    if filename.startswith("file://"):
        return filename[len("file://"):]
    if filename.startswith("package://"):
        package, _, rest = filename[len("package://"):].partition("/")
        here = folder
        while True:
            if os.path.basename(here) == package:
                return os.path.join(here, rest)
            if os.path.isdir(os.path.join(here, package)):
                return os.path.join(here, package, rest)
            parent = os.path.dirname(here)
            if parent == here:
                raise ValueError(f"urdf {urdf_path!r}: mesh {filename!r} names package {package!r}, and no folder of "
                                 "that name lies above the URDF.")
            here = parent
    return os.path.join(folder, filename)


def _geometry_mesh(geometry: ElementTree.Element, path: str, where: str) -> trimesh.Trimesh:
    """The mesh of one ``<geometry>`` element (mesh file, box, sphere or cylinder), scaled."""
    shape = next(iter(geometry), None)
    if shape is None:
        raise ValueError(f"urdf {path!r}: {where} has an empty <geometry>.")
    if shape.tag == "mesh":
        filename = shape.get("filename")
        if not filename:
            raise ValueError(f"urdf {path!r}: {where} has a <mesh> without a filename.")
        mesh = read_mesh_file(mesh_file_path(filename, path)).copy()
        mesh.apply_scale(_numbers(shape.get("scale"), 3, (1.0, 1.0, 1.0), f"{where} mesh scale"))
        return mesh
    if shape.tag == "box":
        return trimesh.creation.box(extents=_numbers(shape.get("size"), 3, (), f"{where} box size"))
    if shape.tag == "sphere":
        return trimesh.creation.icosphere(3, radius=float(_numbers(shape.get("radius"), 1, (), f"{where} radius")[0]))
    if shape.tag == "cylinder":
        radius = float(_numbers(shape.get("radius"), 1, (), f"{where} radius")[0])
        length = float(_numbers(shape.get("length"), 1, (), f"{where} length")[0])
        return trimesh.creation.cylinder(radius=radius, height=length, sections=32)
    raise ValueError(f"urdf {path!r}: {where} has geometry <{shape.tag}>; expected mesh, box, sphere or cylinder.")


def urdf_geometry(path: str) -> list[tuple[ElementTree.Element, str]]:
    """The ``<geometry>`` elements of a URDF's object link, with a name for errors: its collision
    elements, or its visual ones when it has none; ValueError for none or several links with geometry."""
    root = _root(path)
    links = []
    for link in root.iter("link"):
        for kind in ("collision", "visual"):
            found = [(element, f"link {link.get('name')!r} {kind} {k + 1}") for k, element in enumerate(link.iter(kind))
                     if element.find("geometry") is not None]
            if found:
                links.append(found)
                break
    if not links:
        raise ValueError(f"urdf {path!r} has no link with collision or visual geometry.")
    if len(links) > 1:
        raise ValueError(f"urdf {path!r} has geometry in {len(links)} links; an object to grasp is one rigid link "
                         "(articulated robots are not objects).")
    return links[0]


def load_urdf(path: str | os.PathLike) -> MeshObject:
    """The object a URDF file describes (see the module's notes), as a checked :class:`MeshObject`
    named after the file; ValueError naming the file and the element for every failure."""
    path = os.fspath(path)
    parts = []
    for element, where in urdf_geometry(path):
        mesh = _geometry_mesh(element.find("geometry"), path, where)  # type: ignore[arg-type]
        mesh.apply_transform(_origin(element, where))
        parts.append(mesh)
    merged = parts[0] if len(parts) == 1 else trimesh.util.concatenate(parts)
    return mesh_object(merged, os.path.basename(path))  # type: ignore[arg-type]  # concatenate gives a Trimesh here


def referenced_meshes(path: str) -> list[str]:
    """Absolute paths of the mesh files a URDF's object link uses (empty when it cannot be read)."""
    try:
        elements = urdf_geometry(path)
    except ValueError:
        return []
    found = []
    for element, _ in elements:
        shape = element.find("geometry/mesh")
        if shape is not None and shape.get("filename"):
            try:
                found.append(os.path.abspath(mesh_file_path(shape.get("filename", ""), path)))
            except ValueError:
                continue
    return found
