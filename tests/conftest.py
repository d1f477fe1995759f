"""Hypothesis profiles, the outcome counts of the laws and the rng fixture (shared grasps: ellipgrasp.testing)."""

import collections
import os

import numpy as np
import pytest
from hypothesis import HealthCheck, settings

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


@pytest.fixture
def rng():
    return np.random.default_rng(1234)
