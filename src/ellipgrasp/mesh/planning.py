"""Grasp planning on a mesh: many candidates scored by the batched ellipsoid method, then local
refinement that moves contacts over the surface to raise d_min, within a time budget.

The surface is represented by a cloud of area-weighted points with interpolated inward normals
(:func:`ellipgrasp.mesh.sampling.surface_contacts`) in a k-d tree, by default only those within 1 %
of the object's size of its convex hull (where fingertips reach, and where every contact of the best
bunny grasps found lies: contacts far out have long lever arms); a grasp is m indices into the
cloud. Candidates are random m-tuples, antipodal-style tuples (pairs whose normals oppose within the
friction cone), balanced tuples (the last contact's normal wrench nearly cancels the others') and
opposed tuples (contacts spread over two opposite sides). Refinement is a population search: the
best distinct grasps each spawn children that move one or two contacts by random steps of many sizes
(snapped to the cloud) or move one contact anywhere and another to balance the rest, scored in one
batch per round by the early-rejection kernel
(:func:`ellipgrasp.methods.compiled.screening_scores`), so a non-force-closure grasp climbs by its
rejection margin and a force-closure one by its d_min.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field, fields, replace
from typing import Any

import numpy as np

from ellipgrasp._validate import require_bool, require_positive_float, require_positive_int, require_seed
from ellipgrasp.grasp import Grasp
from ellipgrasp.io import grasp_record
from ellipgrasp.mesh.cloud import SurfaceCloud, antipodal_partners
from ellipgrasp.mesh.objectives import OBJECTIVES, listing_order, objective_values, rerank_count, reranked, stage_costs
from ellipgrasp.mesh.objects import MeshObject
from ellipgrasp.mesh.search import Scorer, Search, distinct, initial_tuples, niches
from ellipgrasp.methods.ellipsoid import evaluate_ellipsoid
from ellipgrasp.methods.exact import evaluate_exact
from ellipgrasp.methods.polyhedral import evaluate_polyhedral


@dataclass(frozen=True)
class PlannedGrasp:
    """One planned grasp: ``grasp`` (a single Grasp, m contacts), the ellipsoid verdict and quality
    (d_min, wrench units), when checked the polyhedral epsilon (qhull, ``sides``-sided cones), and
    the exact circular-cone epsilon (the true stability, whatever the objective ranked by)."""

    grasp: Grasp
    force_closure: bool
    quality: float
    polyhedral_epsilon: float | None = None
    jaw: dict | None = None  # parallel-jaw grasps: centre, axis, width, approach, max_width
    exact_epsilon: float | None = None

    def to_dict(self) -> dict:
        """The JSON form (:func:`ellipgrasp.io.grasp_record`): the grasp, its verdict, quality and
        polyhedral_epsilon; a grasps file that ``ellipgrasp evaluate`` and ``show`` read."""
        results: dict[str, Any] = {"force_closure": bool(self.force_closure), "quality": self.quality,
                                   "polyhedral_epsilon": self.polyhedral_epsilon, "exact_epsilon": self.exact_epsilon}
        if self.jaw is not None:
            results["jaw"] = self.jaw
        return grasp_record(self.grasp, None, **results)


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


def _load_kernels(fingers: int, cones: list, objective: str = "dmin") -> tuple[float, float]:
    """Run the early-rejection kernels once on small and parallel-sized batches (a fresh process
    loads them from numba's cache, 0.3-0.5 s, or compiles them), so the search budget is search;
    returns the objective's seconds per grasp (measured on 8 grasps, its kernels loaded) and, for
    ``"refined"`` (whose returned grasps are then listed by their exact epsilon), the exact
    method's (on 4 grasps; else 0)."""
    rng = np.random.default_rng(0)
    for size in (1, 512):
        p = rng.normal(size=(size, fingers, 3))
        p /= np.linalg.norm(p, axis=-1, keepdims=True)
        g = Grasp(p, -p, 0.5, 1.0)
        for model in cones:
            evaluate_ellipsoid(g, model, early_rejection=True)
    return stage_costs(g, objective, cones[0] if isinstance(cones[0], str) else "paper")


#: Seconds the search leaves of the budget for picking and evaluating the top grasps (about 3 ms).
_FINAL_SECONDS = 0.006


@dataclass(frozen=True)
class PlanOptions:
    """Everything :func:`plan_grasps` can be told, checked once (ValueError naming the option).

    fingers : contacts per grasp (m >= 2). top : how many grasps to return (at most), best first,
        force closure first; two returned grasps differ by at least one contact farther than
        ``min_distance`` from all of the other's.
    time_budget : seconds for sampling, scoring and refinement (the polyhedral check is extra).
    friction, max_force : the contacts' friction coefficient and max normal force [N].
    cone : the ellipsoid cone model scored with (``"paper"`` by default).
    seed : the random stream (None: fresh entropy).
    cloud_size : surface points the contacts move over (a coarser cloud is searched faster, a finer
        one resolves the optimum better; 3,000 suits 0.5 s). candidates : the first batch of random,
        antipodal-style and balanced grasps. population, children, fresh_candidates : the
        refinement's parents per round (no two near copies), children per parent and new
        candidates per round. patience : rounds without a 0.1 % gain after which the population's
        best are kept aside and the search restarts from new candidates.
    screen, screen_share : optionally, the first ``screen_share`` of the budget scores with a
        cheaper cone model (``"single"``: 16 times fewer combinations at 4 contacts); then the best
        screened grasps are scored and refined with ``cone``, without restarts. Off by default: on
        the bunny it made 0.5-s searches steadier, but it misses the basins the one-ellipsoid model
        rates low, and on the torus, box and cone it found worse grasps (benchmarks/plan_budget.py).
    min_distance : smallest distance between two contacts of a grasp (fingertips need room), length
        units; None: 5 % of the largest extent of the mesh.
    reach : contacts lie within ``reach`` x the largest extent of the convex hull of the mesh
        (fingertips touch the outside of the object; on the bunny the best grasps found lie within
        1 %); None: anywhere on the surface.
    rounds : run exactly this many refinement rounds instead of stopping at the time budget (then
        ignored): the same seed gives the same grasps on any machine; with ``screen``,
        ``screen_share`` of them screened.
    check, sides : also compute the polyhedral (qhull) epsilon of the returned grasps, with
        ``sides``-sided pyramids.
    objective, rerank : the search scores by d_min; then its ``rerank`` best distinct candidates
        are scored by ``objective`` (``"dmin"``, ``"refined"``: the ellipsoid method's refined
        quality, the default: its 0.5-s plans' top grasps were the most stable by the exact
        epsilon, benchmarks/plan_budget.py; ``"exact"``: the exact epsilon;
        :mod:`ellipgrasp.mesh.objectives`) and the top grasps picked by it. The search leaves that
        stage its time (fewer candidates where it would take over half the budget). Every returned
        grasp carries its exact epsilon; with ``"refined"`` the returned grasps are listed by it
        (the budget includes those exact epsilons; on the box and the bunny this lifted the 0.5-s
        plans' median ratio to the best known grasp from about 0.96 to 0.99).
    """

    fingers: int = 4
    top: int = 5
    time_budget: float = 0.5
    friction: float = 0.5
    max_force: float = 5.0
    cone: Any = "paper"
    seed: int | None = 0
    cloud_size: int = 3000
    candidates: int = 6000
    population: int = 48
    children: int = 24
    fresh_candidates: int = 128
    patience: int = 40
    screen: Any = None
    screen_share: float = 0.7
    min_distance: float | None = None
    reach: float | None = 0.01
    rounds: int | None = None
    check: bool = True
    sides: int = 6
    objective: str = "refined"
    rerank: int = 32

    def __post_init__(self) -> None:
        fingers = require_positive_int(self.fingers, "fingers", minimum=2)
        checked = {
            "seed": require_seed(self.seed, allow_none=True), "fingers": fingers,
            "top": require_positive_int(self.top, "top"),
            "cloud_size": require_positive_int(self.cloud_size, "cloud_size", minimum=fingers + 1),
            "candidates": require_positive_int(self.candidates, "candidates", minimum=3),
            "population": require_positive_int(self.population, "population"),
            "children": require_positive_int(self.children, "children"),
            "fresh_candidates": require_positive_int(self.fresh_candidates, "fresh_candidates", minimum=3),
            "patience": require_positive_int(self.patience, "patience"),
            "rounds": None if self.rounds is None else require_positive_int(self.rounds, "rounds"),
            "time_budget": require_positive_float(self.time_budget, "time_budget", "number of seconds"),
            "friction": require_positive_float(self.friction, "friction"),
            "max_force": require_positive_float(self.max_force, "max_force"),
            "check": require_bool(self.check, "check"),
            "rerank": require_positive_int(self.rerank, "rerank"),
        }
        if self.objective not in OBJECTIVES:
            raise ValueError(f"objective must be one of {', '.join(repr(o) for o in OBJECTIVES)}; got {self.objective!r}.")
        if not 0.0 < self.screen_share <= 1.0:
            raise ValueError(f"screen_share must be in (0, 1]; got {self.screen_share!r}.")
        if self.min_distance is not None and not float(self.min_distance) >= 0.0:
            raise ValueError(f"min_distance must be >= 0 or None (5 % of the object's size); got {self.min_distance!r}.")
        if self.reach is not None and not float(self.reach) >= 0.0:
            raise ValueError(f"reach must be a share of the object's size >= 0, or None (anywhere); got {self.reach!r}.")
        for name, value in checked.items():
            object.__setattr__(self, name, value)


def _options(options: PlanOptions | None, settings: dict[str, Any]) -> PlanOptions:
    """``options`` with ``settings`` replacing some of its fields; an unknown name is a ValueError."""
    unknown = sorted(set(settings) - {f.name for f in fields(PlanOptions)})
    if unknown:
        raise ValueError(f"{unknown[0]!r} is not a planner option; expected some of "
                         f"{', '.join(f.name for f in fields(PlanOptions))}.")
    return replace(options or PlanOptions(), **settings)


def plan_grasps(obj: MeshObject, options: PlanOptions | None = None, **settings: Any) -> PlanResult:
    """The best ``top`` grasps of ``obj`` found within ``time_budget`` seconds (or ``rounds`` rounds).

    Parameters
    ----------
    obj : MeshObject (see :func:`ellipgrasp.mesh.load_mesh`).
    options : PlanOptions (defaults when None); ``settings`` are PlanOptions fields that replace
        its values, so ``plan_grasps(obj, fingers=3, rounds=10)`` works as well.

    Returns
    -------
    PlanResult.
    """
    opts = _options(options, settings)
    extent = float(np.max(obj.mesh.extents))
    min_distance = 0.05 * extent if opts.min_distance is None else float(opts.min_distance)
    warm = time.perf_counter()
    per_grasp, exact_per_grasp = _load_kernels(opts.fingers, [c for c in (opts.cone, opts.screen) if c is not None],
                                               opts.objective)
    # the second stage's candidates and time: at most half the budget
    rerank = rerank_count(opts.rerank, per_grasp, opts.time_budget)
    start = time.perf_counter()  # the budget starts once the compiled kernels are loaded
    rng = np.random.default_rng(opts.seed)
    cloud = SurfaceCloud(obj, opts.cloud_size, rng, None if opts.reach is None else opts.reach * extent)
    if len(cloud) <= opts.fingers:
        raise ValueError(f"reach {opts.reach!r} leaves {len(cloud)} surface points near the convex hull, too few for "
                         f"{opts.fingers} fingers; use a larger reach or None (anywhere).")
    pairs = antipodal_partners(cloud, opts.friction, 100_000, rng)
    score = Scorer(obj, cloud, opts.friction, opts.max_force, opts.cone, min_distance)
    # optional screening, e.g. by the one-ellipsoid model: 5.6 times faster on bunny candidates, its
    # d_min correlated 0.95 with the paper model's, but it rates some of the best basins low
    screen = Scorer(obj, cloud, opts.friction, opts.max_force, opts.screen, min_distance) if opts.screen else score
    search = Search(cloud, pairs, opts.fingers, extent, rng, opts.population, opts.children, opts.fresh_candidates,
                    min_distance)
    reserve = 1.5 * per_grasp * rerank + 1.5 * exact_per_grasp * opts.top  # the stages after the search
    tuples, values = _run_search(opts, search, score, screen, start, reserve)
    picked, ranked = _pick(opts, score, tuples, values, rerank, min_distance)
    chosen = score.grasps(tuples[picked])  # batch (len(picked),)
    final = evaluate_ellipsoid(chosen, opts.cone)
    exact = ranked if ranked is not None else evaluate_exact(chosen).quality  # every grasp's true stability
    order = listing_order(opts.objective, final.force_closure, exact)
    chosen, final, exact = chosen[order], final[order], exact[order]
    seconds = time.perf_counter() - start
    check_start = time.perf_counter()
    epsilons = ([float(e) for e in evaluate_polyhedral(chosen, sides=opts.sides).quality] if opts.check
                else [None] * len(picked))
    check_seconds = time.perf_counter() - check_start if opts.check else 0.0
    planned = [PlannedGrasp(chosen[k], bool(final.force_closure[k]), float(final.quality[k]), epsilons[k],
                            exact_epsilon=float(exact[k])) for k in range(len(picked))]
    settings_out = {"fingers": opts.fingers, "top": opts.top, "time_budget": opts.time_budget,
                    "friction": opts.friction, "max_force": opts.max_force,
                    "cone": opts.cone if isinstance(opts.cone, str) else "custom", "seed": opts.seed,
                    "min_distance": min_distance, "reach": opts.reach, "cloud_size": len(cloud), "sides": opts.sides,
                    "screen": opts.screen, "restarts": search.restarts, "kernel_load_seconds": start - warm,
                    "objective": opts.objective, "rerank": rerank,
                    "fixed_rounds": opts.rounds}
    scored = score.count + (screen.count if screen is not score else 0)
    return PlanResult(planned, scored, search.rounds, seconds, check_seconds, settings_out)


def _pick(opts: PlanOptions, score: Scorer, tuples: np.ndarray, values: np.ndarray, rerank: int,
          min_distance: float) -> tuple[np.ndarray, np.ndarray | None]:
    """The returned grasps' rows: the best distinct candidates by d_min, their first ``rerank``
    reordered by the objective (stable: ties keep the d_min order), then niches; and, for
    ``objective="exact"``, the returned grasps' exact epsilons (else None)."""
    order = distinct(tuples, values, len(tuples), len(score.cloud))
    order = order[np.isfinite(values[order])][:200]
    objective = None
    if opts.objective != "dmin" and len(order):
        head_values = objective_values(score.grasps(tuples[order[:rerank]]), opts.objective, opts.cone)
        order, objective = reranked(order, head_values)
    chosen = niches(score.cloud.points[tuples[order]], opts.top, min_distance)
    picked = order[chosen]
    if opts.objective == "exact" and objective is not None and np.all(np.isfinite(objective[chosen])):
        return picked, objective[chosen]
    return picked, None


def _run_search(opts: PlanOptions, search: Search, score: Scorer, screen: Scorer, start: float, reserve: float = 0.0):
    """The first candidates and the refinement rounds (screened first when ``screen`` is a cheaper
    model), ending ``reserve`` seconds early for the objective's stage; returns every kept tuple
    with its score."""
    first = time.perf_counter()
    tuples = initial_tuples(search.cloud, search.pairs, opts.fingers, opts.candidates, search.rng)
    values, _ = screen(tuples)
    restart_cost = time.perf_counter() - first
    end = start + opts.time_budget - _FINAL_SECONDS - reserve  # the search leaves time for the final stages
    screened = screen is not score
    screen_end = end - (1.0 - opts.screen_share) * opts.time_budget if screened else end
    rounds = opts.rounds
    screened_rounds = None if rounds is None else (int(round(opts.screen_share * rounds)) if screened else rounds)
    tuples, values = search.run(screen, tuples, values, screen_end, opts.patience, opts.candidates, 4 * opts.top,
                                restart_cost, screened_rounds)
    if screened:  # the best screened grasps, scored and refined by the chosen model
        keep = distinct(tuples, values, 8 * opts.population, len(search.cloud))
        tuples = tuples[keep]
        values, _ = score(tuples)
        tuples, values = search.run(score, tuples, values, end, None, opts.candidates, 4 * opts.top,
                                    rounds=None if rounds is None or screened_rounds is None else rounds - screened_rounds)
    return tuples, values
