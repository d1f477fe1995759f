"""Per-contact force scalings t_i in (0, 1]: a contact's cone model scaled by t_i (its max force
times t_i) still lies in its friction cone, so any t keeps a model as sound as it was; searching t
balances the contacts' ellipsoid centres, which the paper's fixed-size models cannot do."""

from __future__ import annotations

from typing import Callable

import numpy as np


def search_scalings(objective: Callable[[np.ndarray], np.ndarray], batch: int, contacts: int, rounds: int = 8,
                    lowest: np.ndarray | None = None) -> np.ndarray:
    """Scalings t (batch, contacts), max 1, that lower ``objective(t) -> (batch,)``.

    Coordinate-wise multiplicative search: each contact's t tried x f and / f (f = 2 at first),
    renormalised to max 1, kept where the objective falls; f goes to sqrt(f) where nothing helped.
    ``lowest`` (batch, contacts): a floor for t (min_force / max_force).
    """
    t = np.ones((batch, contacts))
    value = objective(t)
    factor = np.full(batch, 2.0)
    for _ in range(rounds):
        improved = np.zeros(batch, dtype=bool)
        for i in range(contacts):
            for f in (factor, 1.0 / factor):
                trial = t.copy()
                trial[:, i] *= f
                trial /= trial.max(axis=1, keepdims=True)
                if lowest is not None:
                    trial = np.maximum(trial, lowest)
                v = objective(trial)
                better = v < value
                t = np.where(better[:, None], trial, t)
                value = np.where(better, v, value)
                improved |= better
        factor = np.where(improved, factor, np.sqrt(factor))
    return t
