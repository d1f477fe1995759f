"""Contact sampling: surface points, interpolated normals, area weighting, antipodal pairs."""

import numpy as np
import pytest
import trimesh

from ellipgrasp import evaluate
from ellipgrasp.mesh import demo_object, facet_grasps, mesh_object
from ellipgrasp.mesh.sampling import antipodal_grasps, surface_contacts, surface_grasps


def sphere():
    return mesh_object(trimesh.creation.icosphere(subdivisions=4, radius=0.05), "sphere")


def test_surface_points_on_the_mesh_with_inward_normals():
    obj = sphere()
    g = surface_grasps(obj, 3, 200, seed=1)
    assert g.batch_shape == (200,)
    r = np.linalg.norm(g.points - obj.center, axis=-1)
    assert np.all(np.abs(r - 0.05) < 0.05 * 2e-3)  # on the faceted sphere (chord depth < 0.1 %)
    radial = (g.points - obj.center) / r[..., None]
    assert np.all(np.sum(g.normals * radial, axis=-1) < -0.999)  # interpolated normals point inward
    again = surface_grasps(obj, 3, 200, seed=1)
    assert np.array_equal(again.points, g.points)


def test_area_weighting():
    # a 1 x 1 x 4 box: the four long faces hold 16 of the 18 area units
    obj = mesh_object(trimesh.creation.box(extents=(1.0, 1.0, 4.0)), "box")
    p, n = surface_contacts(obj, 20000, np.random.default_rng(2))
    on_ends = np.abs(np.abs(p[:, 2]) - 2.0) < 1e-9
    assert on_ends.mean() == pytest.approx(2 / 18, abs=0.01)
    assert np.allclose(np.abs(n[on_ends, 2]), 1.0)


def test_antipodal_pairs_lie_in_both_cones():
    obj = sphere()
    g = antipodal_grasps(obj, 2, 50, friction=0.3, seed=3)
    d = g.points[:, 1] - g.points[:, 0]
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    limit = 1 / np.sqrt(1 + 0.3**2)
    assert np.all(np.sum(d * g.normals[:, 0], axis=1) >= limit - 1e-9)
    assert np.all(np.sum(-d * g.normals[:, 1], axis=1) >= limit - 1e-9)
    # on a sphere the ray along the inward normal exits diametrically opposite
    assert np.allclose(np.linalg.norm(g.points[:, 1] - g.points[:, 0], axis=1), 0.1, rtol=2e-3)
    four = antipodal_grasps(obj, 4, 40, friction=0.5, seed=4)
    assert four.contact_count == 4
    # an antipodal pair already balances forces; with two more contacts many are force closure
    assert evaluate(four, "exact").force_closure.mean() > evaluate(surface_grasps(obj, 4, 40, 0.5, seed=4),
                                                                   "exact").force_closure.mean()


def test_bad_input_names_the_argument():
    obj = sphere()
    with pytest.raises(ValueError, match="fingers"):
        antipodal_grasps(obj, 1, 5)
    with pytest.raises(ValueError, match="friction"):
        antipodal_grasps(obj, 2, 5, friction=0.0)


@pytest.mark.parametrize("options, words", [({"seed": "x"}, r"seed must be an integer >= 0"),
                                            ({"seed": -1}, r"seed must be an integer >= 0"),
                                            ({"count": 10**9}, r"count must be an integer between 1 and 10,000,000"),
                                            ({"count": 2.5}, r"count must be an integer")])
def test_sampling_options_are_validated(options, words):
    """Seeds and counts are checked before anything is drawn (no 10^9-grasp allocation)."""
    obj = demo_object()
    for sampler in (surface_grasps, antipodal_grasps, facet_grasps):
        with pytest.raises(ValueError, match=words):
            sampler(obj, **{"fingers": 3, "count": 10, **options})
