"""The fingertip planner's stages on their own: its options' normal forms, what the search stages are
handed (scorer, deadline, rounds, patience, hall size, restart cost) under a clock that reads known
values, and how the picked grasps are ranked."""

import re
import types

import numpy as np
import pytest
from test_search import RecordingScore

from ellipgrasp.cones import EllipsoidCone
from ellipgrasp.mesh import planning, resolve_object
from ellipgrasp.mesh.cloud import SurfaceCloud
from ellipgrasp.mesh.objectives import objective_values
from ellipgrasp.mesh.planning import PlanOptions
from ellipgrasp.mesh.search import Scorer, distinct, niches

_COUNTS = {"seed": 0, "fingers": 2, "top": 1, "cloud_size": 4, "candidates": 3, "population": 1, "children": 1,
           "fresh_candidates": 3, "patience": 1, "rounds": 1, "rerank": 1}


def test_options_keep_their_checked_forms_and_name_themselves():
    """Every count given as a numpy integer is kept as a Python int, every bound as a float, the
    check as a bool; below its least value (fingers 2, cloud_size fingers + 1, here 4, candidates and fresh
    candidates 3, the others 1, seed 0) each is refused by name; seed and rounds may be None. So
    are the bounds, the check and the objective, by name; a screen share may be 1, a distance 0."""
    options = PlanOptions(**{name: np.int64(least + 2) for name, least in _COUNTS.items()},
                          time_budget=np.float32(0.25), friction=np.float32(0.5), max_force=np.int64(3), check=np.bool_(False))
    assert all(type(getattr(options, name)) is int and getattr(options, name) == least + 2
               for name, least in _COUNTS.items())
    assert [type(v) for v in (options.time_budget, options.friction, options.max_force, options.check)] == [float] * 3 + [bool]
    for name, least in _COUNTS.items():
        with pytest.raises(ValueError, match=f"^{name} must be an integer >= {least}; got {least - 1}"):
            PlanOptions(**{"fingers": 3, name: least - 1} if name != "fingers" else {name: least - 1})
    assert PlanOptions(seed=None).seed is None and PlanOptions(rounds=None).rounds is None
    for settings, message in [({"time_budget": 0.0}, "time_budget must be a finite number of seconds > 0; got 0.0"),
                              ({"friction": -1.0}, "friction must be a finite number > 0; got -1.0"),
                              ({"max_force": 0}, "max_force must be a finite number > 0; got 0"),
                              ({"check": 1}, "check must be True or False; got 1"),
                              ({"objective": "fast"}, "objective must be one of 'dmin', 'refined', 'exact'; got 'fast'"),
                              ({"screen_share": 1.5}, "screen_share must be in"), ({"screen_share": 0.0}, "screen_share")]:
        with pytest.raises(ValueError, match="^" + re.escape(message)):
            PlanOptions(**settings)
    assert PlanOptions(screen_share=1.0).screen_share == 1.0 and PlanOptions(min_distance=0.0).min_distance == 0.0


class StubSearch:
    """Stands in for Search: records what each run is handed and returns its candidates unchanged."""

    def __init__(self, cloud):
        self.cloud, self.pairs, self.rng, self.runs = cloud, np.zeros((0, 2), dtype=np.intp), np.random.default_rng(0), []

    def run(self, score, tuples, values, deadline, patience, candidates, hall_size, restart_cost=0.0, rounds=None):
        self.runs.append(dict(score=score, rows=len(tuples), deadline=deadline, patience=patience,
                              candidates=candidates, hall=hall_size, restart_cost=restart_cost, rounds=rounds))
        return tuples, values


@pytest.fixture(scope="module")
def cloud():
    return SurfaceCloud(resolve_object("box"), 300, np.random.default_rng(1))


@pytest.fixture()
def clock(monkeypatch):
    """The planner module's clock reads 10 s, then 10.25 s (the first batch costs 0.25 s), then 11 s, ..."""
    readings = iter([10.0, 10.25, 11.0, 12.0])
    monkeypatch.setattr(planning, "time", types.SimpleNamespace(perf_counter=lambda: next(readings)))


@pytest.mark.parametrize("rounds", [None, 10])
def test_a_screened_search_hands_each_stage_its_share(cloud, clock, rounds):
    """With a screen: the screen model searches until 1 - share of the budget before the end (or
    round(share x rounds) rounds) with restarts; its 8 x population best distinct candidates are
    rescored by the chosen model, which searches on to the end (the other rounds), never restarting."""
    options = PlanOptions(fingers=3, top=5, screen="single", screen_share=0.6, candidates=40, population=4,
                          rounds=rounds)  # the default budget: only read, never waited for
    search, score, screen = StubSearch(cloud), RecordingScore(), RecordingScore()
    planning._run_search(options, search, score, screen, 5.0, 0.5)
    budget = options.time_budget
    end = 5.0 + budget - planning._FINAL_SECONDS - 0.5
    first, second = search.runs
    assert first == dict(score=screen, rows=40, deadline=pytest.approx(end - 0.4 * budget, abs=1e-15), patience=40,
                         candidates=40, hall=20, restart_cost=0.25, rounds=None if rounds is None else 6)
    assert second == dict(score=score, rows=32, deadline=end, patience=None, candidates=40, hall=20,
                          restart_cost=0.0, rounds=None if rounds is None else 4)
    assert [rows for rows, _ in screen.calls] == [40] and [rows for rows, _ in score.calls] == [32]


@pytest.mark.parametrize("rounds", [None, 10])
def test_an_unscreened_search_runs_once_to_the_end(cloud, clock, rounds):
    options = PlanOptions(fingers=3, top=2, candidates=40, population=4, rounds=rounds, patience=7)
    search, score = StubSearch(cloud), RecordingScore()
    planning._run_search(options, search, score, score, 5.0)  # no reserve: the search ends _FINAL_SECONDS early
    end = 5.0 + options.time_budget - planning._FINAL_SECONDS
    assert search.runs == [dict(score=score, rows=40, deadline=end, patience=7, candidates=40, hall=8,
                                restart_cost=0.25, rounds=rounds)]
    assert [rows for rows, _ in score.calls] == [40]


def _scored(cloud, cone="paper"):
    obj = resolve_object("box")
    scorer = Scorer(obj, cloud, 0.8, 5.0, cone, 0.02)
    tuples = np.random.default_rng(2).integers(0, len(cloud), size=(400, 3))
    return scorer, tuples, scorer(tuples)[0]


@pytest.mark.parametrize("cone", ["single", "custom"])
def test_picks_rank_the_head_by_the_objective_of_the_searched_cone(cloud, cone):
    """The best distinct candidates by score; the first ``rerank`` of them by the objective, computed
    with the planner's cone (a name or an EllipsoidCone), ties in score order; then niches (here a
    radius that only sets of the same points fall within)."""
    if cone == "custom":
        cone = EllipsoidCone("custom", ((2.5, 2.0, 2.5),))  # one ellipsoid, force units
    scorer, tuples, values = _scored(cloud, cone)
    options = PlanOptions(fingers=3, top=16, cone=cone, objective="refined")
    picked, ranked = planning._pick(options, scorer, tuples, values, 16, 1e-9)
    order = distinct(tuples, values, len(tuples), len(cloud))
    order = order[np.isfinite(values[order])]
    head = objective_values(scorer.grasps(tuples[order[:16]]), "refined", cone)
    by_objective = sorted(range(16), key=lambda k: -head[k])  # stable
    ranking = np.concatenate([order[by_objective], order[16:200]])
    expected = ranking[niches(cloud.points[tuples[ranking]], 16, 1e-9)]
    np.testing.assert_array_equal(picked, expected)
    assert ranked is None
    paper = objective_values(scorer.grasps(tuples[order[:16]]), "refined")
    assert not np.array_equal(np.argsort(-head, kind="stable"), np.argsort(-paper, kind="stable"))


def test_picks_by_d_min_keep_the_search_scores_order(cloud):
    """No second stage: the candidates' own scores (here not d_min at all) order them."""
    scorer, tuples, _ = _scored(cloud)
    values = np.random.default_rng(3).permutation(len(tuples)).astype(float)
    picked, ranked = planning._pick(PlanOptions(fingers=3, top=8, objective="dmin"), scorer, tuples, values, 16, 1e-9)
    order = distinct(tuples, values, len(tuples), len(cloud))[:200]
    np.testing.assert_array_equal(picked, order[niches(cloud.points[tuples[order]], 8, 1e-9)])
    assert ranked is None


def test_picks_by_exact_epsilon_return_it_and_none_where_no_candidate_is_finite(cloud):
    scorer, tuples, values = _scored(cloud)
    options = PlanOptions(fingers=3, top=3, objective="exact")
    picked, ranked = planning._pick(options, scorer, tuples, values, 8, 0.02)
    np.testing.assert_allclose(ranked, objective_values(scorer.grasps(tuples[picked]), "exact"), rtol=1e-9)
    picked, ranked = planning._pick(options, scorer, tuples, np.full(len(tuples), -np.inf), 8, 0.02)
    assert len(picked) == 0 and ranked is None


class Calls:
    """Records each call's arguments, then hands them to ``then`` (the real collaborator, or a stub)."""

    def __init__(self, then):
        self.then, self.calls = then, []

    def __call__(self, *args, **kwargs):
        self.calls.append((args, kwargs))
        return self.then(*args, **kwargs)


_CUSTOM = EllipsoidCone("custom", ((2.5, 2.0, 2.5),))


@pytest.mark.parametrize("ranked, check, cone, screen", [(None, True, "single", "paper"),
                                                         (np.array([0.25, 0.5]), False, _CUSTOM, None)])
def test_the_planner_hands_each_stage_its_options(monkeypatch, ranked, check, cone, screen):
    """plan_grasps' wiring, its stages recorded: an explicit min_distance and reach (in units of the
    largest extent) reach the cloud, the scorers, the search and the picks; the screen scorer gets
    the screen model with the friction and force bound; the search gets the clock's reading after the
    kernels load and a reserve of 1.5 x (objective seconds x rerank + exact seconds x top), here
    1.5 x (0.02 x 8 + 0.004 x 2) with rerank cut to 8 (half the 0.5 s budget at 1.5 x 0.02 s); the
    picks get that rerank count; the final ellipsoid values use the planner's cone; the exact epsilons
    come from the picks where they give them (the exact method is not run again), else from it; the
    polyhedral check runs only when asked, and its epsilons are listed as floats. Its clock ticks a
    second a reading: the search's time and the check's are 1 s each (0 without a check). The grasps
    scored are both scorers' (here 3 and 2), once where the search has no screen; a custom cone is
    listed as "custom"."""
    obj = resolve_object("box")
    extent = float(np.max(obj.mesh.extents))
    readings = iter(np.arange(100.0, 120.0))
    monkeypatch.setattr(planning, "time", types.SimpleNamespace(perf_counter=lambda: next(readings)))
    loads = Calls(lambda *args: (0.02, 0.004))
    clouds, scorers, searches = Calls(SurfaceCloud), Calls(Scorer), Calls(planning.Search)
    partners = Calls(planning.antipodal_partners)
    tuples = np.array([[0, 1, 2], [3, 4, 5], [6, 7, 8]])

    def searched(opts, search, score, screen, start, reserve):  # as if the search scored 3 and screened 2 grasps
        score.count += 3
        screen.count += 2
        return tuples, np.array([3.0, 2.0, 1.0])

    run_search = Calls(searched)
    pick = Calls(lambda *args: (np.array([1, 0]), ranked))
    ellipsoid, exact = Calls(planning.evaluate_ellipsoid), Calls(planning.evaluate_exact)
    polyhedral = Calls(lambda grasps, sides: types.SimpleNamespace(quality=np.array([0.125, 0.0625])[:grasps.size]))
    for name, stub in [("evaluate_polyhedral", polyhedral), ("_load_kernels", loads), ("SurfaceCloud", clouds),
                       ("Scorer", scorers), ("Search", searches),
                       ("antipodal_partners", partners), ("_run_search", run_search), ("_pick", pick),
                       ("evaluate_ellipsoid", ellipsoid), ("evaluate_exact", exact)]:
        monkeypatch.setattr(planning, name, stub)
    options = PlanOptions(fingers=3, top=2, cone=cone, screen=screen, friction=0.7, max_force=4.0,
                          min_distance=0.3, reach=0.4, cloud_size=200, check=check, seed=5, sides=6)
    result = planning.plan_grasps(obj, options)
    assert loads.calls == [((3, [cone] + [screen] * (screen is not None), "refined"), {})]
    (cloud_args, _), = clouds.calls
    assert cloud_args[0] is obj and cloud_args[1] == 200 and cloud_args[3] == pytest.approx(0.4 * extent, rel=1e-15)
    cloud = partners.calls[0][0][0]
    assert partners.calls[0][0][1] == 0.7
    assert [args for args, _ in scorers.calls] == [(obj, cloud, 0.7, 4.0, model, 0.3) for model in (cone, screen) if model]
    assert searches.calls[0][0][-1] == 0.3 and searches.calls[0][0][3] == extent
    (search_args, _), = run_search.calls
    assert search_args[4] == 101.0 and search_args[5] == pytest.approx(1.5 * (0.02 * 8 + 0.004 * 2), rel=1e-12)
    assert (search_args[3] is search_args[2]) == (screen is None)  # a screen scorer is its own
    (pick_args, _), = pick.calls
    assert pick_args[4] == 8 and pick_args[5] == 0.3
    assert ellipsoid.calls and all(args[1] is cone for args, _ in ellipsoid.calls)
    assert len(exact.calls) == (ranked is None)
    chosen = Scorer(obj, cloud, 0.7, 4.0, cone, 0.3).grasps(tuples[[1, 0]])
    expected = ranked if ranked is not None else exact.then(chosen).quality
    assert sorted(g.exact_epsilon for g in result.grasps) == pytest.approx(sorted(expected), rel=1e-12)
    assert [g.polyhedral_epsilon for g in result.grasps] == ([0.125, 0.0625] if check else [None, None])
    assert all(type(g.polyhedral_epsilon) is float for g in result.grasps if check)
    assert [kwargs for _, kwargs in polyhedral.calls] == ([{"sides": 6}] if check else [])
    assert (result.seconds, result.check_seconds) == (1.0, 1.0 if check else 0.0)
    assert result.settings == {"fingers": 3, "top": 2, "time_budget": 0.5, "friction": 0.7, "max_force": 4.0,
                               "cone": "single" if screen else "custom", "seed": 5, "min_distance": 0.3, "reach": 0.4,
                               "cloud_size": len(cloud), "sides": 6, "screen": screen, "restarts": 0,
                               "kernel_load_seconds": 1.0, "objective": "refined", "rerank": 8, "fixed_rounds": None}
    assert result.evaluated == 5


def test_the_planner_needs_more_surface_points_than_fingers(monkeypatch):
    """A cloud of exactly ``fingers`` points (one possible set) is refused, naming the reach."""
    obj = resolve_object("box")
    three = SurfaceCloud(obj, 200, np.random.default_rng(0))
    keep = np.array([0, 50, 120])
    three.points, three.normals = three.points[keep], three.normals[keep]
    monkeypatch.setattr(planning, "SurfaceCloud", lambda *args: three)
    monkeypatch.setattr(planning, "_load_kernels", lambda *args: (0.0, 0.0))
    assert len(three) == 3
    with pytest.raises(ValueError, match="^reach 0.1 leaves 3 surface points"):
        planning.plan_grasps(obj, fingers=3, reach=0.1, rounds=1)


def test_an_objectives_cost_is_measured_on_the_grasps_after_one_loads_its_kernels(monkeypatch):
    """seconds_per_grasp scores one grasp (loading the kernels), then times the batch: with the clock
    reading 3 s and 3.5 s around it, 4 grasps cost 0.125 s each; the cone is the one given ("paper"
    by default). stage_costs measures the objective on the first 8 grasps and, for "refined", the
    exact method on the first 4 (else 0); an empty batch costs nothing."""
    from ellipgrasp.mesh import objectives

    calls = Calls(lambda grasps, objective, cone: np.zeros(grasps.size))
    monkeypatch.setattr(objectives, "objective_values", calls)
    readings = iter([3.0, 3.5, 10.0, 10.25, 20.0, 21.0, 30.0, 30.5])
    monkeypatch.setattr(objectives, "time", types.SimpleNamespace(perf_counter=lambda: next(readings)))
    grasps = Scorer(resolve_object("box"), SurfaceCloud(resolve_object("box"), 100, np.random.default_rng(0)),
                    0.8, 5.0, "paper", 0.02).grasps(np.arange(30).reshape(10, 3))
    assert objectives.seconds_per_grasp(grasps[:4], "refined", "single") == 0.125
    assert [(g.size, objective, cone) for (g, objective, cone), _ in calls.calls] == [(1, "refined", "single"),
                                                                                       (4, "refined", "single")]
    calls.calls.clear()
    assert objectives.stage_costs(grasps, "refined") == (1.0 / 8, 0.25 / 4)
    assert [(g.size, objective, cone) for (g, objective, cone), _ in calls.calls] == [
        (1, "exact", "paper"), (4, "exact", "paper"), (1, "refined", "paper"), (8, "refined", "paper")]
    calls.calls.clear()
    assert objectives.stage_costs(grasps, "exact", "single") == (0.5 / 8, 0.0)
    assert [(g.size, objective, cone) for (g, objective, cone), _ in calls.calls] == [(1, "exact", "single"),
                                                                                       (8, "exact", "single")]
    assert objectives.seconds_per_grasp(grasps, "dmin") == 0.0 and objectives.stage_costs(grasps[:0], "refined") == (0.0, 0.0)


def test_rerank_counts_fit_half_the_budget_and_keep_at_least_one():
    """rerank grasps, or as many as half the budget holds at 1.5 x the measured cost, never fewer
    than one: 0.25 s / 0.015 s = 16.7 -> 16; a cost above the budget still reranks one; a free
    objective all 32."""
    from ellipgrasp.mesh.objectives import rerank_count

    assert rerank_count(32, 0.01, 0.5) == 16 and rerank_count(8, 0.01, 0.5) == 8
    assert rerank_count(32, 10.0, 0.5) == 1 and rerank_count(32, 0.0, 0.5) == 32


def test_refined_grasps_are_listed_by_exact_epsilon_force_closure_first_ties_as_picked():
    """40 picks with epsilons from a set of 4 values (many ties) and a third not force closure: the
    force-closure ones by decreasing epsilon, ties in picked order, then the others in picked order
    (Python's sorted is stable); other objectives keep the picked order."""
    from ellipgrasp.mesh.objectives import listing_order

    rng = np.random.default_rng(4)
    exact = rng.choice([0.1, 0.2, 0.3, 0.4], size=40)
    closure = rng.random(40) > 1 / 3
    expected = sorted(range(40), key=lambda k: (not closure[k], -exact[k] if closure[k] else 0.0))
    np.testing.assert_array_equal(listing_order("refined", closure, exact), expected)
    np.testing.assert_array_equal(listing_order("exact", closure, exact), np.arange(40))
