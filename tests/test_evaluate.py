"""The entry point: method dispatch, option checks, the Evaluation bundle."""

import numpy as np
import pytest

from ellipgrasp import Grasp, evaluate, method_options
from ellipgrasp.testing import random_grasps, tetrahedral_grasp


def test_default_method_is_ellipsoid_with_paper_cone():
    """evaluate(grasp) is the paper's method with the two-ellipsoid model."""
    ev = evaluate(random_grasps(3, 4))
    assert ev.method == "ellipsoid" and ev.options["cone"] == "paper"
    assert ev.force_closure.dtype == bool and ev.quality.shape == (3,)
    np.testing.assert_array_equal(ev.quality, ev.d_min)
    assert ev.combinations.shape == (16, 4)


def test_extras_read_as_attributes_and_index_with_batch():
    """Extras are attributes; indexing an Evaluation indexes its batch-shaped values."""
    ev = evaluate(random_grasps(5, 3))
    part = ev[1:3]
    assert part.quality.shape == (2,) and part.combination_e.shape == (2, 8)
    assert part.combinations.shape == (8, 3)  # not batch-shaped: kept whole
    assert part.method == "ellipsoid" and part.options == ev.options
    np.testing.assert_array_equal(part.d1, ev.d1[1:3])
    with pytest.raises(IndexError, match="^a single grasp's evaluation has no batch dimension to index"):
        ev[0][0]
    with pytest.raises(AttributeError, match="^Evaluation has no attribute or extra 'nothing'\\.$"):
        ev.nothing
    summary = ev.summary()
    assert set(summary) >= {"force_closure", "quality", "d1", "d2", "d_min", "distance"}


def test_evaluations_survive_copies_and_pickles():
    """Copying and pickling build the object before its fields exist (their attribute lookups reach
    __getattr__ with no extras yet): the copies hold the same values and extras."""
    import copy
    import pickle

    ev = evaluate(random_grasps(3, 3, seed=2))
    for twin in (copy.copy(ev), copy.deepcopy(ev), pickle.loads(pickle.dumps(ev))):
        assert twin.method == ev.method and twin.options == ev.options and set(twin.extras) == set(ev.extras)
        np.testing.assert_array_equal(twin.quality, ev.quality)
        np.testing.assert_array_equal(twin.d2, ev.d2)


def test_method_options_lists_defaults():
    """method_options reports each method's options and defaults."""
    assert method_options("polyhedral")["sides"] is None  # None: 6 sides for spatial grasps
    assert method_options("ellipsoid")["confocal"] == "exact"
    assert method_options("polyhedral") == {"sides": None, "norm": "linf", "space": "wrench", "test": "hull",
                                            "circumscribed": False}
    assert method_options("sound") == {"space": "wrench", "inner": "all", "scaling_rounds": 8, "kernel": "auto"}
    assert list(method_options("exact")) == ["norm", "space", "samples", "starts", "rounds", "polish", "bound", "sides",
                                             "seed", "kernel"]
    assert list(method_options("ellipsoid")) == ["cone", "space", "confocal", "early_rejection", "kernel", "weights",
                                                 "scaling", "refine", "preset"]
    options = method_options("sound")
    options["space"] = "force"  # a copy: the next call is unchanged
    assert method_options("sound")["space"] == "wrench"


@pytest.mark.parametrize(
    "method, options, message",
    [
        ("simplex", {}, r"method must be one of 'ellipsoid' \| 'polyhedral' \| 'exact' \| 'sound'; got 'simplex'\.$"),
        ("ellipsoid", {"sides": 8},
         r"option 'sides' is not an option of method 'ellipsoid'; expected one of: cone, space, confocal, early_rejection, "
         r"kernel, weights, scaling, refine, preset\.$"),
        ("polyhedral", {"cone": "paper"}, r"option 'cone' is not an option of method 'polyhedral'"),
        ("ellipsoid", {"space": "torque"}, r"space must be one of 'wrench' \| 'force'; got 'torque'"),
        ("ellipsoid", {"confocal": "approx"}, r"confocal must be one of 'exact' \| 'paper'"),
        ("ellipsoid", {"cone": "triple"}, r"cone must be one of 'paper' \| 'single'"),
        ("polyhedral", {"sides": 2}, r"sides must be an integer between 3 and 360; got 2"),
        ("polyhedral", {"sides": 6.5}, r"sides must be an integer between 3 and 360; got 6.5"),
        ("polyhedral", {"norm": "l2"}, r"norm must be one of 'linf' \| 'l1'; got 'l2'"),
        ("polyhedral", {"test": "qp"}, r"test must be one of 'hull' \| 'lp'"),
    ],
)
def test_bad_methods_and_options_are_rejected(method, options, message):
    """Unknown methods, options and option values raise ValueError naming them."""
    with pytest.raises(ValueError, match="^" + message):
        evaluate(random_grasps(1, 3), method, **options)


def test_non_grasp_input_is_rejected():
    """evaluate needs a Grasp."""
    with pytest.raises(ValueError, match="^grasp must be an ellipgrasp.Grasp; got dict"):
        evaluate({"points": [[0, 0, 0]]})


def test_custom_cone_list_through_evaluate():
    """A user list of ellipsoids runs and reports itself in the options."""
    g = random_grasps(4, 3)
    ev = evaluate(g, cone=[(4.0, 1.0, 1.0), (3.0, 2.0, 2.0), (3.5, 0.8, 1.2)])
    assert ev.combination_e.shape == (4, 27)
    assert ev.options["cone"][0] == [4.0, 1.0, 1.0]


def test_methods_agree_on_clear_cases():
    """A tetrahedral grasp closes by both methods; fingers on one side close by neither."""
    good = tetrahedral_grasp()
    third = [-0.7, -0.7, -0.1] / np.linalg.norm([0.7, 0.7, 0.1])
    side = Grasp([[1.0, 0, 0], [0, 1.0, 0], [0.7, 0.7, 0.1]], [[-1.0, 0, 0], [0, -1.0, 0], third], 0.3, 5.0)
    for method in ("ellipsoid", "polyhedral"):
        assert evaluate(good, method).force_closure
        assert not evaluate(side, method).force_closure


def _child_values(queue, grasps):
    """In a forked child: the threaded paths of both pools (a kernel batch above PARALLEL_FROM, a
    polyhedral batch of several grasps)."""
    queue.put((evaluate(grasps).d_min, evaluate(grasps[:4], "polyhedral", test="lp").force_closure))


def test_a_forked_child_runs_threaded_batches():
    """A process forked after a threaded batch (multiprocessing's default on Linux; mutation testers)
    gets pools of its own: before, its batches waited forever on the parent's thread pool."""
    import multiprocessing

    grasps = random_grasps(1024, 4)
    parent = (evaluate(grasps).d_min, evaluate(grasps[:4], "polyhedral", test="lp").force_closure)
    context = multiprocessing.get_context("fork")
    queue = context.Queue()
    child = context.Process(target=_child_values, args=(queue, grasps))
    child.start()
    try:
        d_min, verdict = queue.get(timeout=300)  # generous: a hang, not a slow machine, fails this
    finally:
        child.join(10)
        child.kill()
    np.testing.assert_array_equal(d_min, parent[0])
    np.testing.assert_array_equal(verdict, parent[1])


def test_summary_is_plain_python_of_the_batch_values():
    """summary(): the method's name and every batch-shaped value as nested lists (what json.dumps
    takes), equal to the arrays; values of another shape (the combination table) are left out."""
    import json

    ev = evaluate(random_grasps(3, 3, seed=2))
    summary = ev.summary()
    assert summary["method"] == "ellipsoid"
    for key in ("force_closure", "quality", "d1", "d2", "d_min", "distance"):
        assert isinstance(summary[key], list) and summary[key] == getattr(ev, key).tolist(), key
    assert "combinations" not in summary
    assert json.loads(json.dumps(summary)) == summary


def test_the_first_unknown_option_in_sorted_order_is_named():
    with pytest.raises(ValueError, match=r"^option 'alpha' is not an option of method 'sound'; expected one of: space, "
                                         r"inner, scaling_rounds, kernel\.$"):
        evaluate(random_grasps(1, 3), "sound", zeta=1, alpha=2, space="wrench")
    with pytest.raises(ValueError, match=r"^method must be one of 'ellipsoid' \| 'polyhedral' \| 'exact' \| 'sound'; "
                                         r"got 'qp'\.$"):
        method_options("qp")
