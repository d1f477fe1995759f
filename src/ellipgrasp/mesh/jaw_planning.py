"""Parallel-jaw grasp planning: many jaw closings scored by the ellipsoid method with soft pads,
the best refined by tilting and shifting their closing lines, within a time budget (or a fixed
number of rounds)."""

from __future__ import annotations

import time
from dataclasses import dataclass, fields, replace

import numpy as np

from ellipgrasp._validate import require_bool, require_positive_float, require_positive_int, require_seed
from ellipgrasp.grasp import Grasp
from ellipgrasp.mesh.jaws import JawGrasps, close_jaws, parallel_jaw_grasps
from ellipgrasp.mesh.objectives import OBJECTIVES, listing_order, objective_values, rerank_count, reranked, stage_costs
from ellipgrasp.mesh.objects import MeshObject
from ellipgrasp.mesh.planning import PlannedGrasp, PlanResult
from ellipgrasp.mesh.search import niches
from ellipgrasp.methods.ellipsoid import evaluate_ellipsoid
from ellipgrasp.methods.exact import evaluate_exact
from ellipgrasp.methods.polyhedral import evaluate_polyhedral


@dataclass(frozen=True)
class JawOptions:
    """What :func:`plan_jaw_grasps` can be told (checked once; ValueError naming the option).

    max_width : the jaws' opening (length units). torsion : the pads' torsional friction mu_tau
    (length units). friction, max_force : the pads' friction coefficient and max normal force.
    top : grasps returned, best first. time_budget : seconds of search (None with ``rounds``).
    rounds : exactly this many rounds instead (machine-independent). batch : new closings per
    round; parents, children : closings refined per round and tilted / shifted copies of each.
    cone : the ellipsoid cone model scored with. check, sides : the polyhedral epsilon of the
    returned grasps. seed : the random stream. objective, rerank : as for
    :class:`~ellipgrasp.mesh.planning.PlanOptions`: the search scores by d_min, then its ``rerank``
    best distinct closings are ranked by ``objective`` (``"dmin"``, ``"refined"``, ``"exact"``) and
    the top grasps picked by it (with ``"refined"``, then listed by their exact epsilon); the search
    leaves those stages their time.
    """

    max_width: float
    torsion: float = 0.005
    friction: float = 0.5
    max_force: float = 5.0
    top: int = 5
    time_budget: float = 0.5
    rounds: int | None = None
    batch: int = 4096
    parents: int = 32
    children: int = 32
    cone: str = "paper"
    check: bool = True
    sides: int = 6
    seed: int | None = 0
    objective: str = "refined"
    rerank: int = 32

    def __post_init__(self) -> None:
        checked = {"max_width": require_positive_float(self.max_width, "max_width", "length"),
                   "friction": require_positive_float(self.friction, "friction"),
                   "max_force": require_positive_float(self.max_force, "max_force"),
                   "top": require_positive_int(self.top, "top"),
                   "time_budget": require_positive_float(self.time_budget, "time_budget", "number of seconds"),
                   "rounds": None if self.rounds is None else require_positive_int(self.rounds, "rounds"),
                   "batch": require_positive_int(self.batch, "batch", minimum=64),
                   "parents": require_positive_int(self.parents, "parents"),
                   "children": require_positive_int(self.children, "children"),
                   "check": require_bool(self.check, "check"), "seed": require_seed(self.seed, allow_none=True),
                   "rerank": require_positive_int(self.rerank, "rerank")}
        if self.objective not in OBJECTIVES:
            raise ValueError(f"objective must be one of {', '.join(repr(o) for o in OBJECTIVES)}; got {self.objective!r}.")
        if not (np.isfinite(self.torsion) and self.torsion >= 0.0):
            raise ValueError(f"torsion must be a finite number >= 0 (length units); got {self.torsion!r}.")
        for name, value in checked.items():
            object.__setattr__(self, name, value)


def _score(jaws: JawGrasps, cone: str) -> np.ndarray:
    """(B,) early-rejection d_min of the soft-pad grasps (rejected ones: their negative margin)."""
    return np.asarray(evaluate_ellipsoid(jaws.grasp, cone, early_rejection=True).quality, dtype=np.float64)


def _children(obj: MeshObject, parents: JawGrasps, count: int, opts: JawOptions, rng) -> JawGrasps | None:
    """Copies of each parent closing tilted (axis noise of 0.02 to 0.3, log-uniform) and shifted
    across the axis (up to 5 % of the object's size), closed again; None when none grips."""
    axis = np.repeat(parents.axis, count, axis=0)
    start = np.repeat(parents.grasp.points[:, 0], count, axis=0)
    extent = float(np.max(obj.mesh.extents))
    tilt = 10.0 ** rng.uniform(-1.7, -0.5, size=(len(axis), 1))
    axis = axis + tilt * rng.normal(size=axis.shape)
    axis /= np.linalg.norm(axis, axis=1, keepdims=True)
    shift = 0.05 * extent * 10.0 ** rng.uniform(-2.0, 0.0, size=(len(axis), 1)) * rng.normal(size=axis.shape)
    shift -= np.einsum("bd,bd->b", shift, axis)[:, None] * axis
    starts = start + shift - 1e-3 * extent * axis  # jaw A just outside its old contact, on the new line
    rows, points, normals, width = close_jaws(obj, starts, axis, opts.max_width)
    if not len(rows):
        return None
    grasp = Grasp(points, normals, opts.friction, opts.max_force, 0.0, obj.torque_scale, obj.center, contact="soft",
                  torsion=opts.torsion)
    approach = np.repeat(parents.approach, count, axis=0)[rows]
    approach -= np.einsum("bd,bd->b", approach, axis[rows])[:, None] * axis[rows]
    approach /= np.linalg.norm(approach, axis=1, keepdims=True)
    return JawGrasps(grasp, points.mean(axis=1), axis[rows], width, approach)


def _concat(parts: list[JawGrasps]) -> JawGrasps:
    g = [p.grasp for p in parts]
    grasp = Grasp(np.concatenate([x.points for x in g]), np.concatenate([x.normals for x in g]),
                  np.concatenate([x.friction for x in g]), np.concatenate([x.max_force for x in g]), 0.0,
                  g[0].torque_scale[0], g[0].center[0], contact="soft", torsion=np.concatenate([x.torsion for x in g]))
    return JawGrasps(grasp, *(np.concatenate([getattr(p, k) for p in parts]) for k in ("center", "axis", "width", "approach")))


def _best(jaws: JawGrasps, values: np.ndarray, keep: int, radius: float) -> np.ndarray:
    """Indices of up to ``keep`` best closings, no two with both contacts within ``radius``."""
    order = np.argsort(-values, kind="stable")[: 8 * keep]
    order = order[np.isfinite(values[order])]
    return order[niches(jaws.grasp.points[order], keep, radius)]


def _ranked(pool: JawGrasps, values: np.ndarray, opts: JawOptions, rerank: int, radius: float) -> np.ndarray:
    """Indices of the ``top`` returned closings: the best distinct ones by d_min, the first
    ``rerank`` of them reordered by the objective (stable: ties keep the d_min order)."""
    order = _best(pool, values, max(rerank, opts.top), radius)
    if opts.objective == "dmin" or not len(order):
        return order[:opts.top]
    return reranked(order, objective_values(pool[order[:rerank]].grasp, opts.objective, opts.cone))[0][:opts.top]


def plan_jaw_grasps(obj: MeshObject, options: JawOptions | None = None, **settings) -> PlanResult:
    """The best ``top`` parallel-jaw grasps of ``obj`` (soft pads) found within ``time_budget``
    seconds, or in exactly ``rounds`` rounds. Each round scores ``batch`` new closings and
    ``parents x children`` refinements of the best so far; returned grasps are distinct (no two
    with both contacts within 5 % of the object's size) and carry their jaw (centre, axis, width,
    approach) in ``PlannedGrasp.jaw``."""
    unknown = sorted(set(settings) - {f.name for f in fields(JawOptions)})
    if unknown:
        raise ValueError(f"{unknown[0]!r} is not a parallel-jaw planner option; expected some of "
                         f"{', '.join(f.name for f in fields(JawOptions))}.")
    opts = JawOptions(**settings) if options is None else replace(options, **settings)
    rng = np.random.default_rng(opts.seed)
    radius = 0.05 * float(np.max(obj.mesh.extents))
    probe = parallel_jaw_grasps(obj, 64, opts.max_width, opts.friction, opts.max_force, opts.torsion, seed=0).grasp
    evaluate_ellipsoid(probe, opts.cone, early_rejection=True)  # load the compiled kernels
    per_grasp, exact_per_grasp = stage_costs(probe, opts.objective, opts.cone)
    rerank = rerank_count(opts.rerank, per_grasp, opts.time_budget)
    start = time.perf_counter()  # the budget starts once the compiled kernels are loaded
    end = start + opts.time_budget - 1.5 * (per_grasp * rerank + exact_per_grasp * opts.top)  # the last stages' time
    pool = parallel_jaw_grasps(obj, opts.batch, opts.max_width, opts.friction, opts.max_force, opts.torsion, rng)
    values, done, scored, last = _score(pool, opts.cone), 0, opts.batch, 0.0
    while (done < opts.rounds) if opts.rounds is not None else (time.perf_counter() + 1.5 * last < end):
        now = time.perf_counter()
        keep = _best(pool, values, opts.parents, radius)
        parts, part_values = [pool[keep]], [values[keep]]
        kids = _children(obj, pool[keep], opts.children, opts, rng)
        fresh = parallel_jaw_grasps(obj, opts.batch, opts.max_width, opts.friction, opts.max_force, opts.torsion, rng)
        for new in (kids, fresh):
            if new is not None:
                parts.append(new)
                part_values.append(_score(new, opts.cone))
                scored += new.size
        pool, values = _concat(parts), np.concatenate(part_values)
        done += 1
        last = time.perf_counter() - now
    chosen = pool[_ranked(pool, values, opts, rerank, radius)]
    final = evaluate_ellipsoid(chosen.grasp, opts.cone)
    exact = evaluate_exact(chosen.grasp).quality  # the true stability of every returned grasp
    order = listing_order(opts.objective, final.force_closure, exact)
    chosen, final, exact = chosen[order], final[order], exact[order]
    seconds = time.perf_counter() - start
    check_start = time.perf_counter()
    epsilons = (list(np.asarray(evaluate_polyhedral(chosen.grasp, sides=opts.sides).quality, dtype=float)) if opts.check
                else [None] * chosen.size)
    check_seconds = time.perf_counter() - check_start if opts.check else 0.0
    planned = [PlannedGrasp(chosen.grasp[k], bool(final.force_closure[k]), float(final.quality[k]), epsilons[k],
                            {"center": chosen.center[k].tolist(), "axis": chosen.axis[k].tolist(),
                             "width": float(chosen.width[k]), "approach": chosen.approach[k].tolist(),
                             "max_width": opts.max_width}, float(exact[k]))
               for k in range(chosen.size)]
    settings_out = {"gripper": "parallel", "max_width": opts.max_width, "torsion": opts.torsion,
                    "friction": opts.friction, "max_force": opts.max_force, "top": opts.top,
                    "time_budget": opts.time_budget, "fixed_rounds": opts.rounds, "cone": opts.cone, "seed": opts.seed,
                    "sides": opts.sides, "restarts": 0, "kernel_load_seconds": 0.0,
                    "objective": opts.objective, "rerank": rerank}
    return PlanResult(planned, scored, done, seconds, check_seconds, settings_out)
