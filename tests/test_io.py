"""Grasps files both ways: what the writer writes, the reader reads back to the same grasp."""

import json

import numpy as np
import pytest

from ellipgrasp import Grasp, evaluate
from ellipgrasp.io import grasp_record, grasps_document, read_grasps, write_grasps
from ellipgrasp.testing import random_grasps, tetrahedral_grasp


def test_written_grasps_read_back_unchanged(tmp_path):
    """Per-contact friction and forces, a torque scale and a centre survive the round trip exactly
    (JSON keeps every float64 digit), and so do the answers computed from them."""
    batch = random_grasps(3, 4, seed=5)
    friction = np.array([0.3, 0.5, 0.7, 0.9])
    grasps = [Grasp(g.points, g.normals, friction, [4.0, 5.0, 6.0, 7.0], [0.0, 0.1, 0.0, 0.2], 2.5, [0.1, -0.2, 0.3])
              for g in (batch[0], batch[1], batch[2])]
    records = [grasp_record(g, f"g{k}", force_closure=bool(evaluate(g).force_closure), quality=evaluate(g).quality)
               for k, g in enumerate(grasps)]
    path = tmp_path / "grasps.json"
    write_grasps(path, records, mesh="sphere", units="metres")
    read = read_grasps(path)
    assert [name for name, _ in read] == ["g0", "g1", "g2"]
    for original, (_, again) in zip(grasps, read):
        for key in ("points", "normals", "friction", "max_force", "min_force", "torque_scale", "center"):
            assert np.array_equal(getattr(original, key), getattr(again, key)), key
        assert float(evaluate(again).quality) == float(evaluate(original).quality)


def test_equal_per_contact_values_are_written_once():
    record = grasp_record(tetrahedral_grasp(friction=0.4, max_force=3.0))
    assert record["friction"] == 0.4 and record["max_force"] == 3.0 and record["min_force"] == 0.0
    assert "name" not in record and len(record["points"]) == 4


def test_writer_refuses_what_the_reader_would_refuse():
    with pytest.raises(ValueError, match="batch shape"):
        grasp_record(random_grasps(2, 3))
    with pytest.raises(ValueError, match="result key 'score'"):
        grasp_record(tetrahedral_grasp(), score=1.0)
    with pytest.raises(ValueError, match="context key 'author'"):
        grasps_document([], author="me")


def test_a_plan_document_is_a_grasps_file(tmp_path):
    """The context keys a plan writes are read and ignored."""
    document = grasps_document([grasp_record(tetrahedral_grasp(), quality=1.0, polyhedral_epsilon=None)],
                               mesh="m", units="metres", settings={"fingers": 4}, search={"rounds": 1})
    path = tmp_path / "plan.json"
    path.write_text(json.dumps(document))
    (name, grasp), = read_grasps(path)
    assert name == "grasp 0" and grasp.contact_count == 4
