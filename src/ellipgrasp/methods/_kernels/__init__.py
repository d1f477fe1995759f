"""Compiled (numba) kernels of the ellipsoid method: one pass per grasp, no eigen-decomposition
(formulas and the special cases: docs/method.md#implementation).

- Verdict and verdict + d_min of spatial batches run over lanes of 64 grasps (``lanes``,
  ``lane_passes``): an LDL^T factor of ``S = A_j^-1`` per combination, ``e = c^T A c``, ``e < m`` with
  early rejection; d1 along ``h = A c``; d2 only where the trace bound of the exact distance is below
  the grasp's smallest d1, its confocal roots queued and iterated side by side (``lane_roots``).
- Every value, and grasps given as per-contact terms, run one grasp at a time (``combination``):
  the roots on S's Householder tridiagonal form T = Q^T S Q (every measure is invariant under Q),
  where a shifted factorisation costs O(D): d2's confocal root of ``c^T (S - s I)^-1 c = m`` (Eq. 30)
  by a one-pole model (``roots.confocal``), the exact distance by a double-pole model of
  ``F(t) = z^T S z``, ``z = (S + t I)^-1 c`` (``roots.distance``), checked against its bounds.
- A confocal root or an exact-distance multiplier at the pole is solved by deflation, and a
  combination centred on the origin takes its shortest-axis distance (``pole``).
- Fewer than ``LANES_FROM`` spatial grasps with early rejection run one at a time (``grasp_summary``).
- Beside the ellipsoid method: the exact method's direction search (``support``) and the sound
  method's scaling searches and optimal weights (``scalings``), one grasp per thread.

A grasp whose matrices are (nearly) singular, or whose remaining roots do not settle, gets status 1
and is recomputed by the reference implementation (numpy, eigen-decomposition); ``compiled.COUNTS``
counts them. Batches are split over threads (the kernels release the GIL); ``notice`` prints one
line when a kernel first compiles.
"""

from ellipgrasp.methods._kernels import notice  # noqa: F401  (registers the first-compile line)
from ellipgrasp.methods._kernels.driver import FULL, MODELS, PARALLEL_FROM, SUMMARY, VERDICT, run
from ellipgrasp.methods._kernels.roots import POLE_GAP

__all__ = ["FULL", "MODELS", "PARALLEL_FROM", "POLE_GAP", "SUMMARY", "VERDICT", "run"]
