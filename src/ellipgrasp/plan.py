"""Grasp planning on a mesh: many candidates scored by the batched ellipsoid method, then local
refinement that moves contacts over the surface to raise d_min, within a time budget.

The surface is represented by a cloud of area-weighted points with interpolated inward normals
(:func:`ellipgrasp.sampling.surface_contacts`) in a k-d tree; a grasp is m
indices into the cloud. Candidates are random m-tuples and antipodal-style tuples (pairs whose
normals oppose within the friction cone). Refinement is a population search: the best distinct
grasps each spawn children that move one or two contacts by random steps of many sizes (snapped to
the cloud), scored in one batch per round by ``evaluate_ellipsoid(early_rejection=True)``, so a
non-force-closure grasp climbs by its rejection margin and a force-closure one by its d_min.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np
from scipy.spatial import cKDTree
from scipy.spatial.distance import cdist

from ._validate import require_positive_int
from .grasp import Grasp
from .mesh import MeshObject
from .methods.ellipsoid import evaluate_ellipsoid
from .sampling import surface_contacts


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
    """Surface points (N, 3), inward normals (N, 3) and a k-d tree of the points (``tree``)."""

    def __init__(self, obj: MeshObject, size: int, rng: np.random.Generator):
        self.points, self.normals = surface_contacts(obj, size, rng)
        self.tree = cKDTree(self.points)

    def __len__(self) -> int:
        return len(self.points)


def antipodal_partners(cloud: SurfaceCloud, friction: float, trials: int, rng: np.random.Generator) -> np.ndarray:
    """(k, 2) cloud-index pairs whose connecting line lies in both friction cones.

    ``trials`` random pairs of cloud points are tested: kept when the line p1 -> p2 makes at most
    atan(friction) with the inward normal n1 and p2 -> p1 with n2, so equal and opposite forces
    along it lie in both cones. The cost does not grow with the mesh (no ray casting; for the
    first exit of the normal's ray see :func:`ellipgrasp.sampling.antipodal_pairs`).
    """
    pairs = rng.integers(0, len(cloud), size=(int(trials), 2))
    line = cloud.points[pairs[:, 1]] - cloud.points[pairs[:, 0]]
    length = np.linalg.norm(line, axis=1)
    ok = length > 0.0
    d = line / np.where(ok, length, 1.0)[:, None]
    cos_limit = 1.0 / np.sqrt(1.0 + friction**2)
    ok &= np.einsum("nd,nd->n", d, cloud.normals[pairs[:, 0]]) >= cos_limit
    ok &= np.einsum("nd,nd->n", -d, cloud.normals[pairs[:, 1]]) >= cos_limit
    return pairs[ok]


def _initial(cloud: SurfaceCloud, pairs: np.ndarray, fingers: int, count: int, rng: np.random.Generator) -> np.ndarray:
    """(count, fingers) index tuples: half random, half built from antipodal pairs (when the cloud
    has at least 8 of them)."""
    tuples = rng.integers(0, len(cloud), size=(count, fingers))
    if len(pairs) >= 8:
        half = count // 2
        need = fingers // 2
        chosen = pairs[rng.integers(0, len(pairs), size=(half, need))].reshape(half, 2 * need)
        tuples[:half, :2 * need] = chosen
    return tuples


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

    def __call__(self, tuples: np.ndarray):
        """(B,) scores and (B,) verdicts; crowded grasps are not evaluated (score -inf)."""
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
            result = evaluate_ellipsoid(self.grasps(tuples[room]), self.cone, early_rejection=True)
            score[room] = np.asarray(result.quality, dtype=np.float64)
            verdict[room] = np.asarray(result.force_closure)
        self.count += len(room)
        return score, verdict


def _distinct(tuples: np.ndarray, score: np.ndarray, keep: int) -> np.ndarray:
    """Indices of the ``keep`` best rows with distinct contact sets."""
    order = np.argsort(-score, kind="stable")
    _, first = np.unique(np.sort(tuples[order], axis=1), axis=0, return_index=True)
    unique = order[np.sort(first)]
    return unique[:keep]


def _mutate(parents: np.ndarray, cloud: SurfaceCloud, children: int, extent: float,
            rng: np.random.Generator) -> np.ndarray:
    """(P * children, m) tuples: each child moves one contact (a third of them two) by a random
    step of 0.5 % to 20 % of ``extent`` (log-uniform) in space, snapped to the nearest cloud point,
    so that both small polishing steps and jumps across the object happen every round."""
    kids = np.repeat(parents, children, axis=0)
    B, m = kids.shape
    rows = np.arange(B)
    for moves in (0, 1):
        chosen = rows if moves == 0 else rows[rng.random(B) < 1.0 / 3.0]
        which = rng.integers(0, m, size=len(chosen))
        sigma = extent * 10.0 ** rng.uniform(-2.3, -0.7, size=(len(chosen), 1))
        target = cloud.points[kids[chosen, which]] + sigma * rng.normal(size=(len(chosen), 3))
        kids[chosen, which] = cloud.tree.query(target)[1]
    return kids


def _niches(points: np.ndarray, keep: int, radius: float) -> list[int]:
    """Greedy picks from grasps ``points`` (N, m, 3), sorted best first, skipping a grasp whose
    every contact lies within ``radius`` of a contact of an earlier pick (a near copy); at most
    ``keep`` indices."""
    N, m = points.shape[:2]
    gaps = cdist(points.reshape(N * m, 3), points.reshape(N * m, 3)).reshape(N, m, N, m)
    copy = np.all(gaps.min(axis=3) <= radius, axis=1)  # copy[j, i]: every contact of j near one of i's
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


def plan_grasps(
    obj: MeshObject,
    fingers: int = 4,
    top: int = 5,
    time_budget: float = 0.5,
    friction: float = 0.5,
    max_force: float = 5.0,
    cone="paper",
    seed: int | None = 0,
    cloud_size: int = 12000,
    candidates: int = 12000,
    population: int = 48,
    children: int = 24,
    fresh_candidates: int = 128,
    patience: int = 40,
    min_distance: float | None = None,
    check: bool = True,
    sides: int = 6,
) -> PlanResult:
    """The best ``top`` grasps of ``obj`` found within ``time_budget`` seconds.

    Parameters
    ----------
    obj : MeshObject (see :func:`ellipgrasp.mesh.load_mesh`).
    fingers : contacts per grasp (m >= 2).
    top : how many grasps to return, best first, force closure first; two returned grasps differ by
        at least one contact farther than ``min_distance`` from all of the other's.
    time_budget : seconds for sampling, scoring and refinement (the polyhedral check is extra).
    friction, max_force : the contacts' friction coefficient and max normal force [N].
    cone : the ellipsoid cone model scored with (``"paper"`` by default).
    cloud_size : surface points the contacts move over; candidates : the first batch of random and
        antipodal-style grasps; population, children, fresh_candidates : the refinement's parents per
        round (no two near copies), children per parent and new random candidates per round;
        patience : rounds without a 0.1 % gain after which the population's best are kept aside and
        the search restarts from new candidates (long budgets explore many basins).
    min_distance : smallest distance between two contacts of a grasp (fingertips need room),
        length units; default 5 % of the largest extent of the mesh.
    check : also compute the polyhedral (qhull) epsilon of the returned grasps, with ``sides``.

    Returns
    -------
    PlanResult.
    """
    start = time.perf_counter()
    fingers = require_positive_int(fingers, "fingers", minimum=2)
    top = require_positive_int(top, "top")
    cloud_size = require_positive_int(cloud_size, "cloud_size", minimum=fingers + 1)
    if not np.isfinite(time_budget) or not time_budget > 0.0:
        raise ValueError(f"time_budget must be a positive number of seconds; got {time_budget!r}.")
    if not np.isfinite(friction) or not friction > 0.0:
        raise ValueError(f"friction must be > 0; got {friction!r}.")
    if not np.isfinite(max_force) or not max_force > 0.0:
        raise ValueError(f"max_force must be > 0; got {max_force!r}.")
    extent = float(np.max(obj.mesh.extents))
    min_distance = 0.05 * extent if min_distance is None else float(min_distance)
    if not min_distance >= 0.0:
        raise ValueError(f"min_distance must be >= 0; got {min_distance!r}.")
    rng = np.random.default_rng(seed)
    cloud = SurfaceCloud(obj, cloud_size, rng)
    pairs = antipodal_partners(cloud, friction, 100_000, rng)
    score = _Scorer(obj, cloud, friction, max_force, cone, min_distance)

    tuples = _initial(cloud, pairs, fingers, candidates, rng)
    values, _ = score(tuples)
    hall_tuples, hall_values = tuples[:0], values[:0]  # the best of populations already restarted
    rounds, restarts, last, stale, record = 0, 0, 0.0, 0, -np.inf
    niche = min_distance  # parents differ by a contact moved at least this far
    while True:
        now = time.perf_counter()
        if now - start + 1.5 * last > time_budget:  # the next round would end past the budget
            break
        if stale >= patience:  # stuck in one basin: keep its best, start again from new candidates
            keep = _distinct(tuples, values, top * 4)
            hall_tuples, hall_values = np.concatenate([hall_tuples, tuples[keep]]), np.concatenate([hall_values, values[keep]])
            tuples = _initial(cloud, pairs, fingers, candidates, rng)
            values, _ = score(tuples)
            stale, record = 0, -np.inf
            restarts += 1
        best = _distinct(tuples, values, 4 * population)
        best = best[np.isfinite(values[best])]
        keep = np.array(_niches(cloud.points[tuples[best]], population, niche), dtype=np.intp)
        tuples, values = tuples[best[keep]], values[best[keep]]
        fresh = _initial(cloud, pairs, fingers, fresh_candidates, rng)  # keep exploring
        kids = np.concatenate([_mutate(tuples, cloud, children, extent, rng), fresh])
        kid_values, _ = score(kids)
        tuples, values = np.concatenate([tuples, kids]), np.concatenate([values, kid_values])
        rounds += 1
        top_value = float(np.max(values))
        stale = 0 if top_value > record + 1e-3 * abs(record) else stale + 1
        record = max(record, top_value)
        last = time.perf_counter() - now
    tuples, values = np.concatenate([hall_tuples, tuples]), np.concatenate([hall_values, values])
    order = _distinct(tuples, values, len(tuples))
    order = order[np.isfinite(values[order])][:200]
    picked = [int(order[i]) for i in _niches(cloud.points[tuples[order]], top, min_distance)]
    chosen = [score.grasps(tuples[i]) for i in picked]
    final = evaluate_ellipsoid(score.grasps(tuples[picked]), cone) if picked else None
    seconds = time.perf_counter() - start
    epsilons = [None] * len(picked)
    check_start = time.perf_counter()
    if check and picked:
        from .methods.polyhedral import evaluate_polyhedral

        epsilons = list(np.asarray(evaluate_polyhedral(score.grasps(tuples[picked]), sides=sides).quality, dtype=float))
    check_seconds = time.perf_counter() - check_start if check else 0.0
    planned = [PlannedGrasp(chosen[k], bool(final.force_closure[k]), float(final.quality[k]), epsilons[k])
               for k in range(len(picked))]
    settings = {"fingers": fingers, "top": top, "time_budget": float(time_budget), "friction": float(friction),
                "max_force": float(max_force), "cone": cone if isinstance(cone, str) else "custom",
                "seed": seed, "min_distance": min_distance, "cloud_size": cloud_size, "sides": sides}
    settings["restarts"] = restarts
    return PlanResult(planned, score.count, rounds, seconds, check_seconds, settings)


__all__ = ["PlanResult", "PlannedGrasp", "SurfaceCloud", "antipodal_partners", "plan_grasps"]
