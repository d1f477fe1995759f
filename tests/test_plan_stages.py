"""The fingertip planner's stages on their own: its options' normal forms, what the search stages are
handed (scorer, deadline, rounds, patience, hall size, restart cost) under a clock that reads known
values, and how the picked grasps are ranked."""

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


def test_options_keep_their_checked_forms_and_name_themselves():
    options = PlanOptions(seed=np.int64(3), fingers=np.int32(4), rounds=np.int64(2))
    assert type(options.seed) is int and type(options.fingers) is int and type(options.rounds) is int
    with pytest.raises(ValueError, match="^fingers must be an integer >= 2; got 1"):
        PlanOptions(fingers=1)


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
