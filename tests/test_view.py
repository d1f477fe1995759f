"""Pictures of a grasp: the geometry (closed forms), the PNG, and the interactive page in a real
headless browser (Debian's chromium; `make test` installs it when it can)."""

import json
import os
import re
import shutil
import subprocess

import numpy as np
import pytest

from ellipgrasp import Grasp
from ellipgrasp.cli import main
from ellipgrasp.mesh import resolve_object
from ellipgrasp.viz.scene import cone_surface, ellipsoid_surface, grasp_scene


def test_cone_surface_has_the_friction_angle_and_length():
    axis = np.array([0.0, 0.6, 0.8])
    vertices, faces = cone_surface(np.array([1.0, 2.0, 3.0]), axis, np.arctan(0.5), 2.0, sections=16)
    ring = vertices[1:17] - [1.0, 2.0, 3.0]
    assert np.linalg.norm(ring, axis=1) == pytest.approx(np.full(16, 2.0))
    angle = np.arccos(ring @ axis / np.linalg.norm(ring, axis=1))
    assert angle == pytest.approx(np.full(16, np.arctan(0.5)))
    assert faces.max() == len(vertices) - 1 and len(faces) == 32


def test_ellipsoid_surface_lies_on_the_quadric():
    rng = np.random.default_rng(0)
    L = rng.normal(size=(3, 3))
    shape = L @ L.T + 0.1 * np.eye(3)
    center = np.array([0.5, -1.0, 2.0])
    vertices, faces = ellipsoid_surface(center, shape)
    d = vertices - center
    assert np.einsum("ni,ij,nj->n", d, np.linalg.inv(shape), d) == pytest.approx(np.ones(len(d)))
    assert faces.min() == 0 and faces.max() == len(vertices) - 1


def _box_grasp(obj):
    p = np.array([[0.03, 0.0, 0.0], [-0.03, 0.0, 0.0], [0.0, 0.02, 0.01], [0.0, -0.02, -0.01]])
    n = -np.sign(p) * (np.abs(p) == np.abs(p).max(axis=1, keepdims=True))
    return Grasp(p, n, 0.6, 5.0, torque_scale=obj.torque_scale, center=obj.center)


def test_grasp_scene_puts_cones_at_the_contacts_and_the_origin_inside_the_projections():
    obj = resolve_object("box")  # 0.06 x 0.04 x 0.1
    g = _box_grasp(obj)
    scene = grasp_scene(obj, g, sides=4)
    assert scene.force_closure
    for i, (vertices, _) in enumerate(scene.cones):
        np.testing.assert_allclose(vertices[0], g.points[i])  # apex at the contact
        assert np.all((vertices[1:] - g.points[i]) @ g.normals[i] < 0)  # opening outside
    for space in (scene.force_space, scene.torque_space):
        for key in ("polyhedral", "ellipsoid"):
            vertices, faces = space[key]
            # origin inside the closed hull: every face's plane has it on the inner side
            centroid = vertices.mean(axis=0)
            tri = vertices[faces]
            normal = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
            normal *= np.sign(np.sum(normal * (tri[:, 0] - centroid), axis=1))[:, None]
            assert np.all(np.sum(normal * (0.0 - tri[:, 0]), axis=1) < 0)


def _chromium():
    return shutil.which("chromium") or shutil.which("chromium-browser")


@pytest.mark.skipif(_chromium() is None, reason="no chromium on this machine: `make test` installs Debian's "
                    "chromium package when it runs as root with apt-get; elsewhere install it to run this test")
@pytest.mark.slow
def test_page_renders_in_headless_chromium(tmp_path):
    pytest.importorskip("plotly")
    obj = resolve_object("box")
    grasp_file = tmp_path / "grasp.json"
    g = _box_grasp(obj)
    grasp_file.write_text(json.dumps({"points": g.points.tolist(), "normals": g.normals.tolist(), "friction": 0.6,
                                      "max_force": 5.0, "torque_scale": obj.torque_scale,
                                      "center": obj.center.tolist()}))
    page, picture = tmp_path / "view.html", tmp_path / "view.png"
    assert main(["show", "box", "--grasp", str(grasp_file), "--out", str(page), "--png", str(picture)]) == 0
    html = page.read_text()
    assert "<script" in html and not re.search(r"<script[^>]*\bsrc=", html)  # self-contained: plotly.js inlined
    flags = ["--headless", "--no-sandbox", "--disable-gpu", "--enable-unsafe-swiftshader", "--enable-logging=stderr",
             "--v=0", "--virtual-time-budget=10000", "--window-size=1500,650"]
    shot = tmp_path / "screenshot.png"
    dom = subprocess.run([_chromium(), *flags, "--dump-dom", page.as_uri()], capture_output=True, text=True, timeout=120)
    subprocess.run([_chromium(), *flags, f"--screenshot={shot}", page.as_uri()], capture_output=True, timeout=120)
    console = [line for line in dom.stderr.splitlines() if "CONSOLE" in line]
    errors = [line for line in console if "Uncaught" in line or "Error" in line or "WebGL is not supported" in line]
    assert not errors, errors
    assert dom.stdout.count("gl-container") >= 3 and dom.stdout.count("<canvas") >= 3  # three 3-D scenes drawn
    assert "force closure" in dom.stdout
    from matplotlib.image import imread

    for png in (shot, picture):
        image = imread(png)[..., :3]
        assert image.shape[0] > 300 and image.std() > 0.05  # not blank
    keep = os.environ.get("ELLIPGRASP_SCREENSHOT_DIR")
    if keep:  # CI can keep the screenshot
        shutil.copy(shot, os.path.join(keep, "viewer-screenshot.png"))
