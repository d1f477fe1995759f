"""Per-contact force scalings t_i in (0, 1]: a contact's cone model scaled by t_i (its max force
times t_i) still lies in its friction cone, so any t keeps a model as sound as it was; searching t
balances the contacts' ellipsoid centres, which the paper's fixed-size models cannot do."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

#: A move must lower the objective by this share to count: the objectives are computed to about
#: 1e-11 (compiled and numpy differ there), and a contact whose scaling leaves the objective flat
#: (its weight at the floor) would otherwise be moved by rounding, differently in each.
IMPROVE = 1e-9


def lower(a, b):
    """a < b by more than :data:`IMPROVE` of |b| (elementwise; any finite a is lower than b = inf)."""
    a, b = np.asarray(a), np.asarray(b)
    with np.errstate(invalid="ignore"):
        return np.where(np.isfinite(b), a < b - IMPROVE * np.abs(b), a < b)


def search_scalings(objective: Callable[[np.ndarray], np.ndarray], batch: int, contacts: int, rounds: int = 8,
                    lowest: np.ndarray | None = None) -> np.ndarray:
    """Scalings t (batch, contacts), max 1, that lower ``objective(t) -> (batch,)``.

    Each round tries every contact's t times f and divided by f (f = 2 at first) from the same
    point, renormalised to max 1 and floored at ``lowest`` (batch, contacts; e.g. min_force /
    max_force), then also the point that takes every contact's improving move at once; the best of
    these replaces t where it lowers the objective, and f goes to sqrt(f) where nothing helped.
    Every comparison asks for a gain of :data:`IMPROVE` (ties go to the first trial). All trials of
    a round start from the same t, so the result does not depend on the order of the contacts
    (2 m + 1 objective calls a round).
    """
    t = np.ones((batch, contacts))
    if lowest is not None:
        t = np.maximum(t, lowest)
    value = objective(t)
    factor = np.full(batch, 2.0)
    rows = np.arange(batch)
    for _ in range(rounds):
        trials = np.empty((2 * contacts, batch, contacts))
        values = np.empty((2 * contacts, batch))
        for i in range(contacts):
            for k, f in enumerate((factor, 1.0 / factor)):
                trials[2 * i + k] = _moved(t, i, f, lowest)
                values[2 * i + k] = objective(trials[2 * i + k])
        combined = t.copy()
        for i in range(contacts):
            side = lower(values[2 * i + 1], values[2 * i])  # the better move of contact i: 1 = divide
            move_value = np.where(side, values[2 * i + 1], values[2 * i])
            combined[:, i] *= np.where(lower(move_value, value), np.where(side, 1.0 / factor, factor), 1.0)
        combined = _normalised(combined, lowest)
        best = np.zeros(batch, dtype=np.intp)
        for j in range(1, 2 * contacts):
            best = np.where(lower(values[j], values[best, rows]), j, best)
        best_value = values[best, rows]
        combined_value = objective(combined)
        use_combined = lower(combined_value, best_value)
        candidate = np.where(use_combined[:, None], combined, trials[best, rows])
        candidate_value = np.where(use_combined, combined_value, best_value)
        better = lower(candidate_value, value)
        t = np.where(better[:, None], candidate, t)
        value = np.where(better, candidate_value, value)
        factor = np.where(better, factor, np.sqrt(factor))
    return t


def _normalised(t: np.ndarray, lowest: np.ndarray | None) -> np.ndarray:
    """t scaled to max 1 per grasp, floored at ``lowest``."""
    t = t / t.max(axis=1, keepdims=True)
    return t if lowest is None else np.maximum(t, lowest)


def _moved(t: np.ndarray, i: int, factor: np.ndarray, lowest: np.ndarray | None) -> np.ndarray:
    """t with contact i's scaling multiplied by ``factor`` (batch,), renormalised."""
    trial = t.copy()
    trial[:, i] *= factor
    return _normalised(trial, lowest)
