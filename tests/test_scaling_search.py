"""The per-contact scaling search shared by the ellipsoid and sound methods (methods/_scaling.py),
on objectives whose path is followed by hand."""

import warnings

import numpy as np

from ellipgrasp.methods._scaling import IMPROVE, lower, search_scalings


def test_lower_asks_for_a_relative_gain():
    """a is lower than b only by more than IMPROVE |b| (1e-9); any finite a is lower than b = inf,
    and inf is not lower than inf (silently)."""
    assert IMPROVE == 1e-9
    a = np.array([1.0 - 1e-10, 1.0 - 2e-9, 10.0 - 5e-9, 10.0 - 2e-8, 5.0, np.inf, -3.0])
    b = np.array([1.0, 1.0, 10.0, 10.0, np.inf, np.inf, -3.0 + 1e-8])
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # inf - inf: no "invalid value" warning reaches the caller
        result = lower(a, b)
    assert result.dtype == bool
    np.testing.assert_array_equal(result, [False, True, False, True, True, False, True])


def test_search_halves_the_one_contact_that_matters():
    """objective(t) = |t_1 - 2^-20|: each round the combined move (contact 0 times 2, contact 1 over 2,
    renormalised to max 1) quarters t_1 while t_0 stays 1, so the default 8 rounds end at t = (1, 2^-16)
    exactly; floored at lowest = (0, 0.01), t_1 stops at the floor."""
    objective = lambda t: np.abs(t[:, 1] - 2.0**-20)
    np.testing.assert_array_equal(search_scalings(objective, 1, 2), [[1.0, 2.0**-16]])
    np.testing.assert_array_equal(search_scalings(objective, 1, 2, rounds=3), [[1.0, 2.0**-6]])
    floored = search_scalings(objective, 1, 2, rounds=8, lowest=np.array([[0.0, 0.01]]))
    np.testing.assert_array_equal(floored, [[1.0, 0.01]])


def test_search_takes_the_best_single_move_and_keeps_grasps_apart():
    """Two grasps in one batch: the first gains only from t_0 / 2 (objective |t_0 - 1/2|), reached in
    one move and kept after; the second gains nothing (a constant) and keeps t = (1, 1, 1)."""
    def objective(t):
        return np.where(np.arange(len(t)) == 0, np.abs(t[:, 0] - 0.5), 1.0)

    np.testing.assert_array_equal(search_scalings(objective, 2, 3, rounds=5), [[0.5, 1.0, 1.0], [1.0, 1.0, 1.0]])
