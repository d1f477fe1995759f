"""The paper's experimental set-ups (section IV), as functions the tests and reports share."""

from __future__ import annotations

import numpy as np

from ellipgrasp.choices import Method
from ellipgrasp.evaluation import evaluate
from ellipgrasp.grasp import Grasp

#: 2-D study (Figs. 7-8): friction, maximum normal force (N), the polyhedral method's minimum.
PLANAR_FRICTION = 1.0 / np.sqrt(3.0)
PLANAR_MAX_FORCE = 5.0 * np.sqrt(3.0)
PLANAR_MIN_FORCE = 5.0 / np.sqrt(2.0)
#: 3-D study (Table I, Figs. 10-11): friction, maximum normal force (N), pyramid sides.
SPATIAL_FRICTION = 0.5
SPATIAL_MAX_FORCE = 5.0
SPATIAL_SIDES = 6


def circle_grasp(alpha_deg, min_force: float = 0.0, radius: float = 1.0) -> Grasp:
    """Two fingers on a circle whose force directions (inward normals) differ by alpha (Fig. 7).

    Parameters
    ----------
    alpha_deg : float or (...) array of angles in degrees.
    min_force : the minimum normal force (the paper gives the polyhedral cone 5 / sqrt 2 N).

    Returns
    -------
    Planar Grasp with batch shape of ``alpha_deg`` and 2 contacts.
    """
    alpha = np.radians(np.asarray(alpha_deg, dtype=np.float64))
    n1 = np.broadcast_to(np.array([0.0, 1.0]), alpha.shape + (2,))
    n2 = np.stack([np.sin(alpha), np.cos(alpha)], axis=-1)
    normals = np.stack([n1, n2], axis=-2)
    return Grasp(-radius * normals, normals, PLANAR_FRICTION, PLANAR_MAX_FORCE, min_force)


def planar_study_grasp(alpha_deg, method: str) -> Grasp:
    """The 2-D study's grasp for a method: the polyhedral cone gets the paper's minimum force."""
    return circle_grasp(alpha_deg, PLANAR_MIN_FORCE if method == "polyhedral" else 0.0)


def switching_angle(method: Method, tolerance_deg: float = 0.01, **options) -> float:
    """The angle alpha (degrees) where the 2-D study's grasp becomes force closure, by bisection.

    The verdict is taken in the force-only space; ``options`` go to :func:`evaluate`.
    """

    def closes(alpha: float) -> bool:
        return bool(evaluate(planar_study_grasp(alpha, method), method, space="force", **options).force_closure)

    lo, hi = 0.0, 180.0
    if closes(lo) or not closes(hi):
        raise ValueError(f"the 2-D study's verdict by {method!r} does not switch between 0 and 180 degrees.")
    while hi - lo > tolerance_deg:
        mid = 0.5 * (lo + hi)
        lo, hi = (lo, mid) if closes(mid) else (mid, hi)
    return 0.5 * (lo + hi)
