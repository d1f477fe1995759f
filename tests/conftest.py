"""Shared helpers: seeded random grasps, Hypothesis profiles and the outcome counts of the laws."""

import collections
import os

import numpy as np
import pytest
from hypothesis import HealthCheck, settings

from ellipgrasp import Grasp

# "quick" runs in `make test`; "fuzz" (HYPOTHESIS_PROFILE=fuzz, `make fuzz`) is the long run.
settings.register_profile("quick", max_examples=25, deadline=None, derandomize=True,
                          suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large])
settings.register_profile("fuzz", max_examples=int(os.environ.get("FUZZ_EXAMPLES", "4000")), deadline=120_000,
                          suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large])
settings.load_profile(os.environ.get("HYPOTHESIS_PROFILE", "quick"))

#: (law, method, outcome) -> count, printed at the end of the run.
OUTCOMES: collections.Counter = collections.Counter()


def pytest_terminal_summary(terminalreporter):
    if not OUTCOMES:
        return
    terminalreporter.section("property-test outcomes (examples per law, method and outcome)")
    for (law, method, outcome), count in sorted(OUTCOMES.items()):
        terminalreporter.write_line(f"{count:8d}  {law:24s} {method:11s} {outcome}")
    examples = sum(count for (_, _, outcome), count in OUTCOMES.items() if not outcome.startswith("grasps:"))
    terminalreporter.write_line(f"{examples:8d}  examples in all (the 'grasps:' lines count the grasps in them)")


def random_grasps(count, contacts, seed=0, friction=0.5, max_force=5.0, spread=0.3, torque_scale=1.0):
    """Contacts on the unit sphere with inward normals tilted at random (spatial)."""
    rng = np.random.default_rng(seed)
    p = rng.normal(size=(count, contacts, 3))
    p /= np.linalg.norm(p, axis=-1, keepdims=True)
    n = -p + spread * rng.normal(size=p.shape)
    n /= np.linalg.norm(n, axis=-1, keepdims=True)
    return Grasp(p, n, friction, max_force=max_force, torque_scale=torque_scale)


def random_rotation(rng):
    q, r = np.linalg.qr(rng.normal(size=(3, 3)))
    q = q * np.sign(np.diag(r))
    if np.linalg.det(q) < 0:
        q[:, 0] = -q[:, 0]
    return q


@pytest.fixture
def rng():
    return np.random.default_rng(1234)
