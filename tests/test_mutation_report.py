"""benchmarks/mutate.py's report: kill rate, explained survivors and score, on a table made by hand."""

import importlib.util
import json
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


def _mutate_module():
    spec = importlib.util.spec_from_file_location("mutate_script", ROOT / "benchmarks" / "mutate.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_report_counts_explained_survivors_and_the_score(tmp_path, monkeypatch):
    """18 killed, 1 timeout, 3 survivors (one explained as equivalent, one as not worth a test, one not
    explained), 1 not run: kill rate 19 / 22 = 86.4 %, score (equivalents out) 19 / 21 = 90.5 %; only
    the unexplained survivor is listed, by function and number."""
    mutate = _mutate_module()
    notes = tmp_path / "survivors.txt"
    notes.write_text("# comment\n"
                     "pkg.mod.x_f: 3 | equivalent | a consistent rename\n"
                     "pkg.mod.x_g: 1, 9 | not worth a test | a budget\n", encoding="utf-8")
    monkeypatch.setattr(mutate, "EXPLAINED", notes)
    statuses = {f"pkg.mod.x_f__mutmut_{k}": "killed" for k in range(10, 28)}
    statuses.update({"pkg.mod.x_f__mutmut_2": "timeout", "pkg.mod.x_f__mutmut_3": "survived",
                     "pkg.mod.x_g__mutmut_1": "survived", "pkg.mod.x_g__mutmut_5": "survived",
                     "pkg.mod.x_g__mutmut_6": "not run"})
    text = mutate.report({"pkg.mod": statuses})
    assert "| pkg.mod | 23 | 19 | 1 | 3 | 2 | 0 | 1 | 86.4 % | 90.5 % |" in text
    assert "| all | 23 | 19 | 1 | 3 | 2 | 0 | 1 | 86.4 % | 90.5 % |" in text
    listed = [line for line in text.splitlines() if line.startswith("- ")]
    assert listed == ["- pkg.mod.x_g: 1 survived (5)"]
    assert mutate.explained()["pkg.mod.x_g__mutmut_9"] == ("not worth a test", "a budget")


def test_patterns_name_only_the_mutants_without_a_result(monkeypatch, tmp_path):
    """mutmut reruns every mutant a pattern names: the script passes the matching mutants that have
    no result (or the matching survivors with --survivors, the timed-out ones with --timeouts), a
    pattern unknown to the records as it is, and nothing at all for a plain run (mutmut then skips
    every mutant with a result itself)."""
    mutate = _mutate_module()
    table = {"pkg.a": {"pkg.a.x_f__mutmut_1": "killed", "pkg.a.x_f__mutmut_2": "not run",
                       "pkg.a.x_f__mutmut_3": "survived", "pkg.a.x_g__mutmut_1": "not run"},
             "pkg.b": {"pkg.b.x_h__mutmut_1": "not run", "pkg.b.x_h__mutmut_2": "no tests"}}
    monkeypatch.setattr(mutate, "results", lambda: table)
    monkeypatch.setattr(mutate, "EXPLAINED", tmp_path / "none.txt")
    monkeypatch.setattr(mutate, "edited", lambda record: set())
    assert mutate._selection(["pkg.a.x_f*"], False) == ["pkg.a.x_f__mutmut_2"]
    assert sorted(mutate._selection(["pkg.a.*", "pkg.b.*"], False)) == [
        "pkg.a.x_f__mutmut_2", "pkg.a.x_g__mutmut_1", "pkg.b.x_h__mutmut_1"]
    assert mutate._selection(["pkg.a.x_f*"], True) == ["pkg.a.x_f__mutmut_3"]
    assert sorted(mutate._selection([], True)) == ["pkg.a.x_f__mutmut_3", "pkg.b.x_h__mutmut_2"]
    assert sorted(mutate._selection(["pkg.a.x_f*"], True, also_unrun=True)) == [
        "pkg.a.x_f__mutmut_2", "pkg.a.x_f__mutmut_3"]
    assert mutate._selection(["pkg.c.*"], False) == ["pkg.c.*"]
    assert mutate._selection(["pkg.c.*"], True) == []
    assert mutate._selection([], False) == []
    table["pkg.a"]["pkg.a.x_f__mutmut_2"] = "killed"
    assert mutate._selection(["pkg.a.x_f*"], False) == []
    notes = tmp_path / "survivors.txt"
    notes.write_text("pkg.a.x_f: 3 | equivalent | a rename\n", encoding="utf-8")
    monkeypatch.setattr(mutate, "EXPLAINED", notes)
    assert mutate._selection([], True) == ["pkg.b.x_h__mutmut_2"]  # an explained survivor is not rerun
    table["pkg.b"]["pkg.b.x_h__mutmut_3"] = "timeout"
    assert mutate._selection([], False, timeouts=True) == ["pkg.b.x_h__mutmut_3"]
    assert mutate._selection(["pkg.a.*"], False, timeouts=True) == []
    assert sorted(mutate._selection(["pkg.b.*"], True, timeouts=True)) == ["pkg.b.x_h__mutmut_2", "pkg.b.x_h__mutmut_3"]
    assert sorted(mutate._selection(["pkg.b.*"], False, also_unrun=True, timeouts=True)) == [
        "pkg.b.x_h__mutmut_1", "pkg.b.x_h__mutmut_3"]

    monkeypatch.setattr(mutate, "edited", lambda record: {("src/pkg/a.py", "x_k"), ("src/pkg/b.py", "x_h")})
    assert mutate._selection(["pkg.a.*"], False) == ["pkg.a.x_g__mutmut_1", "pkg.a.x_k__mutmut_*"]  # all of an edited one
    assert mutate._selection([], True) == ["pkg.b.x_h__mutmut_2"]  # survivors alone: not the edited ones
    assert sorted(mutate._selection([], False, timeouts=True)) == ["pkg.b.x_h__mutmut_3"]


def _meta(codes: dict[str, int | None], hashes: dict[str, str]) -> str:
    return json.dumps({"exit_code_by_key": codes, "hash_by_function_name": hashes, "type_check_error_by_key": {},
                       "durations_by_key": {}, "estimated_durations_by_key": {}})


def test_results_are_recorded_and_put_back_where_a_function_is_unchanged(tmp_path, monkeypatch):
    """A new checkout has no build/: the record keeps each function's results with its hash. Saved,
    the copy's results go in, and recorded ones fill the mutants the copy has not run where the hash
    is the same; put back into a new copy, only the functions whose hash is unchanged get theirs,
    and a package's __init__ is named as mutmut names it."""
    mutate = _mutate_module()
    monkeypatch.setattr(mutate, "WORK", tmp_path / "work")
    monkeypatch.setattr(mutate, "RECORD", tmp_path / "record.tsv")
    meta = tmp_path / "work" / "mutants" / "src" / "pkg" / "mod.py.meta"
    meta.parent.mkdir(parents=True)
    meta.write_text(_meta({"pkg.mod.x_f__mutmut_1": 1, "pkg.mod.x_f__mutmut_2": None, "pkg.mod.x_f__mutmut_3": 0,
                           "pkg.mod.x_g__mutmut_1": None}, {"x_f": "aa", "x_g": "bb"}))
    init = meta.with_name("__init__.py.meta")
    init.write_text(_meta({"pkg.x_h__mutmut_1": 36}, {"x_h": "cc"}))
    mutate.RECORD.write_text("src/pkg/mod.py\tx_f\taa\t,1,,\nsrc/pkg/mod.py\tx_g\tbx\t0\nsrc/old.py\tx_k\tdd\t1\n")
    mutate.save_record()
    assert mutate.RECORD.read_text().splitlines()[1:] == [
        "src/old.py\tx_k\tdd\t1", "src/pkg/__init__.py\tx_h\tcc\t36", "src/pkg/mod.py\tx_f\taa\t1,1,0",
        "src/pkg/mod.py\tx_g\tbb\t"]
    table = mutate.results()
    assert table["pkg.__init__"] == {"pkg.x_h__mutmut_1": "timeout"}
    assert table["pkg.mod"]["pkg.mod.x_f__mutmut_3"] == "survived" and table["pkg.mod"]["pkg.mod.x_g__mutmut_1"] == "not run"
    meta.write_text(_meta({"pkg.mod.x_f__mutmut_1": None, "pkg.mod.x_g__mutmut_1": None}, {"x_f": "zz", "x_g": "bb"}))
    init.unlink()
    mutate.RECORD.write_text(mutate.RECORD.read_text().replace("\tbb\t\n", "\tbb\t1\n"))
    mutate.restore_record()
    assert json.loads(meta.read_text())["exit_code_by_key"] == {"pkg.mod.x_f__mutmut_1": None, "pkg.mod.x_g__mutmut_1": 1}
    restored = json.loads(init.read_text())
    assert restored["exit_code_by_key"] == {"pkg.x_h__mutmut_1": 36} and restored["hash_by_function_name"] == {"x_h": "cc"}
    assert json.loads((tmp_path / "work" / "mutants" / "src" / "old.py.meta").read_text())["exit_code_by_key"] == {
        "old.x_k__mutmut_1": 1}



def test_functions_edited_since_their_results_count_as_not_run(tmp_path, monkeypatch):
    """mutmut hashes a function's syntax tree: a function whose hash differs from the recorded one, or
    that the record lacks, is edited; a comment or a blank line does not change it."""
    hashes = pytest.importorskip("mutmut.mutation.file_mutation").compute_function_hashes
    mutate = _mutate_module()
    monkeypatch.setattr(mutate, "ROOT", tmp_path)
    monkeypatch.setattr(mutate, "RECORD", tmp_path / "record.tsv")
    source = tmp_path / "src" / "pkg" / "mod.py"
    source.parent.mkdir(parents=True)
    source.write_text("def f(x):\n    return x + 1\n\n\ndef g(x):\n    return x * 2\n")
    digest = hashes(source.read_text())
    mutate.RECORD.write_text(f"src/pkg/mod.py\tx_f\t{digest['x_f']}\t1,0\nsrc/pkg/mod.py\tx_g\t{digest['x_g']}\t1\n")
    assert mutate.edited(mutate.read_record()) == set()
    source.write_text("def f(x):  # one more\n    return x + 1\n\n\ndef g(x):\n    return x * 3\n\n\ndef h():\n    pass\n")
    assert mutate.edited(mutate.read_record()) == {("src/pkg/mod.py", "x_g"), ("src/pkg/mod.py", "x_h")}
    assert mutate.results()["pkg.mod"] == {"pkg.mod.x_f__mutmut_1": "killed", "pkg.mod.x_f__mutmut_2": "survived",
                                           "pkg.mod.x_g__mutmut_1": "not run"}


def test_exit_code_names_are_mutmuts():
    """The report names exit codes without importing mutmut; where mutmut is installed, its own table
    gives the same names (other than its "interrupted" and "not checked", both not run here)."""
    mutate = _mutate_module()
    assert mutate._status(None) == mutate._status(2) == "not run" and mutate._status(99) == "suspicious"
    stats = pytest.importorskip("mutmut.stats")
    for code, name in stats.status_by_exit_code.items():
        if code not in (None, 2):
            assert mutate._status(code) == name, code
    assert stats.status_by_exit_code[99] == "suspicious"


def test_report_only_works_in_a_checkout_without_a_copy(tmp_path, monkeypatch, capsys):
    """A new checkout has no build/: the report is printed from the record alone and written to the copy's
    folder, made for it (one function, mutants 1 killed, 2 survived, 3 not run: kill rate 50 %)."""
    mutate = _mutate_module()
    record, notes = tmp_path / "results.tsv", tmp_path / "survivors.txt"
    record.write_text("src/pkg/mod.py\tx_f\tabc\t1,0,\n", encoding="utf-8")
    notes.write_text("", encoding="utf-8")
    work = tmp_path / "build" / "mutation"
    for name, value in [("RECORD", record), ("EXPLAINED", notes), ("WORK", work), ("ROOT", tmp_path)]:
        monkeypatch.setattr(mutate, name, value)
    assert mutate.main(["--report-only"]) == 0
    assert "| all | 3 | 1 | 0 | 1 | 0 | 0 | 1 | 50.0 % | 50.0 % |" in capsys.readouterr().out
    assert "- pkg.mod.x_f: 1 survived (2)" in (work / "report.md").read_text()
