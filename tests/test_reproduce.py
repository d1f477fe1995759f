"""`ellipgrasp reproduce --quick`: the report, figures and JSON, with sane numbers."""

import json

import pytest

from ellipgrasp.cli import main

pytest.importorskip("pybullet_data", reason="the paper extra (pybullet) provides the Stanford bunny")
pytestmark = pytest.mark.slow  # a study smoke test: runs in make test


@pytest.fixture(scope="module")
def quick_report(tmp_path_factory):
    """``--quick`` with fewer grasps still (what the tests check does not depend on the sizes; the
    hulls of 4-contact grasps take a second each)."""
    from ellipgrasp.studies.reproduce import report

    out = tmp_path_factory.mktemp("report")
    smaller = {"table_grasps": 2, "agreement_grasps": 80, "hull_grasps": 3, "zero_checks": 1, "step_deg": 5.0}
    with pytest.MonkeyPatch.context() as patch:
        patch.setattr(report, "QUICK", smaller)
        assert main(["reproduce", "--out", str(out), "--quick", "--no-progress"]) == 0
    return out


def test_quick_report_writes_files(quick_report):
    """report.md, results.json and the five figures exist and the report links them."""
    report = (quick_report / "report.md").read_text()
    for name in ("fig4.png", "fig8_gws.png", "fig8_quality.png", "fig10.png", "fig11.png"):
        assert (quick_report / name).stat().st_size > 10_000
        assert f"({name})" in report
    assert "Where we differ from the paper" in report and "Table I" in report


def test_quick_report_numbers_are_sane(quick_report):
    """Switching angles within 0.1 deg of 120, timings positive and their ratio consistent (which
    method is faster is measured by the bench, not asserted by a test), shares in [0, 1]."""
    results = json.loads((quick_report / "results.json").read_text())
    sw = results["switching_angle_deg"]
    for method in ("ellipsoid", "polyhedral", "polyhedral_lp"):
        assert abs(sw[method] - 120.0) < 0.1
    for m in ("3", "4"):
        row = results["table1"]["rows"][m]
        assert 0 < row["ellipsoid_seconds"] and 0 < row["polyhedral_seconds"]  # how fast: the bench's business
        assert row["ratio"] == pytest.approx(row["polyhedral_seconds"] / row["ellipsoid_seconds"], rel=1e-12)
    assert 0 < results["table1"]["quick_rejection_seconds"]  # its ratio to a full evaluation depends on the load
    spatial = results["spatial"]
    assert 0.5 < spatial["agreement"] <= 1.0
    assert sum(spatial["confusion"].values()) == spatial["grasps"]
    assert spatial["hull_equals_lp"] == spatial["hulls"] > 0
    assert results["machine"]["cores"] >= 1 and results["settings"]["quick"]


def test_missing_bunny_extra_names_it(monkeypatch):
    """Without pybullet the bunny loader says which extra to install."""
    import builtins

    from ellipgrasp.mesh import bunny_path

    real_import = builtins.__import__

    def fake_import(name, *args, **kwargs):
        if name == "pybullet_data":
            raise ImportError(name)
        return real_import(name, *args, **kwargs)

    monkeypatch.setattr(builtins, "__import__", fake_import)
    with pytest.raises(ValueError, match=r"pip install 'ellipgrasp\[paper\]'"):
        bunny_path()
