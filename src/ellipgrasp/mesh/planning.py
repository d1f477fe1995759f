"""Grasp planning on a mesh: many candidates scored by the batched ellipsoid method, then local
refinement that moves contacts over the surface to raise d_min, within a time budget.

The surface is represented by a cloud of area-weighted points with interpolated inward normals
(:func:`ellipgrasp.sampling.surface_contacts`) in a k-d tree, by default only those within 1 % of
the object's size of its convex hull (where fingertips reach, and where every contact of the best
bunny grasps found lies: contacts far out have long lever arms); a grasp is m indices into the
cloud. Candidates are random m-tuples, antipodal-style tuples (pairs whose
normals oppose within the friction cone) and balanced tuples (the last contact's normal wrench
nearly cancels the others'). Refinement is a population search: the best distinct
grasps each spawn children that move one or two contacts by random steps of many sizes (snapped to
the cloud) or move one contact anywhere and another to balance the rest, scored in one batch per
round by the early-rejection kernel (:func:`ellipgrasp.methods.ellipsoid.screening_scores`), so a
non-force-closure grasp climbs by its rejection margin and a force-closure one by its d_min.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np
from scipy.spatial import cKDTree
from scipy.spatial.distance import cdist

from ellipgrasp._validate import require_positive_float, require_positive_int, require_seed
from ellipgrasp.grasp import Grasp
from ellipgrasp.mesh.objects import MeshObject
from ellipgrasp.methods.compiled import screening_scores
from ellipgrasp.methods.ellipsoid import evaluate_ellipsoid
from ellipgrasp.mesh.sampling import in_both_cones, surface_contacts


@dataclass(frozen=True)
class PlannedGrasp:
    """One planned grasp: ``grasp`` (a single Grasp, m contacts), the ellipsoid verdict and quality
    (d_min, wrench units) and, when checked, the polyhedral epsilon (qhull, ``sides``-sided cones)."""

    grasp: Grasp
    force_closure: bool
    quality: float
    polyhedral_epsilon: float | None = None

    def to_dict(self) -> dict:
        """The JSON form: points, normals, verdict, quality, polyhedral_epsilon (and the settings
        ``ellipgrasp evaluate`` and ``show`` need)."""
        g = self.grasp
        return {"points": g.points.tolist(), "normals": g.normals.tolist(), "force_closure": bool(self.force_closure),
                "quality": float(self.quality),
                "polyhedral_epsilon": None if self.polyhedral_epsilon is None else float(self.polyhedral_epsilon),
                "friction": float(g.friction[0]), "max_force": float(g.max_force[0]),
                "torque_scale": float(g.torque_scale), "center": g.center.tolist()}


@dataclass(frozen=True)
class PlanResult:
    """Top grasps (best first) and what the search did: grasps scored, rounds, seconds (search
    only) and check_seconds (the polyhedral check)."""

    grasps: list[PlannedGrasp]
    evaluated: int
    rounds: int
    seconds: float
    check_seconds: float = 0.0
    settings: dict = field(default_factory=dict)


class SurfaceCloud:
    """Surface points (N, 3), inward normals (N, 3), a k-d tree of the points (``tree``), each
    point's unit normal wrench ``[n, torque_scale (p - center) x n]`` (N, 6) and a k-d tree of those
    (``wrench_tree``); ``depth`` (N,) is each point's distance inside the object's convex hull."""

    def __init__(self, obj: MeshObject, size: int, rng: np.random.Generator, reach: float | None = None):
        """``size`` points; with ``reach`` (length units) only points at most that deep inside the
        hull, drawn until there are ``size`` of them or 16 x ``size`` points have been drawn (a
        band that holds less than a 16th of the surface gives fewer points)."""
        points, normals = surface_contacts(obj, size, rng)
        depth = hull_depth(obj, points)
        if reach is not None:
            limit = reach + 1e-9 * float(np.max(obj.mesh.extents))  # points on the hull, to rounding
            parts, found, drawn = [(points, normals, depth)], int(np.sum(depth <= limit)), size
            while found < size and drawn < 16 * size:
                share = max(found, 1) / drawn
                more = int(min(16 * size - drawn, 1.1 * (size - found) / share)) + 1
                p, n = surface_contacts(obj, more, rng)
                d = hull_depth(obj, p)
                parts.append((p, n, d))
                found, drawn = found + int(np.sum(d <= limit)), drawn + more
            points, normals, depth = (np.concatenate(arrays) for arrays in zip(*parts))
            keep = np.flatnonzero(depth <= limit)[:size]
            points, normals, depth = points[keep], normals[keep], depth[keep]
        self.points, self.normals, self.depth = points, normals, depth
        self.tree = cKDTree(self.points)
        arm = self.points - obj.center
        self.wrenches = np.concatenate([self.normals, obj.torque_scale * np.cross(arm, self.normals)], axis=1)
        self.wrench_tree = cKDTree(self.wrenches)

    def __len__(self) -> int:
        return len(self.points)


def hull_depth(obj: MeshObject, points: np.ndarray) -> np.ndarray:
    """(N,) distance of each point (N, 3) inside the convex hull of ``obj``'s vertices to the
    hull's boundary (length units; 0 on the hull: the nearest facet plane)."""
    hull = obj.mesh.convex_hull
    normals, offsets = hull.face_normals, np.einsum("fd,fd->f", hull.face_normals, hull.triangles[:, 0])
    depth = np.full(len(points), np.inf)
    for lo in range(0, len(points), 4096):
        chunk = points[lo:lo + 4096]
        depth[lo:lo + 4096] = np.min(offsets - chunk @ normals.T, axis=1)
    return depth


def antipodal_partners(cloud: SurfaceCloud, friction: float, trials: int, rng: np.random.Generator) -> np.ndarray:
    """(k, 2) cloud-index pairs whose connecting line lies in both friction cones.

    ``trials`` random pairs of cloud points are tested by :func:`ellipgrasp.sampling.in_both_cones`.
    The cost does not grow with the mesh (no ray casting; for the
    first exit of the normal's ray see :func:`ellipgrasp.sampling.antipodal_pairs`).
    """
    pairs = rng.integers(0, len(cloud), size=(int(trials), 2))
    p, n = cloud.points[pairs], cloud.normals[pairs]
    return pairs[in_both_cones(p[:, 0], n[:, 0], p[:, 1], n[:, 1], friction)]


def _initial(cloud: SurfaceCloud, pairs: np.ndarray, fingers: int, count: int, rng: np.random.Generator) -> np.ndarray:
    """(count, fingers) index tuples, a third each: random; built from antipodal pairs (when the
    cloud has at least 8); and balanced, whose last contact is the cloud point with the unit normal
    wrench nearest minus the sum of the others' (normal forces that nearly cancel, in force and in
    torque, put the origin near the centre of the GWS ellipsoids)."""
    tuples = rng.integers(0, len(cloud), size=(count, fingers))
    third = count // 3
    if len(pairs) >= 8:
        need = fingers // 2
        chosen = pairs[rng.integers(0, len(pairs), size=(2 * third, need))].reshape(2 * third, 2 * need)
        tuples[third:3 * third, :2 * need] = chosen
    tuples[2 * third:3 * third] = _balance(cloud, tuples[2 * third:3 * third], np.full(third, fingers - 1))
    return tuples


def _balance(cloud: SurfaceCloud, tuples: np.ndarray, which: np.ndarray) -> np.ndarray:
    """Copies of ``tuples`` (B, m) whose contact ``which`` (B,) is replaced by the cloud point with
    the unit normal wrench nearest minus the sum of the other contacts' (a k-d tree query)."""
    out = tuples.copy()
    rows = np.arange(len(out))
    others = cloud.wrenches[out].sum(axis=1) - cloud.wrenches[out[rows, which]]
    out[rows, which] = cloud.wrench_tree.query(-others, eps=0.5)[1]  # approximate nearest: a heuristic move
    return out


class _Scorer:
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


def _distinct(tuples: np.ndarray, score: np.ndarray, keep: int, size: int) -> np.ndarray:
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


def _mutate(parents: np.ndarray, cloud: SurfaceCloud, children: int, extent: float,
            rng: np.random.Generator, teleport: float = 0.1, balance: float = 0.4, pair: float = 0.2) -> np.ndarray:
    """(P * children, m) tuples: each child moves one contact (a third of them two) by a random
    step of 0.5 % to 20 % of ``extent`` (log-uniform) in space, snapped to the nearest cloud point,
    or (a ``teleport`` share of the moves) to anywhere on the cloud, so that small polishing steps
    and jumps across the object both happen every round; a ``balance`` share of the children then
    has one contact moved to where its normal wrench cancels the others' (:func:`_balance`), and a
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
    kids[rebalance] = _balance(cloud, kids[rebalance], rng.integers(0, m, size=len(rebalance)))
    leap = rows[rng.random(B) < pair]
    i = rng.integers(0, m, size=len(leap))
    j = (i + rng.integers(1, m, size=len(leap))) % m
    kids[leap, i] = rng.integers(0, len(cloud), size=len(leap))
    kids[leap] = _balance(cloud, kids[leap], j)
    return kids


def _niches(points: np.ndarray, keep: int, radius: float) -> list[int]:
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


def _load_kernels(fingers: int, cones: list) -> None:
    """Run the early-rejection kernels once on small and parallel-sized batches (a fresh process
    loads them from numba's cache, 0.3-0.5 s, or compiles them), so the search budget is search."""
    rng = np.random.default_rng(0)
    for size in (1, 512):
        p = rng.normal(size=(size, fingers, 3))
        p /= np.linalg.norm(p, axis=-1, keepdims=True)
        g = Grasp(p, -p, 0.5, 1.0)
        for model in cones:
            evaluate_ellipsoid(g, model, early_rejection=True)


#: Seconds the search leaves of the budget for picking and evaluating the top grasps (about 3 ms).
_FINAL_SECONDS = 0.006


class _Search:
    """The population search of :func:`plan_grasps` (one instance per plan, counting rounds and
    restarts over its runs)."""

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
            now = time.perf_counter()
            restart = patience is not None and stale >= patience
            if rounds is not None:
                if done >= rounds:
                    break
            elif now + 1.5 * last > deadline:  # the next round would end past the deadline
                break
            elif restart and now + 1.5 * last + restart_cost > deadline:  # no time to start anew: go on
                restart = False
            if restart:  # stuck in one basin: keep its best, start anew
                keep = _distinct(tuples, values, hall_size, len(self.cloud))
                hall_tuples = np.concatenate([hall_tuples, tuples[keep]])
                hall_values = np.concatenate([hall_values, values[keep]])
                tuples = _initial(self.cloud, self.pairs, self.fingers, candidates, self.rng)
                values, _ = score(tuples)
                stale, record = 0, -np.inf
                self.restarts += 1
            best = _distinct(tuples, values, 4 * self.population, len(self.cloud))
            best = best[np.isfinite(values[best])]
            keep = np.array(_niches(self.cloud.points[tuples[best]], self.population, self.niche), dtype=np.intp)
            tuples, values = tuples[best[keep]], values[best[keep]]
            fresh = _initial(self.cloud, self.pairs, self.fingers, self.fresh, self.rng)  # keep exploring
            kids = np.concatenate([_mutate(tuples, self.cloud, self.children, self.extent, self.rng), fresh])
            # a child below every parent cannot enter the next population: its bound is enough
            floor = float(values.min()) if len(values) == self.population else -np.inf
            kid_values, _ = score(kids, floor)
            tuples, values = np.concatenate([tuples, kids]), np.concatenate([values, kid_values])
            self.rounds += 1
            done += 1
            top_value = float(np.max(values)) if len(values) else -np.inf
            stale = 0 if top_value > record + 1e-3 * abs(record) else stale + 1
            record = max(record, top_value)
            last = time.perf_counter() - now
        return np.concatenate([hall_tuples, tuples]), np.concatenate([hall_values, values])


def plan_grasps(
    obj: MeshObject,
    fingers: int = 4,
    top: int = 5,
    time_budget: float = 0.5,
    friction: float = 0.5,
    max_force: float = 5.0,
    cone="paper",
    seed: int | None = 0,
    cloud_size: int = 3000,
    candidates: int = 6000,
    population: int = 48,
    children: int = 24,
    fresh_candidates: int = 128,
    patience: int = 40,
    screen: str | None = None,
    screen_share: float = 0.7,
    min_distance: float | None = None,
    reach: float | None = 0.01,
    rounds: int | None = None,
    check: bool = True,
    sides: int = 6,
) -> PlanResult:
    """The best ``top`` grasps of ``obj`` found within ``time_budget`` seconds.

    Parameters
    ----------
    obj : MeshObject (see :func:`ellipgrasp.mesh.load_mesh`).
    fingers : contacts per grasp (m >= 2).
    top : how many grasps to return (at most), best first, force closure first; two returned grasps
        differ by at least one contact farther than ``min_distance`` from all of the other's.
    time_budget : seconds for sampling, scoring and refinement (the polyhedral check is extra).
    friction, max_force : the contacts' friction coefficient and max normal force [N].
    cone : the ellipsoid cone model scored with (``"paper"`` by default).
    cloud_size : surface points the contacts move over (a coarser cloud is searched faster, a
        finer one resolves the optimum better; 3,000 suits 0.5 s); candidates : the first batch of random,
        antipodal-style and balanced grasps; population, children, fresh_candidates : the
        refinement's parents per round (no two near copies), children per parent and new candidates
        per round;
        patience : rounds without a 0.1 % gain after which the population's best are kept aside and
        the search restarts from new candidates (long budgets explore many basins).
    screen, screen_share : optionally, the first ``screen_share`` of the budget scores with a
        cheaper cone model (``"single"``: 16 times fewer combinations at 4 contacts); then the best
        screened grasps are scored and refined with ``cone``, without restarts. Off by default: on
        the bunny it made 0.5-s searches steadier, but it misses the basins the one-ellipsoid model
        rates low, and on the torus, box and cone it found worse grasps (benchmarks/plan_budget.py).
    min_distance : smallest distance between two contacts of a grasp (fingertips need room),
        length units; default 5 % of the largest extent of the mesh.
    reach : contacts lie within ``reach`` x the largest extent of the convex hull of the mesh
        (fingertips touch the outside of the object; on the bunny the best grasps found lie within
        1 %, and searching only there finds them within 0.5 s); None: anywhere on the surface.
    rounds : run exactly this many refinement rounds instead of stopping at the time budget (which
        is then ignored): the same seed then gives the same grasps on any machine (a time-budgeted
        plan depends on how many rounds the machine fits in); with ``screen``, ``screen_share`` of
        them screened.
    check : also compute the polyhedral (qhull) epsilon of the returned grasps, with ``sides``.

    Returns
    -------
    PlanResult.
    """
    screen_name = screen
    seed = require_seed(seed, allow_none=True)
    fingers = require_positive_int(fingers, "fingers", minimum=2)
    top = require_positive_int(top, "top")
    cloud_size = require_positive_int(cloud_size, "cloud_size", minimum=fingers + 1)
    candidates = require_positive_int(candidates, "candidates", minimum=3)
    population = require_positive_int(population, "population")
    children = require_positive_int(children, "children")
    fresh_candidates = require_positive_int(fresh_candidates, "fresh_candidates", minimum=3)
    patience = require_positive_int(patience, "patience")
    if rounds is not None:
        rounds = require_positive_int(rounds, "rounds")
    if not 0.0 < screen_share <= 1.0:
        raise ValueError(f"screen_share must be in (0, 1]; got {screen_share!r}.")
    time_budget = require_positive_float(time_budget, "time_budget", "number of seconds")
    friction = require_positive_float(friction, "friction")
    max_force = require_positive_float(max_force, "max_force")
    extent = float(np.max(obj.mesh.extents))
    min_distance = 0.05 * extent if min_distance is None else float(min_distance)
    if not min_distance >= 0.0:
        raise ValueError(f"min_distance must be >= 0; got {min_distance!r}.")
    if reach is not None and not float(reach) >= 0.0:
        raise ValueError(f"reach must be a share of the object's size >= 0, or None (anywhere); got {reach!r}.")
    warm = time.perf_counter()
    _load_kernels(fingers, [c for c in (cone, screen) if c is not None])
    start = time.perf_counter()  # the budget starts once the compiled kernels are loaded
    rng = np.random.default_rng(seed)
    cloud = SurfaceCloud(obj, cloud_size, rng, None if reach is None else reach * extent)
    if len(cloud) <= fingers:
        raise ValueError(f"reach {reach!r} leaves {len(cloud)} surface points near the convex hull, too few for "
                         f"{fingers} fingers; use a larger reach or None (anywhere).")
    pairs = antipodal_partners(cloud, friction, 100_000, rng)
    score = _Scorer(obj, cloud, friction, max_force, cone, min_distance)
    # optional screening, e.g. by the one-ellipsoid model: 5.6 times faster on bunny candidates, its
    # d_min correlated 0.95 with the paper model's, but it rates some of the best basins low
    screen = _Scorer(obj, cloud, friction, max_force, screen, min_distance) if screen is not None else score
    search = _Search(cloud, pairs, fingers, extent, rng, population, children, fresh_candidates, min_distance)

    first = time.perf_counter()
    tuples = _initial(cloud, pairs, fingers, candidates, rng)
    values, _ = screen(tuples)
    restart_cost = time.perf_counter() - first
    end = start + time_budget - _FINAL_SECONDS  # the search leaves time for the final evaluation
    screen_end = end - (1.0 - screen_share) * time_budget if screen is not score else end
    screened_rounds = None if rounds is None else (int(round(screen_share * rounds)) if screen is not score else rounds)
    tuples, values = search.run(screen, tuples, values, screen_end, patience, candidates, 4 * top, restart_cost,
                                screened_rounds)
    if screen is not score:  # the best screened grasps, scored and refined by the chosen model
        keep = _distinct(tuples, values, 8 * population, len(cloud))
        tuples = tuples[keep]
        values, _ = score(tuples)
        tuples, values = search.run(score, tuples, values, end, None, candidates, 4 * top,
                                    rounds=None if rounds is None else rounds - screened_rounds)
    order = _distinct(tuples, values, len(tuples), len(cloud))
    order = order[np.isfinite(values[order])][:200]
    picked = order[_niches(cloud.points[tuples[order]], top, min_distance)]
    chosen = score.grasps(tuples[picked])  # batch (len(picked),)
    final = evaluate_ellipsoid(chosen, cone)
    seconds = time.perf_counter() - start
    epsilons = [None] * len(picked)
    check_start = time.perf_counter()
    if check:
        from ellipgrasp.methods.polyhedral import evaluate_polyhedral

        epsilons = list(np.asarray(evaluate_polyhedral(chosen, sides=sides).quality, dtype=float))
    check_seconds = time.perf_counter() - check_start if check else 0.0
    planned = [PlannedGrasp(chosen[k], bool(final.force_closure[k]), float(final.quality[k]), epsilons[k])
               for k in range(len(picked))]
    settings = {"fingers": fingers, "top": top, "time_budget": time_budget, "friction": friction,
                "max_force": max_force, "cone": cone if isinstance(cone, str) else "custom", "seed": seed,
                "min_distance": min_distance, "reach": reach, "cloud_size": len(cloud), "sides": sides, "screen": screen_name,
                "restarts": search.restarts, "kernel_load_seconds": start - warm, "fixed_rounds": rounds}
    scored = score.count + (screen.count if screen is not score else 0)
    return PlanResult(planned, scored, search.rounds, seconds, check_seconds, settings)


__all__ = ["PlanResult", "PlannedGrasp", "SurfaceCloud", "antipodal_partners", "plan_grasps"]
