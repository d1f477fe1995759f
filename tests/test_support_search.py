"""The exact method's direction search (methods/_support.py): the ranking that every layout shares,
and the local search run to convergence."""

import numpy as np

from ellipgrasp import Grasp
from ellipgrasp.methods._support import RANK_QUANTUM, lowest_first
from ellipgrasp.methods.exact import search_directions, support_function


def test_lowest_first_rounds_to_the_quantum_of_each_grasp():
    """Values within RANK_QUANTUM x (that grasp's summed max force) of each other tie and keep index
    order; values farther apart are ordered. Row 0 sums to 1 (quantum 1e-12), row 1 to 4 (4e-12)."""
    assert RANK_QUANTUM == 1e-12
    h = np.array([[1.0 + 2e-12, 1.0 + 3e-13, 1.0, 0.5],  # 1 and 2 tie; 0 is 2 quanta above them
                  [1.0 + 1e-12, 1.0, 1.0 + 2e-11, 0.5]])  # 0 and 1 tie (a quarter quantum apart)
    fmax = np.array([[0.5, 0.5], [1.0, 3.0]])
    np.testing.assert_array_equal(lowest_first(h, fmax), [[3, 1, 2, 0], [3, 0, 1, 2]])
    np.testing.assert_array_equal(lowest_first(h[1:], fmax[1:]), [[3, 0, 1, 2]])  # alone as in a batch


def test_local_search_runs_to_convergence():
    """With rounds to spare every step falls below 1e-9 and the search stops: more rounds give the
    same answer bit for bit, and that answer is no higher than the lowest of 200,000 directions
    sampled on the sphere of a planar grasp (D = 3)."""
    angles = np.array([[0.3, 1.9, 3.6], [0.5, 2.4, 3.9]])  # three contacts on the unit circle
    points = np.stack([np.cos(angles), np.sin(angles)], axis=-1)
    g = Grasp(points, -points, friction=0.7, max_force=2.0)
    values, directions = search_directions(g, samples=50, starts=2, rounds=400, seed=1)
    more, more_directions = search_directions(g, samples=50, starts=2, rounds=800, seed=1)
    np.testing.assert_array_equal(values, more)
    np.testing.assert_array_equal(directions, more_directions)
    u = np.random.default_rng(0).normal(size=(200_000, 3))
    u /= np.linalg.norm(u, axis=1, keepdims=True)
    brute = support_function(g, u).min(axis=1)
    assert np.all(values.min(axis=1) <= brute + 1e-9)
    assert np.all(values.min(axis=1) >= brute - 0.02)  # sampling 200,000 directions gets within 0.02 of it
