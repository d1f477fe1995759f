"""The parallel-jaw planner's parts on small hand-made inputs (ranking, children, concatenation, the
search score), its options' messages, and what a fixed-rounds plan reports."""

import time
from dataclasses import replace

import numpy as np
import pytest
import trimesh

from ellipgrasp import evaluate
from ellipgrasp.mesh import resolve_object
from ellipgrasp.mesh.jaw_planning import JawOptions, _best, _children, _concat, _ranked, _score, plan_jaw_grasps
from ellipgrasp.mesh.jaws import parallel_jaw_grasps
from ellipgrasp.mesh.objects import mesh_object

#: A short search budget (several rounds here); the tests that use it assert nothing about the rounds.
SHORT_TIME = {"time_budget": 0.2}
#: A search budget that every run overshoots before its first round (building the first batch alone
#: takes far longer), so a plan without ``rounds`` scores only that batch. Not a timing assertion.
NO_TIME = {"time_budget": 1e-9}

FIELDS = ("max_width, torsion, friction, max_force, top, time_budget, rounds, batch, parents, children, cone, check, "
          "sides, seed, objective, rerank")


def _moved(mesh, offset, name):
    """A symmetric solid moved to ``offset``: its centre of mass is ``offset``."""
    mesh.apply_translation(offset)
    return mesh_object(mesh, name)


def _pair_ordered_differently(pool, first, second):
    """Rows (i, j) of two force-closure grasps of ``pool`` with every array of ``first`` higher at i
    than at j but ``second`` lower."""
    fc = np.flatnonzero(evaluate(pool.grasp).force_closure)
    for i in fc:
        for j in fc:
            if all(f[i] > f[j] for f in first) and second[i] < second[j]:
                return [int(i), int(j)]
    raise AssertionError("no such pair in the pool")


@pytest.mark.parametrize("name, bad, message", [
    ("max_width", 0.0, "max_width must be a finite length > 0; got 0.0."),
    ("time_budget", -1.0, "time_budget must be a finite number of seconds > 0; got -1.0."),
    ("batch", 63, "batch must be an integer >= 64; got 63."),
    ("objective", "best", "objective must be one of 'dmin', 'refined', 'exact'; got 'best'."),
    ("torsion", -0.001, "torsion must be a finite number >= 0 (length units); got -0.001."),
])
def test_jaw_options_messages_word_for_word(name, bad, message):
    """The messages of ellipgrasp._validate's checks (units named), and the smallest values allowed."""
    with pytest.raises(ValueError) as error:
        JawOptions(**{"max_width": 0.2, name: bad})
    assert str(error.value) == message
    edge = JawOptions(max_width=0.2, batch=64, torsion=0.0)  # the least batch and hard pads are allowed
    assert (edge.batch, edge.torsion) == (64, 0.0)


def test_an_unknown_planner_option_lists_the_known_ones():
    with pytest.raises(ValueError) as error:
        plan_jaw_grasps(resolve_object("capsule"), max_width=0.2, fingers=3)
    assert str(error.value) == f"'fingers' is not a parallel-jaw planner option; expected some of {FIELDS}."


def test_best_keeps_ties_in_pool_order_drops_nan_and_near_copies():
    """_best: descending scores, ties in pool order (40 closings with alternating scores 1 and 0.5:
    the even rows first, in order), non-finite scores dropped, and a closing whose both contacts lie
    within ``radius`` of an earlier pick's skipped."""
    pool = parallel_jaw_grasps(resolve_object("capsule"), 40, max_width=0.2, seed=1)
    assert list(_best(pool, np.tile([1.0, 0.5], 20), 5, 0.0)) == [0, 2, 4, 6, 8]
    assert list(_best(pool[:3], np.array([np.nan, 1.0, 2.0]), 3, 0.0)) == [2, 1]
    copies = pool[[0, 0, 1]]
    assert list(_best(copies, np.array([3.0, 2.0, 1.0]), 3, 1e-9)) == [0, 2]


def test_best_looks_only_at_a_shortlist_of_eight_per_pick():
    """_best shortlists the 8 x keep best closings before skipping near copies (which compares every
    contact pair of the shortlist, so its work does not grow with the pool): 16 copies of a closing
    ahead of a distinct one leave one pick of 2; 15 copies leave both."""
    pool = parallel_jaw_grasps(resolve_object("capsule"), 2, max_width=0.2, seed=1)
    for copies, picks in ((16, [0]), (15, [0, 15])):
        rows = [0] * copies + [1]
        values = np.arange(len(rows), 0, -1, dtype=float)
        assert list(_best(pool[rows], values, 2, 1e-9)) == picks


def test_ranked_by_dmin_keeps_the_search_order():
    """objective "dmin": the top closings by the given search scores, not re-scored (the pair is
    chosen so that its true d_min orders it the other way)."""
    pool = parallel_jaw_grasps(resolve_object("capsule"), 40, max_width=0.2, seed=1)
    dmin = evaluate(pool.grasp).quality
    pair = pool[_pair_ordered_differently(pool, [-dmin], dmin)]  # row 0 has the lower true d_min
    opts = JawOptions(max_width=0.2, objective="dmin", top=2)
    assert list(_ranked(pair, np.array([2.0, 1.0]), opts, 2, 0.0)) == [0, 1]


@pytest.mark.parametrize("cone, other", [("paper", "single"), ("single", "paper")])
def test_ranked_by_refined_reorders_the_head_by_the_refined_quality(cone, other):
    """objective "refined": the best ``rerank`` by the search scores, reordered by the refined quality
    of the given cone model (public evaluate); a pair whose refined quality orders it against its
    d_min, the other cone's refined quality and its search scores comes out swapped, and beyond
    ``top`` nothing is returned."""
    pool = parallel_jaw_grasps(resolve_object("capsule"), 200, max_width=0.2, seed=1)
    higher = [evaluate(pool.grasp, cone=cone).quality, evaluate(pool.grasp, cone=other, refine=True).refined_quality]
    rows = _pair_ordered_differently(pool, higher, evaluate(pool.grasp, cone=cone, refine=True).refined_quality)
    opts = JawOptions(max_width=0.2, objective="refined", cone=cone, top=2)
    assert list(_ranked(pool[rows], np.array([2.0, 1.0]), opts, 2, 0.0)) == [1, 0]
    assert list(_ranked(pool[rows], np.array([2.0, 1.0]), JawOptions(max_width=0.2, cone=cone, top=1), 2, 0.0)) == [1]


def test_score_is_the_early_rejection_d_min_of_the_given_cone():
    """The search score: the cone model's d_min for force-closure closings and the early-rejection
    margin (not the d_min) for the others (public evaluate), as float64."""
    jaws = parallel_jaw_grasps(resolve_object("capsule"), 40, max_width=0.2, seed=1)
    early = evaluate(jaws.grasp, cone="single", early_rejection=True)
    score = _score(jaws, "single")
    assert score.dtype == np.float64 and np.array_equal(score, early.quality)
    rejected = ~early.force_closure
    assert rejected.any() and not np.allclose(score[rejected], evaluate(jaws.grasp, cone="single").quality[rejected])
    assert not np.allclose(score, _score(jaws, "paper"))


def test_concat_joins_parts_keeping_each_pads_values_and_the_object_frame():
    """Parts of 1 and 2 closings with different pads: points, normals, friction, max force, torsion and
    the jaw arrays are concatenated in order; min force 0, soft contacts, the object's centre and
    torque scale (a box centred at (0.2, -0.1, 0.05), half-diagonal 1 / gamma)."""
    obj = _moved(trimesh.creation.box(extents=(0.06, 0.04, 0.1)), (0.2, -0.1, 0.05), "moved box")
    one = parallel_jaw_grasps(obj, 1, max_width=0.05, seed=1)
    two = parallel_jaw_grasps(obj, 2, max_width=0.05, friction=0.8, max_force=2.0, torsion=0.002, seed=2)
    both = _concat([one, two])
    g = both.grasp
    assert g.batch_shape == (3,) and np.array_equal(g.points, np.concatenate([one.grasp.points, two.grasp.points]))
    assert np.allclose(g.normals, np.concatenate([one.grasp.normals, two.grasp.normals]))
    assert np.array_equal(g.friction[:, 0], [0.5, 0.8, 0.8]) and np.array_equal(g.max_force[:, 1], [5.0, 2.0, 2.0])
    assert np.array_equal(g.torsion[:, 0], [0.005, 0.002, 0.002]) and np.all(g.min_force == 0.0) and np.all(g.soft)
    assert np.allclose(g.center, [0.2, -0.1, 0.05], atol=1e-12)
    assert np.allclose(g.torque_scale, 1.0 / np.sqrt(0.03**2 + 0.02**2 + 0.05**2), rtol=1e-12)
    for name in ("center", "axis", "width", "approach"):
        assert np.array_equal(getattr(both, name), np.concatenate([getattr(one, name), getattr(two, name)])), name


def test_children_are_small_tilts_and_shifts_of_their_parent():
    """300 children of one closing through a sphere (radius 0.05, moved to (0.3, -0.2, 0.1), jaws
    opening 0.105: every line through it fits). Most grip; their axes are unit, tilted from the
    parent's by a few degrees (noise 0.02 to 0.3 per child, log-uniform: tilt sizes spread over more
    than a decade) and every way about it; contact A moves across by about 0.05 x size x 10^-1
    (the median of the log-uniform 10^-2..1; about 6e-4 here), never far; approaches are unit and
    orthogonal to the axes; pads and frame are the options' and the object's (torque scale 1/0.05)."""
    obj = _moved(trimesh.creation.icosphere(subdivisions=3, radius=0.05), (0.3, -0.2, 0.1), "moved sphere")
    parent = parallel_jaw_grasps(obj, 1, max_width=0.105, spread=0.0, seed=0)
    opts = JawOptions(max_width=0.105, torsion=0.004, friction=0.7, max_force=3.0)
    kids = _children(obj, parent, 300, opts, np.random.default_rng(0))
    assert kids is not None and kids.size >= 0.75 * 300
    assert np.allclose(np.linalg.norm(kids.axis, axis=1), 1.0) and np.allclose(np.linalg.norm(kids.approach, axis=1), 1.0)
    assert np.allclose(np.einsum("bd,bd->b", kids.axis, kids.approach), 0.0, atol=1e-12)
    a = parent.axis[0]
    angle = np.degrees(np.arccos(np.clip(kids.axis @ a, -1.0, 1.0)))
    assert 2.5 < np.median(angle) < 9.0 and np.percentile(angle, 90) > 8.0 * np.percentile(angle, 10)  # sizes vary
    sideways = kids.axis - np.outer(kids.axis @ a, a)
    spread = np.linalg.eigvalsh(np.cov(sideways.T))  # one ~0 (along a), two alike: tilts every way
    assert spread[1] > 0.3 * spread[2]
    shift = np.linalg.norm(kids.grasp.points[:, 0] - parent.grasp.points[0, 0], axis=1)
    assert 2.5e-4 < np.median(shift) < 1e-3 and shift.max() < 0.03
    assert np.allclose(np.linalg.norm(kids.grasp.points - obj.center, axis=-1), 0.05, rtol=0.01)
    g = kids.grasp
    assert np.all(g.friction == 0.7) and np.all(g.max_force == 3.0) and np.all(g.min_force == 0.0)
    assert np.all(g.torsion == 0.004) and np.allclose(g.center, obj.center) and np.allclose(g.torque_scale, 20.0)


def _check_reported(obj, result, opts, outside):
    """What every returned grasp of a plan reports, against the public evaluate."""
    assert 0.0 <= result.seconds and 0.0 <= result.check_seconds and result.seconds + result.check_seconds <= outside
    for p in result.grasps:
        a, b = p.grasp.points
        assert set(p.jaw) == {"center", "axis", "width", "approach", "max_width"} and p.jaw["max_width"] == opts.max_width
        assert np.allclose(p.jaw["center"], (a + b) / 2) and np.allclose(p.jaw["axis"], (b - a) / np.linalg.norm(b - a))
        assert p.jaw["width"] == pytest.approx(np.linalg.norm(b - a), rel=1e-12)
        assert np.allclose(p.grasp.center, obj.center, atol=1e-12)
        assert p.quality == pytest.approx(float(evaluate(p.grasp, cone=opts.cone).quality), rel=1e-9)
        assert p.exact_epsilon == pytest.approx(float(evaluate(p.grasp, "exact").quality), rel=1e-9)
        if opts.check:
            assert p.polyhedral_epsilon == pytest.approx(float(evaluate(p.grasp, "polyhedral", sides=opts.sides).quality))
        else:
            assert p.polyhedral_epsilon is None


def test_a_fixed_round_plan_reports_its_settings_counts_and_checks():
    """One round with 1 parent x 4 children and batches of 64 scores the first batch, the fresh one
    and at most 4 children; the settings echo the options; each grasp's quality is the cone's d_min,
    its polyhedral epsilon that of ``sides``-sided pyramids, its jaw its contacts'. "dmin" has no
    second stage, so its rerank count stays as asked whatever the budget. A keyword beats the
    options it is given with; without check, no epsilon and no check time."""
    obj = _moved(trimesh.creation.capsule(height=0.1, radius=0.04), (0.1, 0.2, -0.3), "moved capsule")
    opts = JawOptions(max_width=0.2, rounds=1, batch=64, parents=1, children=4, top=2, seed=3, sides=8, cone="single",
                      objective="dmin", rerank=7, **NO_TIME)
    began = time.perf_counter()
    result = plan_jaw_grasps(obj, opts)
    _check_reported(obj, result, opts, time.perf_counter() - began)
    assert result.rounds == 1 and len(result.grasps) == 2 and 128 <= result.evaluated <= 128 + 4
    assert result.check_seconds > 0.0
    assert result.settings == {"gripper": "parallel", "max_width": 0.2, "torsion": 0.005, "friction": 0.5,
                               "max_force": 5.0, "top": 2, "time_budget": NO_TIME["time_budget"], "fixed_rounds": 1,
                               "cone": "single", "seed": 3, "sides": 8, "restarts": 0, "kernel_load_seconds": 0.0,
                               "objective": "dmin", "rerank": 7}
    began = time.perf_counter()
    unchecked = plan_jaw_grasps(obj, opts, check=False, top=1)
    _check_reported(obj, unchecked, replace(opts, check=False), time.perf_counter() - began)
    assert len(unchecked.grasps) == 1 and unchecked.check_seconds == 0.0


def test_hard_pads_plan_without_force_closure():
    """torsion 0 (hard pads): two hard contacts are never force closure, yet the plan runs and says so."""
    result = plan_jaw_grasps(resolve_object("capsule"), max_width=0.2, torsion=0.0, rounds=1, batch=64, parents=2,
                             children=2, top=2, check=False)
    assert len(result.grasps) == 2 and not any(p.force_closure for p in result.grasps)
    assert all(np.all(p.grasp.torsion == 0.0) for p in result.grasps)


def test_a_plan_out_of_time_returns_the_best_of_its_first_batch():
    """Without rounds, a budget overshot before the first round runs none: the grasps come from the
    first batch, which the seed draws (same seed, same grasps; another seed, others)."""
    obj = resolve_object("capsule")

    def plan(seed):
        return plan_jaw_grasps(obj, max_width=0.2, batch=64, top=2, check=False, objective="dmin", seed=seed, **NO_TIME)

    first, again, other = plan(1), plan(1), plan(2)
    assert first.rounds == 0 and first.evaluated == 64 and first.settings["fixed_rounds"] is None
    assert [p.jaw for p in first.grasps] == [p.jaw for p in again.grasps]
    assert not np.allclose(first.grasps[0].grasp.points, other.grasps[0].grasp.points)


def test_a_fixed_round_plan_is_the_same_for_the_same_seed(lump):
    """Every random draw of a plan (the first batch, each round's fresh batch and children) comes from
    its seed: two plans with one seed pick the same grasps, round after round (on an object without
    symmetry: mirror-image grasps tie, and the kernels' last bits may order a tie either way)."""
    obj = lump

    def plan():
        return plan_jaw_grasps(obj, max_width=0.15, rounds=4, batch=64, parents=2, children=2, top=8, check=False,
                               objective="dmin", seed=5)

    first, again = plan(), plan()
    assert first.evaluated == again.evaluated
    assert [p.jaw for p in first.grasps] == [p.jaw for p in again.grasps]
    np.testing.assert_array_equal([p.quality for p in first.grasps], [p.quality for p in again.grasps])


def test_a_refined_plan_lists_its_picks_by_exact_epsilon():
    """objective "refined" picks by the refined quality, then lists the picks force closure first, by
    their exact epsilon (each grasp's own, checked above against the public evaluate)."""
    result = plan_jaw_grasps(resolve_object("capsule"), max_width=0.2, rounds=1, batch=128, parents=4, children=4,
                             top=6, check=False, seed=1, objective="refined")
    listed = [(p.force_closure, p.exact_epsilon) for p in result.grasps]
    assert len(listed) == 6 and listed == sorted(listed, reverse=True)


def test_a_budgeted_plan_counts_its_work():
    """Without rounds, the search runs rounds while the budget lasts (how many is the machine's
    business): each round scores one fresh batch and at most parents x children children."""
    result = plan_jaw_grasps(resolve_object("capsule"), max_width=0.2, batch=64, parents=2, children=3, top=2,
                             check=False, objective="dmin", **SHORT_TIME)
    assert result.settings["fixed_rounds"] is None and len(result.grasps) == 2
    assert 64 * (result.rounds + 1) <= result.evaluated <= 64 + (64 + 2 * 3) * result.rounds
