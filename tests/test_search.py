"""The planner's population search, piece by piece, against brute force and closed forms: distinct and
niche selection, the balancing move, the initial candidates' blocks, the mutation's move laws
(shares and step sizes measured on a cloud whose points lie far apart), the scorer, and the rounds,
restarts and deadlines of :class:`Search` under a clock that ticks by rule."""

import numpy as np
import pytest
from scipy.spatial import cKDTree

from ellipgrasp import evaluate
from ellipgrasp.mesh import resolve_object
from ellipgrasp.mesh import search as search_module
from ellipgrasp.mesh.cloud import SurfaceCloud, antipodal_partners
from ellipgrasp.mesh.search import Scorer, Search, balanced, distinct, initial_tuples, mutate, niches
from ellipgrasp.methods.compiled import screening_scores


class SpyTree:
    """A k-d tree that records what it is asked; ``answer`` (None: the real nearest) replaces the
    indices it returns."""

    def __init__(self, points, answer=None):
        self.tree, self.answer, self.queries = cKDTree(points), answer, []

    def query(self, x, **kwargs):
        self.queries.append(np.array(x))
        distance, index = self.tree.query(x, **kwargs)
        return distance, (index if self.answer is None else np.full(len(x), self.answer))


def _cloud(points, normals=None, wrenches=None, point_tree=None, wrench_tree=None) -> SurfaceCloud:
    """A SurfaceCloud with the given fields (no object behind it)."""
    cloud = object.__new__(SurfaceCloud)
    cloud.points = np.asarray(points, dtype=float)
    cloud.normals = normals if normals is not None else np.tile([0.0, 0.0, 1.0], (len(points), 1))
    cloud.wrenches = wrenches if wrenches is not None else np.zeros((len(points), 6))
    cloud.depth = np.zeros(len(points))
    cloud.tree = point_tree if point_tree is not None else cKDTree(cloud.points)
    cloud.wrench_tree = wrench_tree if wrench_tree is not None else cKDTree(cloud.wrenches)
    return cloud


@pytest.fixture(scope="module")
def box_cloud():
    rng = np.random.default_rng(3)
    cloud = SurfaceCloud(resolve_object("box"), 300, rng)
    return cloud, antipodal_partners(cloud, 0.5, 20_000, rng)


# ------------------------------------------------------------------ distinct and niches


def _distinct_brute(tuples, score, keep):
    order = sorted(range(len(score)), key=lambda i: -score[i])  # Python's sort is stable
    seen, out = set(), []
    for i in order:
        key = tuple(sorted(tuples[i]))
        if key not in seen:
            seen.add(key)
            out.append(i)
    return out[:keep]


@pytest.mark.parametrize("m, size", [(3, 20), (8, 1024)])  # one integer key per set; 8 x 10 bits: rows compared
def test_distinct_keeps_the_first_best_row_of_each_contact_set(m, size):
    rng = np.random.default_rng(m)
    tuples = rng.integers(0, size if m == 3 else 12, size=(300, m))
    tuples[150:] = rng.permuted(tuples[:150], axis=1)  # the same sets in another order
    if m == 8:  # two sets whose packed keys would agree modulo 2**64 (they differ by 64 * 1024**7)
        tuples[0], tuples[1] = [0, 1, 2, 3, 4, 5, 6, 1000], [0, 1, 2, 3, 4, 5, 6, 936]
    score = rng.integers(0, 5, size=300).astype(float)  # many ties: the earlier row goes first
    for keep in (7, 1000):
        assert distinct(tuples, score, keep, size).tolist() == _distinct_brute(tuples, score, keep)


def _niches_brute(points, keep, radius):
    picked = []
    for j in range(len(points)):
        near = lambda i: all(min(np.sum((a - b) ** 2) for b in points[i]) <= radius**2 for a in points[j])
        if any(near(i) for i in picked):
            continue
        picked.append(j)
        if len(picked) == keep:
            break
    return picked


def test_niches_skip_near_copies_like_a_greedy_brute_force():
    """Lattice points 0.5 apart with radius 0.5: many contacts exactly at the radius (near: inclusive)."""
    rng = np.random.default_rng(1)
    points = 0.5 * rng.integers(0, 4, size=(60, 3, 3)).astype(float)
    for keep in (5, 100):
        assert niches(points, keep, 0.5) == _niches_brute(points, keep, 0.5)


# ------------------------------------------------------------------ balanced and the initial candidates


def _antipodal_sphere(couples, rng):
    """Unit points (2 couples, 3): p_i and p_{i + couples} = -p_i, random directions."""
    half = rng.normal(size=(couples, 3))
    half /= np.linalg.norm(half, axis=1, keepdims=True)
    return np.concatenate([half, -half])


def test_antipodal_partners_draw_every_point_with_its_partner():
    """20 antipodal couples on a sphere (normals to its centre), friction 0.05: every point is drawn,
    and only with its partner."""
    points = _antipodal_sphere(10, np.random.default_rng(1))
    pairs = antipodal_partners(_cloud(points, -points), 0.05, 20_000, np.random.default_rng(0))
    assert set(pairs.ravel().tolist()) == set(range(20)) and np.all(np.abs(pairs[:, 0] - pairs[:, 1]) == 10)


def test_balanced_contact_is_the_exact_antipode_where_one_cancels():
    """Points ±p on a sphere about the origin: a contact's unit wrench [n, 0] is cancelled exactly by
    its antipode's, so even an approximate nearest neighbour must return the antipode."""
    rng = np.random.default_rng(2)
    points = _antipodal_sphere(50, rng)
    normals = -points
    cloud = _cloud(points, normals, np.concatenate([normals, np.zeros((100, 3))], axis=1))
    tuples = np.stack([np.arange(100), rng.integers(0, 100, size=100)], axis=1)
    before = tuples.copy()
    out = balanced(cloud, tuples, np.ones(100, dtype=int))
    np.testing.assert_array_equal(out[:, 1], (np.arange(100) + 50) % 100)
    np.testing.assert_array_equal(out[:, 0], before[:, 0])
    np.testing.assert_array_equal(tuples, before)


def _balance_ratio(cloud, tuples, column):
    """How far the wrench at ``column`` is from cancelling the others', over the best any cloud point
    does (brute force; 1: the nearest)."""
    chosen = cloud.wrenches[tuples[np.arange(len(tuples)), column]]
    others = cloud.wrenches[tuples].sum(axis=1) - chosen
    got = np.linalg.norm(chosen + others, axis=1)
    best = np.linalg.norm(cloud.wrenches[None] + others[:, None], axis=2).min(axis=1)
    return got / np.maximum(best, 1e-300)


def test_balanced_contact_is_within_the_approximation_of_the_nearest(box_cloud):
    """The k-d tree query with eps = 0.5 returns a point at most 1.5 times as far as the nearest."""
    cloud, _ = box_cloud
    rng = np.random.default_rng(4)
    tuples = rng.integers(0, len(cloud), size=(500, 3))
    which = rng.integers(0, 3, size=500)
    out = balanced(cloud, tuples, which)
    assert np.all(_balance_ratio(cloud, out, which) <= 1.5 + 1e-12)
    others = np.arange(3) != which[:, None]
    np.testing.assert_array_equal(out[others], tuples[others])


@pytest.mark.parametrize("count", [400, 402])
def test_initial_candidates_come_in_four_blocks(box_cloud, count):
    """A quarter each: random (every cloud point drawn), antipodal pairs (each couple of columns a
    pair, every pair used), balanced (the last contact within 1.5 of the best cancellation) and
    opposed (the second contact faces the first one's opposite side)."""
    cloud, pairs = box_cloud
    small = _cloud(cloud.points[:40], cloud.normals[:40], cloud.wrenches[:40])
    eight = np.stack([np.arange(8), np.arange(8) + 20], axis=1)  # exactly the 8 pairs that turn the block on
    tuples = initial_tuples(small, eight, 4, count, np.random.default_rng(6))
    q = count // 4
    assert tuples.shape == (count, 4) and tuples.min() >= 0 and tuples.max() < 40
    assert set(tuples[:q].ravel()) == set(range(40))
    as_pairs = {tuple(p) for p in eight}
    couples = [tuple(c) for c in tuples[q:2 * q].reshape(-1, 2)]
    assert set(couples) == as_pairs
    assert np.all(_balance_ratio(small, tuples[2 * q:3 * q], np.full(q, 3)) <= 1.5 + 1e-12)
    assert np.mean(_balance_ratio(small, tuples[3 * q:], np.full(count - 3 * q, 3)) <= 1.5 + 1e-12) < 0.5
    full = initial_tuples(cloud, pairs, 4, count, np.random.default_rng(6))
    facing = np.einsum("bd,bd->b", cloud.normals[full[:, 1]], cloud.normals[full[:, 0]])
    assert np.mean(facing[3 * q:] <= -0.9) > 0.9 and np.mean(facing[2 * q:3 * q] <= -0.9) < 0.6
    seven = initial_tuples(small, eight[:7], 4, count, np.random.default_rng(6))  # too few pairs: random
    assert sum(tuple(c) in as_pairs for c in seven[q:2 * q].reshape(-1, 2)) < q // 4


# ------------------------------------------------------------------ the mutation's moves


def _far_cloud(answer=None):
    """1,000 points 1,000 apart (a 10 x 10 x 10 grid) and a sentinel point far away: a step of at
    most 20 % of an extent of 1 times a Gaussian snaps back to where it started."""
    grid = 1000.0 * np.stack(np.meshgrid(*[np.arange(10)] * 3, indexing="ij"), axis=-1).reshape(-1, 3)
    points = np.concatenate([grid, [[1e7, 1e7, 1e7]]])
    return _cloud(points, point_tree=SpyTree(points), wrench_tree=SpyTree(np.zeros((len(points), 6)), answer))


def _parents(count=400, m=3, seed=0):
    rng = np.random.default_rng(seed)
    return np.stack([rng.choice(1000, size=m, replace=False) for _ in range(count)])


def test_every_child_moves_one_contact_and_a_third_a_second_by_a_log_uniform_gaussian_step():
    """Step s = sigma z, z standard normal in 3-D, log10(sigma) uniform on [-2.3, -0.7]: log10 |s|
    has mean -1.5 + E log10 |z| = -1.5 + (psi(3/2) + ln 2) / (2 ln 10) = -1.34156 and variance
    1.6^2 / 12 + psi'(3/2) / (4 ln^2 10) = 0.25741; directions are isotropic; the moved contact is
    any of the m with equal odds."""
    cloud = _far_cloud()
    parents = _parents()
    kids = mutate(parents, cloud, 100, 1.0, np.random.default_rng(1), teleport=0.0, balance=0.0, pair=0.0)
    B = 40_000
    np.testing.assert_array_equal(kids, np.repeat(parents, 100, axis=0))
    first, second = cloud.tree.queries
    assert len(first) == B and abs(len(second) / B - 1 / 3) < 0.01
    start = cloud.tree.tree.query(first)[1]
    column = np.argmax(kids == start[:, None], axis=1)
    assert np.all(kids[np.arange(B), column] == start)
    np.testing.assert_allclose(np.bincount(column, minlength=3) / B, 1 / 3, atol=0.01)
    steps = np.concatenate([first - cloud.points[start], second - cloud.points[cloud.tree.tree.query(second)[1]]])
    size = np.log10(np.linalg.norm(steps, axis=1))
    assert abs(size.mean() + 1.34156) < 0.012 and abs(size.std() - np.sqrt(0.25741)) < 0.01
    unit = steps / np.linalg.norm(steps, axis=1, keepdims=True)
    assert np.all(np.abs(unit.mean(axis=0)) < 0.015) and abs(np.mean(unit[:, 0] * unit[:, 1])) < 0.01


def test_teleports_go_anywhere_on_the_cloud_with_their_share():
    """Jumps land on uniformly drawn points; a child is left unchanged when none of its moves jumps:
    2/3 (1 - t) + 1/3 (1 - t)^2 of them (0.87 at the default t = 0.1, 5/12 at t = 0.5)."""
    parents = _parents()
    B = 40_000
    every = mutate(parents, _far_cloud(), 100, 1.0, np.random.default_rng(2), teleport=1.0, balance=0.0, pair=0.0)
    changed = every != np.repeat(parents, 100, axis=0)
    np.testing.assert_allclose(np.bincount(changed.sum(axis=1), minlength=4)[1:3] / B, [7 / 9, 2 / 9], atol=0.01)
    landed = every[changed]
    assert set(landed.tolist()) == set(range(1001))  # 53,000 jumps: each of 1,001 points about 53 times
    for teleport, unchanged in ((0.5, 5 / 12), (None, 0.87)):
        options = {} if teleport is None else {"teleport": teleport}
        kids = mutate(parents, _far_cloud(), 100, 1.0, np.random.default_rng(3), balance=0.0, pair=0.0, **options)
        assert abs(np.mean(np.all(kids == np.repeat(parents, 100, axis=0), axis=1)) - unchanged) < 0.01


def test_a_share_of_children_balances_one_contact_and_a_share_leaps_two():
    """With the balancing query answered by a sentinel point: 40 % of the children (the default
    share) get it, at a uniformly drawn column. Leaps: 20 %, one contact drawn anywhere and another
    (any other column with equal odds) balanced."""
    parents = _parents()
    B = 40_000
    same = np.repeat(parents, 100, axis=0)
    kids = mutate(parents, _far_cloud(answer=1000), 100, 1.0, np.random.default_rng(4), teleport=0.0, pair=0.0)
    sentinel = kids == 1000
    assert set(sentinel.sum(axis=1).tolist()) == {0, 1} and abs(sentinel.any(axis=1).mean() - 0.4) < 0.01
    columns = np.argmax(sentinel[sentinel.any(axis=1)], axis=1)
    np.testing.assert_allclose(np.bincount(columns, minlength=3) / len(columns), 1 / 3, atol=0.015)
    kids = mutate(parents, _far_cloud(answer=1000), 100, 1.0, np.random.default_rng(5), teleport=0.0, balance=0.0)
    leapt = np.flatnonzero((kids == 1000).any(axis=1))
    assert abs(len(leapt) / B - 0.2) < 0.01
    moved = (kids[leapt] != same[leapt]) & (kids[leapt] != 1000)
    assert np.mean(moved.sum(axis=1) == 1) > 0.99  # a draw equal to the old point: 1 in 1,001
    rows = np.flatnonzero(moved.sum(axis=1) == 1)
    i, j = np.argmax(moved[rows], axis=1), np.argmax(kids[leapt[rows]] == 1000, axis=1)
    np.testing.assert_allclose(np.bincount((j - i) % 3, minlength=3) / len(rows), [0, 0.5, 0.5], atol=0.02)
    np.testing.assert_allclose(np.bincount(i, minlength=3) / len(rows), 1 / 3, atol=0.02)
    drawn = kids[leapt[rows], i]
    assert 0 in drawn and len(set(drawn.tolist())) > 950  # 8,000 draws over 1,001 points


# ------------------------------------------------------------------ the scorer


def test_scorer_refuses_crowded_contacts_and_scores_the_rest_as_evaluate_does():
    obj = resolve_object("cone")
    base = SurfaceCloud(obj, 200, np.random.default_rng(7))
    points = base.points.copy()
    md = 2.0**-6  # dyadic: the squared distances below are exact
    points[:3] = [[2 * md, 0.0, 0.0], [3 * md, 0.0, 0.0], [2 * md, 0.75 * md, 0.0]]  # md and 0.75 md apart
    cloud = _cloud(points, base.normals)
    scorer = Scorer(obj, cloud, 1.0, 2.0, "paper", md)
    assert scorer.count == 0
    rng = np.random.default_rng(8)
    free = rng.integers(3, 200, size=(400, 3))
    crowded_rows = np.array([[2, 0, 50], [50, 2, 0], [2, 50, 0]])  # the close pair as (0, 1), (1, 2), (0, 2)
    tuples = np.concatenate([free, [[0, 1, 60], [60, 0, 1]], crowded_rows])
    near = np.array([min(np.linalg.norm(points[t[a]] - points[t[b]]) for a in range(3) for b in range(a)) < md
                     for t in tuples])
    assert near[-3:].all() and not near[-5:-3].any()
    score, verdict = scorer(tuples)
    assert verdict.dtype == bool and scorer.count == int(np.sum(~near))
    assert np.all(score[near] == -np.inf) and not verdict[near].any()
    grasps = scorer.grasps(tuples[~near])
    assert grasps.min_force.max() == 0 and np.all(grasps.max_force == 2.0) and np.all(grasps.friction == 1.0)
    np.testing.assert_array_equal(grasps.center, np.broadcast_to(obj.center, grasps.center.shape))
    assert np.all(grasps.torque_scale == obj.torque_scale)
    expected = evaluate(grasps, "ellipsoid", early_rejection=True)
    np.testing.assert_allclose(score[~near], expected.quality, rtol=1e-12, atol=1e-15)
    np.testing.assert_array_equal(verdict[~near], expected.force_closure)
    floor = float(np.median(score[verdict]))  # below it, force-closure grasps may get an upper bound instead
    bounded, _ = scorer(tuples, floor)
    assert np.all(bounded >= score) and np.any(bounded > score) and np.all(bounded[score >= floor] == score[score >= floor])
    direct, _ = screening_scores(points[tuples[~near]], base.normals[tuples[~near]], obj.center, obj.torque_scale,
                                 1.0, 2.0, "paper", floor)
    np.testing.assert_array_equal(bounded[~near], direct)
    assert scorer.count == 2 * int(np.sum(~near))


def test_scorer_gives_minus_infinity_where_the_kernel_leaves_a_grasp(monkeypatch):
    obj = resolve_object("box")
    cloud = SurfaceCloud(obj, 100, np.random.default_rng(9))
    scorer = Scorer(obj, cloud, 0.5, 1.0, "paper", 0.0)

    def kernel(points, *args):
        return np.where(np.arange(len(points)) % 2, 0.25, np.nan), np.arange(len(points)) % 2 == 1

    monkeypatch.setattr(search_module, "screening_scores", kernel)
    score, verdict = scorer(np.random.default_rng(0).integers(0, 100, size=(6, 3)))
    np.testing.assert_array_equal(score, [-np.inf, 0.25] * 3)
    np.testing.assert_array_equal(verdict, [False, True] * 3)


# ------------------------------------------------------------------ rounds, restarts, deadlines


class RecordingScore:
    """A stand-in for the scorer: a fixed value per contact set (0 everywhere when ``flat``), its
    calls recorded as (rows, floor)."""

    def __init__(self, flat=False):
        self.flat, self.calls, self.scored = flat, [], []

    def value(self, tuples):
        keys = np.sort(tuples, axis=1) @ np.array([1.0, 0.37, 0.11, 0.05][:tuples.shape[1]])
        return np.zeros(len(tuples)) if self.flat else np.sin(keys)

    def __call__(self, tuples, floor=-np.inf):
        self.calls.append((len(tuples), floor))
        values = self.value(tuples)
        self.scored.append(values)
        return values, values > 0


class TickingClock:
    """Reads 0, 1, 2, ... seconds, one tick per reading."""

    def __init__(self):
        self.now = -1.0

    def __call__(self):
        self.now += 1.0
        return self.now


CANDIDATES = 50  # a restart's batch; a round's batch is at most 4 x 3 + 5 = 17


def _search(box_cloud, clock=None):
    cloud, pairs = box_cloud
    search = Search(cloud, pairs, 3, 1.0, np.random.default_rng(11), population=4, children=3, fresh=5, niche=1e-9)
    if clock is not None:
        search.clock = clock
    return search


def _start(search, score):
    tuples = initial_tuples(search.cloud, search.pairs, 3, CANDIDATES, search.rng)
    return tuples, score(tuples)[0]


def _pattern(score):
    """The calls after the first: R for a restart's candidates, K for a round's children."""
    return "".join("R" if rows == CANDIDATES else "K" for rows, _ in score.calls[1:])


def test_fixed_rounds_keep_the_best_and_pass_the_population_floor(box_cloud):
    search = _search(box_cloud)
    score = RecordingScore()
    tuples, values = search.run(score, *_start(search, score), np.inf, None, CANDIDATES, 8, rounds=6)
    assert search.rounds == 6 and search.restarts == 0 and _pattern(score) == "KKKKKK"
    np.testing.assert_array_equal(values, score.value(tuples))
    assert values.max() == max(v.max() for v in score.scored)  # the best scored tuple is never dropped
    last_rows, last_floor = score.calls[-1]
    kept = (last_rows - 5) // 3
    assert len(tuples) == kept + last_rows and kept <= 4
    assert last_floor == (values[:kept].min() if kept == 4 else -np.inf) and last_floor > -np.inf
    for rows, floor in score.calls[1:]:
        assert (rows == 17) == (floor > -np.inf)
    search.run(score, tuples, values, np.inf, None, CANDIDATES, 8, rounds=2)
    assert search.rounds == 8
    assert len(search.run(score, tuples, values, np.inf, None, CANDIDATES, 8, rounds=0)[0]) == len(tuples)


@pytest.mark.parametrize("patience, pattern", [(2, "KKKRKKKRKKKRK"), (1, "KKRKKRKKRKKRKK"), (0, "RK" * 5)])
def test_a_stale_population_restarts_after_patience_rounds_and_its_best_go_to_the_hall(box_cloud, patience, pattern):
    """Flat scores never gain after the first round (the record starts at minus infinity): a restart
    comes once ``patience`` rounds have passed without a gain."""
    search = _search(box_cloud)
    score = RecordingScore(flat=True)
    rounds = pattern.count("K")
    tuples, values = search.run(score, *_start(search, score), np.inf, patience, CANDIDATES, 6, rounds=rounds)
    assert _pattern(score) == pattern and search.restarts == pattern.count("R") and search.rounds == rounds
    last_rows = score.calls[-1][0]
    assert len(tuples) == 6 * search.restarts + (last_rows - 5) // 3 + last_rows


def test_restarts_keep_the_best_ever_in_the_hall(box_cloud):
    search = _search(box_cloud)
    score = RecordingScore()
    tuples, values = search.run(score, *_start(search, score), np.inf, 0, CANDIDATES, 3, rounds=5)
    assert search.restarts == 5 and _pattern(score) == "RK" * 5
    np.testing.assert_array_equal(values, score.value(tuples))
    assert values.max() == max(v.max() for v in score.scored)
    assert len(tuples) == 3 * 5 + (score.calls[-1][0] - 5) // 3 + score.calls[-1][0]


@pytest.mark.parametrize("deadline, rounds", [(9.5, 5), (1.0, 1), (-1.0, 0)])
def test_rounds_stop_before_one_would_end_past_the_deadline(box_cloud, deadline, rounds):
    """Each round reads the clock twice (one tick each): round r starts at 2 (r - 1) and lasts 1;
    the next runs while its start plus 1.5 times the last round's length is not past the deadline
    (the first round counts a length of 0)."""
    search = _search(box_cloud, TickingClock())
    score = RecordingScore()
    tuples, values = search.run(score, *_start(search, score), deadline, None, CANDIDATES, 8)
    assert search.rounds == rounds and len(score.calls) == 1 + rounds and len(tuples) == len(values)


@pytest.mark.parametrize("restart_cost, restarts", [(2.0, 4), (None, 5)])
def test_a_restart_is_skipped_when_it_would_end_past_the_deadline(box_cloud, restart_cost, restarts):
    """Patience 0 asks for a restart every round; round r starts at 2 (r - 1), and a restart also
    needs 1.5 + ``restart_cost`` (default 0) seconds before the deadline 9.5."""
    search = _search(box_cloud, TickingClock())
    score = RecordingScore()
    options = {} if restart_cost is None else {"restart_cost": restart_cost}
    search.run(score, *_start(search, score), 9.5, 0, CANDIDATES, 3, **options)
    assert search.rounds == 5 and search.restarts == restarts
    assert _pattern(score) == "RK" * restarts + "K" * (5 - restarts)


class DriftingScore(RecordingScore):
    """Every tuple gets the same value, ``start`` times ``factor`` to the power of the call number
    (minus infinity when ``start`` is)."""

    def __init__(self, start, factor):
        super().__init__()
        self.start, self.factor = start, factor

    def value(self, tuples):
        return np.full(len(tuples), self.start * self.factor ** len(self.calls))


@pytest.mark.parametrize("start, factor, pattern", [(1.0, 1.0 + 1e-5, "KKKRKKKRKK"),  # rises under 0.1 %: stale
                                                    (1.0, 1.02, "K" * 8),  # 2 % a round: a gain every round
                                                    (-np.inf, 1.0, "KKRKKRKKRKK")])  # no finite value: stale
def test_a_gain_is_a_rise_of_more_than_a_thousandth(box_cloud, start, factor, pattern):
    search = _search(box_cloud)
    score = DriftingScore(start, factor)
    search.run(score, *_start(search, score), np.inf, 2, CANDIDATES, 3, rounds=pattern.count("K"))
    assert _pattern(score) == pattern


def test_a_population_short_of_its_size_passes_no_floor(box_cloud):
    cloud, pairs = box_cloud
    search = Search(cloud, pairs, 3, 1.0, np.random.default_rng(12), population=1000, children=3, fresh=5, niche=1e-9)
    score = RecordingScore()
    search.run(score, *_start(search, score), np.inf, None, CANDIDATES, 8, rounds=3)
    assert [floor for _, floor in score.calls] == [-np.inf] * 4


def test_opposed_candidates_start_anywhere_and_draw_from_the_whole_cloud(box_cloud):
    """The first contacts are drawn per row from every cloud point, and so are the samples the
    others come from (point 0 included)."""
    cloud, _ = box_cloud
    small = _cloud(cloud.points[:40], cloud.normals[:40], cloud.wrenches[:40])
    out = search_module.opposed(small, 2000, 3, np.random.default_rng(13))
    assert set(out[:, 0].tolist()) == set(range(40)) and set(out[:, 1:].ravel().tolist()) == set(range(40))
