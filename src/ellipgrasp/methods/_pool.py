"""Per-grasp work (qhull hulls, linear and cone programs) spread over the cores by threads: the
solvers release the GIL while they run."""

from __future__ import annotations

import os
from collections.abc import Callable, Sequence
from concurrent.futures import ThreadPoolExecutor
from typing import Any, TypeVar

import numpy as np

T = TypeVar("T")

#: Threads for per-grasp solver work: the cores this process may run on.
SOLVER_THREADS = max(1, len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count() or 1)
_POOL: list[ThreadPoolExecutor] = []
# A forked child has none of the parent's threads: it starts a pool of its own (else its work would
# wait forever on the parent's queue).
os.register_at_fork(after_in_child=_POOL.clear)


def map_grasps(work: Callable[[Any], T], items: Sequence[Any] | np.ndarray) -> list[T]:
    """[work(item) for item in items], in order, on :data:`SOLVER_THREADS` threads when there are
    several items (an exception in one item is raised here)."""
    if len(items) < 2 or SOLVER_THREADS < 2:
        return [work(item) for item in items]
    if not _POOL:
        _POOL.append(ThreadPoolExecutor(SOLVER_THREADS, thread_name_prefix="ellipgrasp-solver"))
    return list(_POOL[0].map(work, items))
