"""The main job on a built-in default: grasps on a trimesh shape, judged by both methods."""

from __future__ import annotations

import numpy as np

from ellipgrasp.evaluation import evaluate
from ellipgrasp.mesh import demo_object, facet_grasps
from ellipgrasp.studies.tables import text_table
from ellipgrasp.studies.timing import format_seconds, median_seconds

#: The paper's 3-D settings (section IV-B).
FRICTION = 0.5
MAX_FORCE = 5.0
SIDES = 6


def demo_report(grasps_per_count: int = 3, seed: int = 0) -> str:
    """Evaluate a few 3- and 4-contact facet grasps on a capsule by both methods, with timings.

    Returns the report as text (one table and a summary line per contact count).
    """
    obj = demo_object()
    lines = [
        f"ellipgrasp demo: {obj.name}, {len(obj.mesh.faces)} faces",
        f"friction {FRICTION}, max force {MAX_FORCE} N, torque scale {obj.torque_scale:.4g} 1/m "
        f"(1 / largest vertex distance from the centre of mass), polyhedral: {SIDES}-sided pyramids, L-infinity",
        "",
    ]
    headers = ["grasp", "contacts", "ellipsoid FC", "d_min", "ellipsoid time", "polyhedral FC", "epsilon", "polyhedral time"]
    for fingers in (3, 4):
        grasps = facet_grasps(obj, fingers, 200, FRICTION, MAX_FORCE, seed=seed + fingers)
        verdict = evaluate(grasps).force_closure
        # show force-closure grasps first so that the demo shows both verdicts
        order = np.concatenate([np.flatnonzero(verdict)[: grasps_per_count - 1], np.flatnonzero(~verdict)[:1]])
        rows, t_ell, t_poly = [], [], []
        for i in order:
            one = grasps[int(i)]
            ell = evaluate(one)
            poly = evaluate(one, "polyhedral", sides=SIDES)
            te = median_seconds(lambda: evaluate(one), repeats=5)
            tp = median_seconds(lambda: evaluate(one, "polyhedral", sides=SIDES), repeats=1, warmup=0)
            t_ell.append(te)
            t_poly.append(tp)
            rows.append([int(i), fingers, bool(ell.force_closure), float(ell.quality), format_seconds(te),
                         bool(poly.force_closure), float(poly.quality), format_seconds(tp)])
        lines.append(text_table(headers, rows))
        ratio = np.mean(t_poly) / np.mean(t_ell)
        lines.append(f"{fingers} contacts: ellipsoid {format_seconds(float(np.mean(t_ell)))} per grasp, "
                     f"polyhedral {format_seconds(float(np.mean(t_poly)))} per grasp, {ratio:.0f}x faster (same run)")
        lines.append("")
    return "\n".join(lines)
