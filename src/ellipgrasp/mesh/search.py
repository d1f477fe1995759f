"""The planner's population search over index tuples into a :class:`~ellipgrasp.mesh.cloud.SurfaceCloud`:
initial candidates (random, antipodal, balanced), scoring by the early-rejection kernel, distinct and
niche selection, mutation, and the rounds with restarts."""

from __future__ import annotations

import time

import numpy as np
from scipy.spatial.distance import cdist

from ellipgrasp.grasp import Grasp
from ellipgrasp.mesh.cloud import SurfaceCloud
from ellipgrasp.methods.compiled import screening_scores


def initial_tuples(cloud: SurfaceCloud, pairs: np.ndarray, fingers: int, count: int, rng: np.random.Generator) -> np.ndarray:
    """(count, fingers) index tuples, a quarter each: random; built from antipodal pairs (when the
    cloud has at least 8); balanced, whose last contact is the cloud point with the unit normal
    wrench nearest minus the sum of the others' (normal forces that nearly cancel, in force and in
    torque, put the origin near the centre of the GWS ellipsoids); and opposed (:func:`opposed`)."""
    tuples = rng.integers(0, len(cloud), size=(count, fingers))
    quarter = count // 4
    if len(pairs) >= 8:
        need = fingers // 2
        chosen = pairs[rng.integers(0, len(pairs), size=(quarter, need))].reshape(quarter, 2 * need)
        tuples[quarter:2 * quarter, :2 * need] = chosen
    balanced_rows = slice(2 * quarter, 3 * quarter)
    tuples[balanced_rows] = balanced(cloud, tuples[balanced_rows], np.full(quarter, fingers - 1))
    tuples[3 * quarter:] = opposed(cloud, count - 3 * quarter, fingers, rng)
    return tuples


def opposed(cloud: SurfaceCloud, count: int, fingers: int, rng: np.random.Generator, samples: int = 16,
            cos_limit: float = 0.9) -> np.ndarray:
    """(count, fingers) index tuples whose contacts sit on two opposite sides, spread out: a random
    cloud point fixes a direction n; the others are drawn, alternately, among ``samples`` random
    cloud points whose normals lie within ``cos_limit`` of n or of -n, each the one farthest from the
    contacts chosen so far (a random point where no sample qualifies). Squeezing across a side with
    the contacts near its corners (a box's best grasps) is a basin random and antipodal candidates
    rarely reach."""
    out = np.empty((count, fingers), dtype=np.intp)
    out[:, 0] = rng.integers(0, len(cloud), size=count)
    direction = cloud.normals[out[:, 0]]
    rows = np.arange(count)
    for k in range(1, fingers):
        side = -1.0 if k % 2 else 1.0  # alternate: opposite side, same side, ...
        draw = rng.integers(0, len(cloud), size=(count, samples))
        facing = np.einsum("bsd,bd->bs", cloud.normals[draw], side * direction) >= cos_limit
        chosen = cloud.points[out[:, :k]]  # (count, k, 3)
        gaps = np.linalg.norm(cloud.points[draw][:, :, None] - chosen[:, None], axis=-1).min(axis=2)
        pick = np.argmax(np.where(facing, gaps, -1.0), axis=1)
        out[:, k] = np.where(facing.any(axis=1), draw[rows, pick], draw[:, 0])
    return out


def balanced(cloud: SurfaceCloud, tuples: np.ndarray, which: np.ndarray) -> np.ndarray:
    """Copies of ``tuples`` (B, m) whose contact ``which`` (B,) is replaced by the cloud point with
    the unit normal wrench nearest minus the sum of the other contacts' (a k-d tree query)."""
    out = tuples.copy()
    rows = np.arange(len(out))
    others = cloud.wrenches[out].sum(axis=1) - cloud.wrenches[out[rows, which]]
    out[rows, which] = cloud.wrench_tree.query(-others, eps=0.5)[1]  # approximate nearest: a heuristic move
    return out


class Scorer:
    """Scores index tuples: d_min by the ellipsoid method, -inf where two contacts are closer than
    ``min_distance``; counts the grasps it scored."""

    def __init__(self, obj, cloud, friction, max_force, cone, min_distance):
        self.obj, self.cloud, self.friction, self.max_force, self.cone = obj, cloud, friction, max_force, cone
        self.min_distance = min_distance
        self.count = 0

    def grasps(self, tuples: np.ndarray) -> Grasp:
        return Grasp(self.cloud.points[tuples], self.cloud.normals[tuples], self.friction, self.max_force, 0.0,
                     self.obj.torque_scale, self.obj.center)

    def __call__(self, tuples: np.ndarray, floor: float = -np.inf):
        """(B,) scores and (B,) verdicts; crowded grasps are not evaluated (score -inf), nor the
        rare ones the compiled kernel would leave to the slow reference (score -inf). Scores at or
        above ``floor`` are exact; below it, upper bounds of d_min (see ``screening_scores``)."""
        p = self.cloud.points[tuples]  # (B, m, 3)
        m = tuples.shape[1]
        crowded = np.zeros(len(tuples), dtype=bool)
        for i in range(m):
            for j in range(i + 1, m):
                d = p[:, i] - p[:, j]
                crowded |= np.einsum("bd,bd->b", d, d) < self.min_distance**2
        score = np.full(len(tuples), -np.inf)
        verdict = np.zeros(len(tuples), dtype=bool)
        room = np.flatnonzero(~crowded)
        if len(room):
            quality, fc = screening_scores(p[room], self.cloud.normals[tuples[room]], self.obj.center,
                                           self.obj.torque_scale, self.friction, self.max_force, self.cone,
                                           floor)
            score[room] = np.where(np.isnan(quality), -np.inf, quality)
            verdict[room] = fc
        self.count += len(room)
        return score, verdict


def distinct(tuples: np.ndarray, score: np.ndarray, keep: int, size: int) -> np.ndarray:
    """Indices of the ``keep`` best rows of ``tuples`` (B, m), indices below ``size``, with
    distinct contact sets."""
    order = np.argsort(-score, kind="stable")
    rows = np.sort(tuples[order], axis=1)
    m = rows.shape[1]
    if m * np.log2(max(size, 2)) < 62:  # one integer per contact set
        keys = rows @ (np.int64(size) ** np.arange(m, dtype=np.int64))
        _, first = np.unique(keys, return_index=True)
    else:
        _, first = np.unique(rows, axis=0, return_index=True)
    unique = order[np.sort(first)]
    return unique[:keep]


def mutate(parents: np.ndarray, cloud: SurfaceCloud, children: int, extent: float,
            rng: np.random.Generator, teleport: float = 0.1, balance: float = 0.4, pair: float = 0.2) -> np.ndarray:
    """(P * children, m) tuples: each child moves one contact (a third of them two) by a random
    step of 0.5 % to 20 % of ``extent`` (log-uniform) in space, snapped to the nearest cloud point,
    or (a ``teleport`` share of the moves) to anywhere on the cloud, so that small polishing steps
    and jumps across the object both happen every round; a ``balance`` share of the children then
    has one contact moved to where its normal wrench cancels the others' (:func:`balanced`), and a
    ``pair`` share has one contact moved anywhere and another one then balanced (a jump into
    another basin needs two contacts moved together)."""
    kids = np.repeat(parents, children, axis=0)
    B, m = kids.shape
    rows = np.arange(B)
    for moves in (0, 1):
        chosen = rows if moves == 0 else rows[rng.random(B) < 1.0 / 3.0]
        which = rng.integers(0, m, size=len(chosen))
        sigma = extent * 10.0 ** rng.uniform(-2.3, -0.7, size=(len(chosen), 1))
        target = cloud.points[kids[chosen, which]] + sigma * rng.normal(size=(len(chosen), 3))
        moved = cloud.tree.query(target)[1]
        jump = rng.random(len(chosen)) < teleport
        kids[chosen, which] = np.where(jump, rng.integers(0, len(cloud), size=len(chosen)), moved)
    rebalance = rows[rng.random(B) < balance]  # move a contact to where it balances the others
    kids[rebalance] = balanced(cloud, kids[rebalance], rng.integers(0, m, size=len(rebalance)))
    leap = rows[rng.random(B) < pair]
    i = rng.integers(0, m, size=len(leap))
    j = (i + rng.integers(1, m, size=len(leap))) % m
    kids[leap, i] = rng.integers(0, len(cloud), size=len(leap))
    kids[leap] = balanced(cloud, kids[leap], j)
    return kids


def niches(points: np.ndarray, keep: int, radius: float) -> list[int]:
    """Greedy picks from grasps ``points`` (N, m, 3), sorted best first, skipping a grasp whose
    every contact lies within ``radius`` of a contact of an earlier pick (a near copy); at most
    ``keep`` indices."""
    N, m = points.shape[:2]
    near = cdist(points.reshape(N * m, 3), points.reshape(N * m, 3), "sqeuclidean") <= radius**2
    near = near.reshape(N, m, N, m)
    touched = near[..., 0].copy()  # touched[j, a, i]: contact a of j near some contact of i
    for b in range(1, m):
        touched |= near[..., b]
    copy = touched[:, 0].copy()  # copy[j, i]: every contact of j near one of i's
    for a in range(1, m):
        copy &= touched[:, a]
    blocked = np.zeros(len(points), dtype=bool)
    picked: list[int] = []
    for i in range(len(points)):
        if blocked[i]:
            continue
        picked.append(i)
        if len(picked) == keep:
            break
        blocked |= copy[:, i]
    return picked


class Search:
    """The population search of :func:`plan_grasps` (one instance per plan, counting rounds and
    restarts over its runs)."""

    #: The clock the deadlines are read on (seconds); a test may give an instance one that ticks by rule.
    clock = staticmethod(time.perf_counter)

    def __init__(self, cloud, pairs, fingers, extent, rng, population, children, fresh, niche):
        self.cloud, self.pairs, self.fingers, self.extent, self.rng = cloud, pairs, fingers, extent, rng
        self.population, self.children, self.fresh, self.niche = population, children, fresh, niche
        self.rounds = self.restarts = 0

    def run(self, score, tuples, values, deadline, patience, candidates, hall_size, restart_cost=0.0, rounds=None):
        """Rounds until ``deadline`` (perf_counter seconds; a restart costs ``restart_cost`` seconds
        more than a round, and is skipped near the deadline), or exactly ``rounds`` rounds when given;
        after ``patience`` rounds without a
        0.1 % gain (None: never) the population's best go to a hall and it restarts from
        ``candidates`` new ones. Returns every kept tuple (hall and population) with its score."""
        hall_tuples, hall_values = tuples[:0], values[:0]
        last, stale, record, done = 0.0, 0, -np.inf, 0
        while True:
            now = self.clock()
            restart = patience is not None and stale >= patience
            if rounds is not None:
                if done >= rounds:
                    break
            elif now + 1.5 * last > deadline:  # the next round would end past the deadline
                break
            elif restart and now + 1.5 * last + restart_cost > deadline:  # no time to start anew: go on
                restart = False
            if restart:  # stuck in one basin: keep its best, start anew
                keep = distinct(tuples, values, hall_size, len(self.cloud))
                hall_tuples = np.concatenate([hall_tuples, tuples[keep]])
                hall_values = np.concatenate([hall_values, values[keep]])
                tuples = initial_tuples(self.cloud, self.pairs, self.fingers, candidates, self.rng)
                values, _ = score(tuples)
                stale, record = 0, -np.inf
                self.restarts += 1
            best = distinct(tuples, values, 4 * self.population, len(self.cloud))
            best = best[np.isfinite(values[best])]
            keep = np.array(niches(self.cloud.points[tuples[best]], self.population, self.niche), dtype=np.intp)
            tuples, values = tuples[best[keep]], values[best[keep]]
            fresh = initial_tuples(self.cloud, self.pairs, self.fingers, self.fresh, self.rng)  # keep exploring
            kids = np.concatenate([mutate(tuples, self.cloud, self.children, self.extent, self.rng), fresh])
            # a child below every parent cannot enter the next population: its bound is enough
            floor = float(values.min()) if len(values) == self.population else -np.inf
            kid_values, _ = score(kids, floor)
            tuples, values = np.concatenate([tuples, kids]), np.concatenate([values, kid_values])
            self.rounds += 1
            done += 1
            top_value = float(np.max(values)) if len(values) else -np.inf
            # a gain: the first finite record of a start, or 0.1 % above the record (-inf + inf is NaN)
            gained = top_value > record + 1e-3 * abs(record) if np.isfinite(record) else top_value > record
            stale = 0 if gained else stale + 1
            record = max(record, top_value)
            last = self.clock() - now
        return np.concatenate([hall_tuples, tuples]), np.concatenate([hall_values, values])
