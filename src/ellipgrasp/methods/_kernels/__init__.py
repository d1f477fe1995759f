"""Compiled (numba) kernels of the ellipsoid method: one pass per grasp, no eigen-decomposition.

- The verdict (and the summary mode's e, d1 and pruning bound) uses a Cholesky factor of
  ``S = A_j^-1``: ``e = c^T A c = |L^-1 c|^2``, ``e < m`` with early rejection at the first failure;
  d1 along ``h = A c`` (Eq. 25): ``b = |h|``, ``a = |L^-1 h|^2 / |h|^2`` (Eq. 27).
- The roots work on S's Householder tridiagonal form T = Q^T S Q (every measure is invariant under
  Q), where a shifted factorisation costs O(D):
  d2's confocal root s of ``c^T (S - s I)^-1 c = m`` (Eq. 30) by a one-pole model fitted to f, f'
  and f'' (third order), bracketed by the sign of f - m and by failed factorisations; the exact
  distance's t with ``z^T S z = m``, ``z = (S + t I)^-1 c`` (the Lagrange condition, docs/method.md), by a
  double-pole model of ``F(t) = z^T S z``, started from the values at t = 0 that the unshifted
  factor gives; distance ``|t| |z|``.

A grasp whose matrices are (nearly) singular, or whose root iteration does not settle (or settles
within POLE_GAP of a pole, where rounding would show), gets status 1 and is recomputed by the reference
implementation (numpy, eigen-decomposition).
"""

from ellipgrasp.methods._kernels import notice  # noqa: F401  (registers the first-compile line)
from ellipgrasp.methods._kernels.driver import FULL, MODELS, PARALLEL_FROM, SUMMARY, VERDICT, run
from ellipgrasp.methods._kernels.roots import POLE_GAP

__all__ = ["FULL", "MODELS", "PARALLEL_FROM", "POLE_GAP", "SUMMARY", "VERDICT", "run"]
