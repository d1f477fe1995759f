"""methods._conic: Clarabel's outcomes as values (solved, infeasible, undecided) and its retry settings."""

import numpy as np
import pytest
import scipy.sparse as sp

from ellipgrasp.methods import _conic


def _lp(lower):
    """min x_1 + x_2 subject to x >= lower, as A x + s = b with s >= 0 (A = -I, b = -lower)."""
    import clarabel

    return (sp.csc_matrix((2, 2)), np.ones(2), sp.csc_matrix(-np.eye(2)), -np.asarray(lower, dtype=float),
            [clarabel.NonnegativeConeT(2)])


def test_a_feasible_program_is_solved_at_its_optimum():
    outcome, x = _conic.clarabel_solve(*_lp([1.0, 2.0]))
    assert outcome == "solved"
    np.testing.assert_allclose(x, [1.0, 2.0], atol=1e-7)


def test_an_infeasible_program_is_reported_not_raised():
    """x >= 1 and -x >= 0 (x <= 0) at once: primal infeasible, certified by Clarabel."""
    import clarabel

    P, q = sp.csc_matrix((1, 1)), np.ones(1)
    A, b = sp.csc_matrix(np.array([[-1.0], [1.0]])), np.array([-1.0, 0.0])
    assert _conic.clarabel_solve(P, q, A, b, [clarabel.NonnegativeConeT(2)]) == ("infeasible", None)


@pytest.mark.parametrize("settings, expected", [(({"max_iter": 1}, {"max_iter": 1}), "undecided"),
                                                (({"max_iter": 1}, {"no_such_setting": 3}), "solved")])
def test_the_retry_settings_are_applied_in_turn(monkeypatch, settings, expected):
    """Each retry runs with its own settings: one iteration is too few for this program, so two
    one-iteration tries leave it undecided; a second try with the defaults (a name Clarabel does not
    have is skipped) solves it."""
    monkeypatch.setattr(_conic, "_RETRY_SETTINGS", settings)
    outcome, x = _conic.clarabel_solve(*_lp([1.0, 2.0]))
    assert outcome == expected
    assert (x is None) == (expected == "undecided")


@pytest.mark.parametrize("status, expected", [("AlmostSolved", "solved"), ("SolverStatus.AlmostSolved", "solved"),
                                              ("AlmostPrimalInfeasible", "infeasible"),
                                              ("NumericalError", "undecided")])
def test_statuses_at_reduced_accuracy_count_as_answers(monkeypatch, status, expected):
    """Clarabel's reduced-accuracy statuses (rare on these programs, so a stand-in solver reports
    them) are answers: AlmostSolved a solution, AlmostPrimalInfeasible infeasibility, with or
    without the enum's prefix; a numerical error on every retry leaves the program undecided."""
    import clarabel

    class Solution:
        def __init__(self):
            self.status, self.x = status, [1.0, 2.0]

    class Solver:
        def __init__(self, *args):
            pass

        def solve(self):
            return Solution()

    monkeypatch.setattr(clarabel, "DefaultSolver", Solver)
    outcome, x = _conic.clarabel_solve(*_lp([1.0, 2.0]))
    assert outcome == expected
    assert (x is None) == (expected != "solved")
