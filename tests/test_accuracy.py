"""The accuracy study: its comparison arithmetic and the quick command."""

import json
import os
from types import SimpleNamespace

import numpy as np
import pytest

from ellipgrasp.cli import main
from ellipgrasp.studies.accuracy import compare


def test_compare_counts_by_hand():
    fast = SimpleNamespace(force_closure=np.array([True, True, False, False, True]),
                           quality=np.array([1.0, 2.0, -1.0, 0.0, 3.0]))
    exact = SimpleNamespace(force_closure=np.array([True, False, True, False, True]),
                            quality=np.array([2.0, 0.0, 1.0, 0.0, 5.0]))
    out = compare(fast, exact)
    assert out["agreement"] == pytest.approx(3 / 5)
    assert out["false_positive_rate"] == pytest.approx(1 / 5)
    assert out["false_negative_rate"] == pytest.approx(1 / 5)
    assert out["both_fc"] == 2 and out["pearson"] is None  # fewer than 3 pairs


@pytest.mark.slow
def test_quick_study_writes_report(tmp_path, capsys):
    out = tmp_path / "acc"
    assert main(["accuracy", "--quick", "--out", str(out), "--no-progress"]) == 0
    results = json.loads((out / "results.json").read_text())
    from ellipgrasp.studies.accuracy import MODELS

    assert [h["model"] for h in results["headline"]] == list(MODELS)
    assert [h["model"] for h in results["headline_antipodal"]] == list(MODELS)
    assert {r["sampler"] for r in results["rows"]} == {"facet", "antipodal"}
    antipodal = [r for r in results["rows"] if r["sampler"] == "antipodal"]
    facet = [r for r in results["rows"] if r["sampler"] == "facet"]
    assert sum(r["exact_fc"] for r in antipodal) > sum(r["exact_fc"] for r in facet)  # mostly force closure
    shares = [r["exact_certified_share"] for r in results["rows"] if r["exact_certified_share"] is not None]
    assert shares and all(0.0 < x <= 1.0 + 1e-12 for x in shares)  # a lower bound over an upper bound
    sound = [r for r in results["rows"] if r["model"].startswith("sound")]
    assert all(r["false_positive_rate"] == 0.0 for r in sound)
    assert "Headline" in (out / "report.md").read_text() and "## Soft contacts" in (out / "report.md").read_text()
    soft = results["soft_rows"]
    assert {r["contacts"] for r in soft} == {2} and all(r["grasps"] == 30 for r in soft)
    assert all(r["false_positive_rate"] == 0.0 for r in soft if r["model"].startswith("sound"))
    assert all(os.path.isfile(out / f) for f in results["figures"].values())
    assert "agreement" in capsys.readouterr().out
