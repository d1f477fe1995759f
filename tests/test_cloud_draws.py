"""How a planner's surface cloud with a reach is drawn: how many points, in how many draws.

The draws are checked with a stand-in sampler whose points are numbered in the order drawn and a
stand-in depth that puts every m-th point in the band, so the band's share is known exactly."""

import numpy as np
import pytest
import trimesh

from ellipgrasp.mesh import cloud as cloud_module
from ellipgrasp.mesh.builtin import resolve_object
from ellipgrasp.mesh.cloud import SurfaceCloud
from ellipgrasp.mesh.objects import mesh_object


class _NumberedSurface:
    """Points (i, 0, 0) numbered i = 0, 1, ... in the order drawn; depth 0 (in the band) for every
    point with i % every == first, 1 otherwise. ``calls`` lists each draw's size."""

    def __init__(self, every: int, first: int = 0):
        self.every, self.first, self.calls = every, first, []

    def contacts(self, obj, count, rng):
        start = sum(self.calls)
        self.calls.append(int(count))
        points = np.zeros((count, 3))
        points[:, 0] = np.arange(start, start + count)
        return points, np.tile([0.0, 0.0, 1.0], (count, 1))

    def depth(self, obj, points):
        return np.where(points[:, 0].astype(int) % self.every == self.first, 0.0, 1.0)


@pytest.fixture
def numbered(monkeypatch):
    def make(every, first=0):
        surface = _NumberedSurface(every, first)
        monkeypatch.setattr(cloud_module, "surface_contacts", surface.contacts)
        monkeypatch.setattr(cloud_module, "hull_depth", surface.depth)
        return surface
    return make


def test_a_band_of_half_the_surface_is_filled_in_two_draws(numbered):
    """The second draw is sized from the first one's share (1/2) with a 10 % margin, plus one: 100
    points ask for 1.1 x 50 / (1/2) + 1 = 111 more, and the cloud keeps the first 100 band points,
    0, 2, ..., 198."""
    surface = numbered(2)
    cloud = SurfaceCloud(resolve_object("box"), 100, np.random.default_rng(0), reach=0.0)
    assert surface.calls == [100, 111]
    np.testing.assert_array_equal(cloud.points[:, 0], np.arange(0, 200, 2))
    np.testing.assert_array_equal(cloud.depth, np.zeros(100))


def test_a_first_draw_without_band_points_counts_as_one(numbered):
    """10 points, none of them in a band of one point in 12 (11, 23, ...): the next draw assumes one
    band point in the first ten, 1.1 x 10 / (1/10) + 1 = 111 more, which hold ten band points."""
    surface = numbered(12, first=11)
    cloud = SurfaceCloud(resolve_object("box"), 10, np.random.default_rng(0), reach=0.0)
    assert surface.calls == [10, 111]
    np.testing.assert_array_equal(cloud.points[:, 0], 11 + 12 * np.arange(10))


def test_a_thin_band_stops_after_sixteen_times_the_size(numbered):
    """A band of one point in 20 holds less than a 16th of the surface: drawing stops once 16 x 100
    points are drawn (one more at most, the draw's rounding), and the cloud holds every band point
    among them (0, 20, ..., fewer than 100)."""
    surface = numbered(20)
    cloud = SurfaceCloud(resolve_object("box"), 100, np.random.default_rng(0), reach=0.0)
    drawn = sum(surface.calls)
    assert 1600 <= drawn <= 1601
    np.testing.assert_array_equal(cloud.points[:, 0], np.arange(0, drawn, 20))


@pytest.mark.parametrize("size", [1e-3, 1.0, 1e6])
def test_a_zero_reach_on_a_convex_object_keeps_every_point(size):
    """Every surface point of a convex solid lies on its hull, to rounding (up to 5e-10 deep for a
    box 3e6 across, turned so that its faces are not axis planes): with reach 0 the cloud is the one
    drawn without a reach, from the same seed."""
    mesh = trimesh.creation.box(extents=[size, 2 * size, 3 * size])
    mesh.apply_transform(trimesh.transformations.random_rotation_matrix(np.random.default_rng(1).random(3)))
    obj = mesh_object(mesh)
    free = SurfaceCloud(obj, 2000, np.random.default_rng(0))
    banded = SurfaceCloud(obj, 2000, np.random.default_rng(0), reach=0.0)
    np.testing.assert_array_equal(banded.points, free.points)
    np.testing.assert_array_equal(banded.normals, free.normals)


def test_a_banded_cloud_is_the_same_for_the_same_seed():
    """The torus's hole lies inside its hull, so a reach of 1 % of its extent takes more than one draw,
    each from the generator given: two clouds from one seed are equal."""
    obj = resolve_object("torus")
    reach = 0.01 * float(np.max(obj.mesh.extents))
    first, second = (SurfaceCloud(obj, 500, np.random.default_rng(3), reach) for _ in range(2))
    np.testing.assert_array_equal(first.points, second.points)


def test_the_cloud_wrenches_are_taken_about_the_objects_center():
    """Each point's unit normal wrench [n, torque_scale (p - center) x n], for a box moved off the
    origin (center (0.3, -0.2, 0.5), largest vertex distance half the diagonal of 0.06 x 0.04 x 0.1)."""
    mesh = trimesh.creation.box(extents=[0.06, 0.04, 0.1])
    mesh.apply_translation([0.3, -0.2, 0.5])
    obj = mesh_object(mesh)
    cloud = SurfaceCloud(obj, 200, np.random.default_rng(0))
    scale = 1.0 / (0.5 * np.sqrt(0.06**2 + 0.04**2 + 0.1**2))
    torques = scale * np.cross(cloud.points - [0.3, -0.2, 0.5], cloud.normals)
    np.testing.assert_allclose(cloud.wrenches, np.hstack([cloud.normals, torques]), atol=1e-12)
    np.testing.assert_allclose(cloud.wrench_tree.data, cloud.wrenches)
