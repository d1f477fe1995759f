"""`ellipgrasp bench --quick --json` reports every figure; streaming and sampling helpers."""

import json

import numpy as np
import pytest

from ellipgrasp import evaluate, evaluate_stream
from ellipgrasp.cli import main
from ellipgrasp.mesh import distinct_choices
from ellipgrasp.testing import random_grasps


@pytest.fixture
def small_quick_bench(monkeypatch):
    """``--quick`` with smaller batches still (the keys do not depend on the sizes; this keeps the test
    to seconds on a busy 2-core machine)."""
    from ellipgrasp.studies import bench, bench_accurate, bench_workloads

    monkeypatch.setattr(bench, "QUICK", {"batch": {3: 4_000, 4: 4_000, 5: 2_000}, "polyhedral": {3: 1, 4: 1, 5: 0},
                                         "stream": 200_000, "soft": {2: 4_000, 4: 4_000},
                                         "soft_polyhedral": {2: 1, 4: 0}})
    monkeypatch.setitem(bench.METHOD_GRASPS, True, 1)
    monkeypatch.setitem(bench_workloads.SIZES, "quick", {"grasps": 1_000, "polyhedral": 0})
    monkeypatch.setitem(bench_accurate.SIZES, "quick", {"grasps": 20, "repeats": 1})


@pytest.mark.slow
def test_bench_quick_json_has_every_figure(capsys, small_quick_bench):
    """The JSON object has the documented keys, keyed by contact count, with positive values."""
    assert main(["bench", "--quick", "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    for key in ("grasps_per_second", "fc_only_grasps_per_second"):
        assert set(data[key]) == {"3", "4", "5"} and all(v > 0 for v in data[key].values())
    assert set(data["polyhedral_seconds_per_grasp"]) == {"3", "4"}
    for m in ("3", "4"):
        assert data["speedup_vs_polyhedral"][m] == data["polyhedral_seconds_per_grasp"][m] * data["grasps_per_second"][m]
        assert data["speedup_vs_polyhedral"][m] > 0  # how large: measured by the bench, not asserted
    assert data["single_grasp_us"] > 0 and 0 < data["peak_memory_mb"] < 4096
    assert data["stream"]["grasps"] == 200_000
    soft = data["soft"]["rows"]
    assert set(soft) == {"2", "4"} and all(r["grasps_per_second"] > 0 for r in soft.values())
    assert soft["2"]["polyhedral_seconds_per_grasp"] > 0 and "polyhedral_seconds_per_grasp" not in soft["4"]
    rows = data["workloads"]  # 4 objects x 2 samplers x 3 contact counts, and a soft row per object
    assert len(rows) == 28 and {r["sampler"] for r in rows} == {"antipodal", "facet"}
    assert {r["contacts"] for r in rows} == {3, 4, 5} and sum(r["contact"] == "soft" for r in rows) == 4
    for r in rows:
        assert r["grasps_per_second"] > 0 and r["fc_only_grasps_per_second"] > 0 and r["full_values_grasps_per_second"] > 0
        assert 0.0 <= r["force_closure_share"] <= 1.0 and 0.0 <= r["reference_share"] <= 1.0
    antipodal = [r["force_closure_share"] for r in rows if r["sampler"] == "antipodal" and r["contacts"] == 4]
    assert min(antipodal) > 0.5  # the planner workloads are mostly force closure
    assert set(data["workload_spread"]["grasps_per_second"]) == {"3", "4", "5"}
    methods = data["methods"]["rows"]  # the slower methods, one grasp and a batch
    assert set(methods) == {"sound", "exact", "polyhedral, hull", "polyhedral, LP (no hull)"}
    assert all(r["single_s"] > 0 and r["batch_s_per_grasp"] > 0 for r in methods.values())


def test_warmup_compiles_or_loads_every_path(capsys):
    """``ellipgrasp warmup`` runs every kernel path and names each on stderr."""
    from ellipgrasp.studies.warmup import warmup_paths

    assert main(["warmup"]) == 0
    captured = capsys.readouterr()
    assert "kernels compiled or loaded in" in captured.out
    assert all(name in captured.err for name, _ in warmup_paths())


def test_evaluate_stream_equals_one_batch():
    """Chunks through evaluate_stream give what one batch gives."""
    g = random_grasps(300, 4, seed=2)
    whole = evaluate(g, early_rejection=True)
    parts = list(evaluate_stream((g[i:i + 100] for i in range(0, 300, 100)), early_rejection=True))
    np.testing.assert_array_equal(np.concatenate([p.force_closure for p in parts]), whole.force_closure)
    np.testing.assert_allclose(np.concatenate([p.quality for p in parts]), whole.quality, rtol=1e-12)


def test_distinct_choices_rows_have_no_repeats():
    """Every row holds distinct indices, sparse and dense alike."""
    rng = np.random.default_rng(0)
    for population, size in ((50, 5), (6, 5)):
        rows = distinct_choices(rng, population, size, 2000)
        assert rows.shape == (2000, size) and rows.min() >= 0 and rows.max() < population
        assert all(len(set(r)) == size for r in rows)
    # redrawn rows (7 in 10 rows of 5 draws from 10 have a repeat) are uniform too: each value in a
    # given column of a tenth of the rows
    rows = distinct_choices(rng, 10, 5, 20_000)
    shares = np.stack([np.mean(rows == value, axis=0) for value in range(10)])
    np.testing.assert_allclose(shares, 0.1, atol=0.01)


def test_evaluate_stream_passes_the_method_on():
    """evaluate_stream(chunks, method) evaluates each chunk with that method (here the polyhedral LP
    verdict, which differs from the default method on some of these grasps)."""
    g = random_grasps(40, 4, seed=5)
    parts = list(evaluate_stream((g[i:i + 20] for i in (0, 20)), "polyhedral", test="lp"))
    assert [p.method for p in parts] == ["polyhedral", "polyhedral"]
    np.testing.assert_array_equal(np.concatenate([p.force_closure for p in parts]),
                                  evaluate(g, "polyhedral", test="lp").force_closure)


def test_the_kernel_profile_prints_every_workload_and_the_one_grasp_split():
    """benchmarks/profile_kernels.py on small batches: a row per 4-contact planner workload (4 objects x
    2 samplers) with a time per mode for its force-closure and rejected grasps, and one grasp's split
    into the kernel and the Python around it (how large: the script's business)."""
    import subprocess
    import sys
    from pathlib import Path

    script = Path(__file__).resolve().parents[1] / "benchmarks" / "profile_kernels.py"
    out = subprocess.run([sys.executable, str(script), "--grasps", "400"], capture_output=True, text=True,
                         timeout=600, check=True).stdout
    objects = {"Stanford", "icosphere", "box", "cylinder", "capsule"}  # the bunny, or its stand-in
    rows = [line for line in out.splitlines() if line.split()[:1] and line.split()[0] in objects]
    assert len(rows) == 8 and {line.split()[0] for line in rows} >= {"box", "cylinder", "capsule"}
    assert all(line.count(" / ") == 4 for line in rows)  # four modes, force closure / rejected
    assert "of which the kernel call" in out and "the Python around it" in out
