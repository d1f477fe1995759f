"""The physics study's grasps and the work on one of them (run in worker processes): the grasp set
over the box, the cylinder, the sphere and the bunny, and per grasp every method's verdict and
quality, the predicted and simulated resistance with both controllers, and the times."""

from __future__ import annotations

import functools
import time
import warnings
from typing import Any

import numpy as np

from ellipgrasp.evaluation import evaluate
from ellipgrasp.grasp import Grasp
from ellipgrasp.mesh import MeshObject, antipodal_grasps, mesh_object, plan_grasps, resolve_object, surface_grasps
from ellipgrasp.mesh.cloud import hull_depth
from ellipgrasp.methods.resistance import resistance
from ellipgrasp.physics import AXES, build_scene, simulate_directions

#: (name in the report, resolve_object spec).
OBJECTS = (("box", "box"), ("cylinder", "cylinder"), ("sphere", "icosphere"), ("bunny", "bunny"))
FRICTION, MAX_FORCE, TORSION, PRELOAD = 0.5, 5.0, 0.005, 0.3
#: Grasps per object and kind (each also with soft contacts): planned, antipodal-style, random surface.
FULL = {"planned": 3, "antipodal": 2, "surface": 3}
QUICK = {"planned": 1, "antipodal": 0, "surface": 1}


#: The bunny of pybullet_data spans about 2 units; the study grasps it as a 15 cm object.
BUNNY_EXTENT = 0.15


@functools.lru_cache(maxsize=8)
def study_object(spec: str) -> MeshObject:
    """A study object: a built-in shape, or the bunny scaled to :data:`BUNNY_EXTENT` metres."""
    obj = resolve_object(spec)
    if spec != "bunny":
        return obj
    mesh = obj.mesh.copy()
    mesh.apply_scale(BUNNY_EXTENT / float(max(mesh.extents)))
    return mesh_object(mesh, f"Stanford bunny scaled to {BUNNY_EXTENT:g} m")


def _on_hull(obj: MeshObject, grasp: Grasp, limit: float = 1e-3) -> np.ndarray:
    """(B,) whether every contact of each grasp lies on the convex hull (MuJoCo collides the hull)."""
    depth = hull_depth(obj, grasp.points.reshape(-1, 3)).reshape(grasp.points.shape[:-1])
    return np.all(depth <= limit * float(np.max(obj.mesh.extents)), axis=-1)


def _kept(obj: MeshObject, grasp: Grasp, count: int) -> list[Grasp]:
    """The first ``count`` grasps of a batch whose contacts lie on the convex hull."""
    keep = np.flatnonzero(_on_hull(obj, grasp))[:count]
    return [grasp[int(k)] for k in keep]


def with_soft_contacts(grasp: Grasp) -> Grasp:
    return Grasp(grasp.points, grasp.normals, grasp.friction, grasp.max_force, grasp.min_force, grasp.torque_scale,
                 grasp.center, contact="soft", torsion=TORSION)


def study_grasps(counts: dict[str, int], seed: int) -> list[dict[str, Any]]:
    """The grasp set: per object, the planner's top 4-finger grasps (3 fixed rounds; contacts near
    the hull), antipodal-style 3-finger candidates and random 3-finger surface grasps (mostly not
    force closure), all with contacts on the convex hull, each with hard and soft contacts."""
    cases = []
    for name, spec in OBJECTS:
        try:
            obj = study_object(spec)
        except ValueError:  # the bunny needs the paper extra
            continue
        found: list[tuple[str, Grasp]] = []
        if counts["planned"]:
            plan = plan_grasps(obj, fingers=4, rounds=3, top=4 * counts["planned"], check=False, seed=seed,
                               reach=0.001, friction=FRICTION, max_force=MAX_FORCE)
            found += [("planned", p.grasp) for p in plan.grasps if _on_hull(obj, p.grasp)][:counts["planned"]]
        for kind, sampler in (("antipodal", antipodal_grasps), ("surface", surface_grasps)):
            if counts[kind]:
                batch = sampler(obj, 3, 4000, FRICTION, MAX_FORCE, seed=seed + 1)
                found += [(kind, g) for g in _kept(obj, batch, counts[kind])]
        for kind, grasp in found:
            for contact, g in (("hard", grasp), ("soft", with_soft_contacts(grasp))):
                cases.append({"object": name, "spec": spec, "kind": kind, "contact": contact,
                              "points": g.points.tolist(), "normals": g.normals.tolist(),
                              "torque_scale": float(g.torque_scale), "center": g.center.tolist()})
    return cases


def case_grasp(case: dict[str, Any]) -> Grasp:
    soft = case["contact"] == "soft"
    return Grasp(case["points"], case["normals"], FRICTION, MAX_FORCE, 0.0, case["torque_scale"], case["center"],
                 contact="soft" if soft else "hard", torsion=TORSION if soft else None)


def _verdicts(grasp: Grasp) -> dict[str, Any]:
    """Every method's verdict and quality, and the exact method's weakest direction."""
    ellipsoid = evaluate(grasp, "ellipsoid", refine=True)
    exact = evaluate(grasp, "exact")
    sound = evaluate(grasp, "sound")
    polyhedral = evaluate(grasp, "polyhedral", test="lp")
    return {"fc": {"ellipsoid": bool(ellipsoid.force_closure), "exact": bool(exact.force_closure),
                   "sound": bool(sound.force_closure), "polyhedral": bool(polyhedral.force_closure)},
            "quality": {"d_min": float(ellipsoid.quality), "epsilon": float(exact.quality),
                        "refined": float(ellipsoid.refined_quality)},
            "weakest": -np.asarray(exact.direction, dtype=float)}


def run_case(case: dict[str, Any]) -> dict[str, Any]:
    """One grasp (its normals moved to the mesh faces the fingertips touch, for every method too):
    verdicts, then both controllers over the 12 axes and the exact method's weakest direction (where
    a grasp that is not force closure resists nothing). The bunny's not-convex warning is expected
    (its contacts lie on the hull) and not repeated for every grasp."""
    with warnings.catch_warnings():
        warnings.filterwarnings("ignore", message=".*is not convex: MuJoCo collides its convex hull")
        return _run_case(case)


def _run_case(case: dict[str, Any]) -> dict[str, Any]:
    obj = study_object(case["spec"])
    start = time.perf_counter()
    ideal_scene = build_scene(obj, case_grasp(case), "ideal")
    grasp = ideal_scene.grasp
    out: dict[str, Any] = {key: case[key] for key in ("object", "kind", "contact")}
    out["normal_deviation"] = ideal_scene.normal_deviation
    verdicts = _verdicts(grasp)
    directions = np.concatenate([AXES, verdicts.pop("weakest")[None, :]])
    out.update(verdicts)
    for controller in ("ideal", "preload"):
        scene = ideal_scene if controller == "ideal" else build_scene(obj, case_grasp(case), "preload", PRELOAD)
        result = simulate_directions(scene, directions)
        out[controller] = {"predicted": result.predicted.tolist(), "simulated": result.simulated.tolist(),
                           "zero_failed": result.zero_failed.tolist(), "seconds": time.perf_counter() - start}
        start = time.perf_counter()
    squeezed = resistance(grasp.with_forces(max_force=PRELOAD * MAX_FORCE), directions).resistance
    out["preload"]["predicted_squeeze"] = squeezed.tolist()
    return out
