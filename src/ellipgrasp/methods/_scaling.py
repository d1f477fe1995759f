"""Per-contact force scalings t_i in (0, 1]: a contact's cone model scaled by t_i (its max force
times t_i) still lies in its friction cone, so any t keeps a model as sound as it was; searching t
balances the contacts' ellipsoid centres, which the paper's fixed-size models cannot do."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np


def search_scalings(objective: Callable[[np.ndarray], np.ndarray], batch: int, contacts: int, rounds: int = 8,
                    lowest: np.ndarray | None = None) -> np.ndarray:
    """Scalings t (batch, contacts), max 1, that lower ``objective(t) -> (batch,)``.

    Each round tries every contact's t times f and divided by f (f = 2 at first) from the same
    point, renormalised to max 1 and floored at ``lowest`` (batch, contacts; e.g. min_force /
    max_force), then also the point that takes every contact's improving move at once; the best of
    these replaces t where it lowers the objective, and f goes to sqrt(f) where nothing helped.
    All trials of a round start from the same t, so the result does not depend on the order of
    the contacts (2 m + 1 objective calls a round).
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
        pair = values.reshape(contacts, 2, batch)
        side = np.argmin(pair, axis=1)  # (contacts, batch): the better move of each contact
        gain = np.take_along_axis(pair, side[:, None, :], axis=1)[:, 0] < value  # (contacts, batch)
        combined = t.copy()
        for i in range(contacts):
            move = np.where(side[i] == 0, factor, 1.0 / factor)
            combined[:, i] *= np.where(gain[i], move, 1.0)
        combined = _normalised(combined, lowest)
        best = np.argmin(values, axis=0)
        best_value = values[best, rows]
        combined_value = objective(combined)
        use_combined = combined_value < best_value
        candidate = np.where(use_combined[:, None], combined, trials[best, rows])
        candidate_value = np.where(use_combined, combined_value, best_value)
        better = candidate_value < value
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
