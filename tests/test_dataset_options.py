"""DatasetOptions: each check's whole message, the least and largest values allowed, and the
values as stored (types, the ``also`` tuple) and as written to the manifest."""

import numpy as np
import pytest

from ellipgrasp.dataset.options import DatasetOptions

REFUSED = [
    ({"gripper": "claw"}, "gripper must be one of 'fingertips', 'parallel'; got 'claw'."),
    ({"sampler": "grid"}, "sampler must be one of 'antipodal', 'surface'; got 'grid'."),
    ({"values": "some"}, "values must be one of 'all', 'dmin'; got 'some'."),
    ({"preset": "fast!"}, "preset must be one of 'paper', 'accurate'; got 'fast!'."),
    ({"cone": "round"}, "cone must be one of 'paper', 'single', 'tight'; got 'round'."),
    ({"preset": "accurate", "cone": "single"}, "cone: preset 'accurate' sets the cone model; give either preset or cone."),
    ({"also": "magic"}, "also must be one of 'exact', 'sound', 'polyhedral'; got 'magic'."),
    ({"also": ("exact", "x")}, "also must be one of 'exact', 'sound', 'polyhedral'; got 'x'."),
    ({"min_force": -0.1}, "min_force must be >= 0 and below max_force (5.0); got -0.1."),
    ({"min_force": 5.0}, "min_force must be >= 0 and below max_force (5.0); got 5.0."),
    ({"min_force": float("nan")}, "min_force must be >= 0 and below max_force (5.0); got nan."),
    ({"plan": True, "min_force": 0.5}, "min_force must be 0 with plan: the planners search with min_force 0 (sample instead)."),
    ({"also_share": 0.0}, "also_share must be a share in (0, 1]; got 0.0."),
    ({"also_share": 1.01}, "also_share must be a share in (0, 1]; got 1.01."),
    ({"torsion": -1e-9}, "torsion must be a finite number >= 0 (length units); got -1e-09."),
    ({"torsion": float("inf")}, "torsion must be a finite number >= 0 (length units); got inf."),
    ({"torsion": float("nan")}, "torsion must be a finite number >= 0 (length units); got nan."),
    ({"per_object": 0}, "per_object must be an integer >= 1; got 0."),
    ({"fingers": 1}, "fingers must be an integer >= 2; got 1."),
    ({"friction": 0}, "friction must be a finite number > 0; got 0."),
    ({"max_force": float("inf")}, "max_force must be a finite number > 0; got inf."),
    ({"max_force": 0.0, "min_force": -1.0}, "min_force must be >= 0 and below max_force (0.0); got -1.0."),
    ({"max_width": 0.0}, "max_width must be a finite length > 0; got 0.0."),
    ({"plan_rounds": 0}, "plan_rounds must be an integer >= 1; got 0."),
    ({"chunk": 63}, "chunk must be an integer >= 64; got 63."),
    ({"seed": -1}, "seed must be an integer >= 0; got -1."),
]


@pytest.mark.parametrize("settings, message", REFUSED)
def test_each_bad_option_is_refused_by_name(settings, message):
    with pytest.raises(ValueError) as refused:
        DatasetOptions(**settings)
    assert str(refused.value) == message


def test_the_limits_themselves_are_allowed_and_values_are_stored_as_their_types():
    """The least values (2 fingers, chunks of 64, torsion and min_force 0, one grasp, one round,
    seed 0) and the largest share (1) are allowed; ints, floats and bools are stored as such, a single
    ``also`` name as a tuple, repeated names once in their first order."""
    options = DatasetOptions(per_object=1, fingers=2, chunk=64, torsion=0, min_force=0, max_force=4, friction=1,
                             plan=1, plan_rounds=1, also="exact", also_share=1, seed=0, max_width=1)
    stored = {name: getattr(options, name) for name in ("min_force", "max_force", "friction", "torsion", "also_share",
                                                        "max_width", "plan", "also", "chunk", "fingers")}
    assert stored == {"min_force": 0.0, "max_force": 4.0, "friction": 1.0, "torsion": 0.0, "also_share": 1.0,
                      "max_width": 1.0, "plan": True, "also": ("exact",), "chunk": 64, "fingers": 2}
    assert [type(stored[name]) for name in ("min_force", "max_force", "friction", "torsion", "also_share", "max_width")] \
        == [float] * 6
    assert type(options.plan) is bool
    assert DatasetOptions(also=("sound", "exact", "sound")).also == ("sound", "exact")
    assert DatasetOptions(plan=True, min_force=0.0).plan is True
    assert DatasetOptions(min_force=4.999).min_force == 4.999  # just below max_force 5
    assert DatasetOptions(preset="paper").preset == "paper" and DatasetOptions(cone="tight").cone == "tight"


def test_as_dict_lists_every_option_with_plain_values():
    """The manifest's options: the documented defaults, ``also`` as a list."""
    assert DatasetOptions().as_dict() == {
        "per_object": 100, "fingers": 4, "gripper": "fingertips", "sampler": "antipodal", "friction": 0.5,
        "max_force": 5.0, "min_force": 0.0, "max_width": None, "torsion": 0.005, "preset": None, "cone": None,
        "values": "all", "plan": False, "plan_rounds": 20, "also": [], "also_share": 0.1, "chunk": 20000, "seed": 0}
    assert DatasetOptions(also=("sound", "polyhedral")).as_dict()["also"] == ["sound", "polyhedral"]


def test_counts_given_as_numpy_integers_are_stored_as_python_ints():
    """per_object, fingers, plan_rounds, chunk and seed from numpy (a planner's arrays) become plain
    ints, as JSON and the manifest need."""
    options = DatasetOptions(per_object=np.int64(7), fingers=np.int64(3), plan_rounds=np.int64(2), chunk=np.int64(100),
                             seed=np.int64(4))
    counts = [getattr(options, name) for name in ("per_object", "fingers", "plan_rounds", "chunk", "seed")]
    assert counts == [7, 3, 2, 100, 4] and all(type(count) is int for count in counts)
