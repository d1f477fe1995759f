"""The 2-D study (Figs. 4, 7, 8): two fingers on a circle, force-only wrench space."""

from __future__ import annotations

import numpy as np

from ellipgrasp.evaluation import evaluate
from ellipgrasp.studies.paper import (
    PLANAR_FRICTION,
    PLANAR_MAX_FORCE,
    PLANAR_MIN_FORCE,
    planar_study_grasp,
    switching_angle,
)


def planar_study(step_deg: float = 1.0, tolerance_deg: float = 0.01) -> dict:
    """Sweep alpha over [0, 180] and bisect the switching angle of both methods.

    Returns
    -------
    dict with ``alpha_deg`` (list), per method ``force_closure`` and ``quality`` lists,
    ``switching_angle_deg`` per method, and the settings.
    """
    alphas = np.arange(0.0, 180.0 + 1e-9, step_deg)
    sweep = {}
    for method in ("ellipsoid", "polyhedral"):
        ev = evaluate(planar_study_grasp(alphas, method), method, space="force")
        sweep[method] = {"force_closure": ev.force_closure.tolist(), "quality": ev.quality.tolist()}
    switching = {method: switching_angle(method, tolerance_deg) for method in ("ellipsoid", "polyhedral")}
    switching["polyhedral_lp"] = switching_angle("polyhedral", tolerance_deg, test="lp")
    return {
        "settings": {
            "friction": PLANAR_FRICTION,
            "max_force": PLANAR_MAX_FORCE,
            "polyhedral_min_force": PLANAR_MIN_FORCE,
            "ellipsoid_cone": "paper (Eqs. 15-16)",
            "space": "force",
            "step_deg": step_deg,
            "tolerance_deg": tolerance_deg,
        },
        "alpha_deg": alphas.tolist(),
        "sweep": sweep,
        "switching_angle_deg": switching,
        "paper_switching_angle_deg": 120.0,
    }
