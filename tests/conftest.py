"""Hypothesis profiles, the outcome counts of the laws, the rng fixture and an asymmetric object
(shared grasps: ellipgrasp.testing)."""

import collections
import functools
import json
import os
from pathlib import Path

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


@functools.cache
def _mutmut_durations() -> dict:
    """Test node id -> seconds in mutmut's clean run (its stats file, in the folder the tests run in)."""
    stats = Path("mutmut-stats.json")
    return json.loads(stats.read_text()).get("duration_by_test", {}) if stats.is_file() else {}


#: Why the tests marked ``dask`` are skipped with a mutant switched on.
FORKED_DASK = ("mutmut runs each mutant in a process forked from one that has run Dask, whose threads do not "
               "survive the fork: Dask then waits forever")


def pytest_collection_modifyitems(items):
    """Under mutmut, with a mutant switched on: the tests that start Dask skipped (:data:`FORKED_DASK`;
    they would hang until mutmut's timeout, which counts as a kill), and the quickest tests first
    (mutmut runs with -x, so a killed mutant costs the time up to its first failing test, and mutmut
    passes the tests in no particular order), file by file so that module fixtures are made once."""
    if "__mutmut_" not in os.environ.get("MUTANT_UNDER_TEST", ""):
        return
    for item in items:
        if item.get_closest_marker("dask"):
            item.add_marker(pytest.mark.skip(reason=FORKED_DASK))
    if not (durations := _mutmut_durations()):
        return
    files: dict = collections.defaultdict(list)
    for item in items:
        files[item.nodeid.split("::")[0]].append(item)

    def cost(item):
        return durations.get(item.nodeid, float("inf"))

    groups = sorted(files.values(), key=lambda group: min(map(cost, group)))
    items[:] = [item for group in groups for item in sorted(group, key=cost)]


@pytest.fixture
def rng():
    return np.random.default_rng(1234)


@pytest.fixture(scope="session")
def lump():
    """An object with no symmetry (the hull of 40 seeded points, about 12 cm across): a planner's
    top list on it has no tied grasps, whose order the compiled kernels' last bits could swap
    between calls (mirror images on a box or capsule)."""
    import trimesh

    from ellipgrasp.mesh import mesh_object

    points = np.random.default_rng(3).normal(size=(40, 3)) * [0.02, 0.025, 0.03]
    return mesh_object(trimesh.convex.convex_hull(points), "lump")
