"""Command line: evaluate a JSON file, errors as exit code 2 with one line, the demo, the fuzz."""

import errno
import importlib.util
import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from ellipgrasp.cli import build_parser, main
from ellipgrasp.io import grasps_from_data

EXAMPLE = Path(__file__).resolve().parents[1] / "examples" / "grasps.json"


def test_evaluate_example_table(capsys):
    """The README's example file prints one row per grasp."""
    assert main(["evaluate", str(EXAMPLE)]) == 0
    out = capsys.readouterr().out
    assert "three fingers at 120 deg" in out and "antipodal pair" in out and "d_min" not in out


def test_evaluate_example_json_both_methods(capsys):
    """--format json gives verdicts that match the example's known cases."""
    for method in ("ellipsoid", "polyhedral"):
        assert main(["evaluate", str(EXAMPLE), "--method", method, "--format", "json"]) == 0
        data = json.loads(capsys.readouterr().out)
        verdicts = {g["name"]: g["force_closure"] for g in data["grasps"]}
        assert verdicts["tetrahedral four fingers"] and not verdicts["antipodal pair"]
        assert data["method"] == method


@pytest.mark.parametrize(
    "content, message",
    [
        ("{not json", "is not valid JSON: Expecting property name"),
        ('{"grasps": []}', "'grasps' must be a non-empty list"),
        ('{"grasps": [{"points": [[0,0,0]]}]}', "missing key 'normals'"),
        ('{"grasps": [{"points": [[0,0,0]], "normals": [[0,0,1]]}]}', "missing key 'friction'"),
        ('{"points": [[0,0,0]], "normals": [[0,0,1]], "friction": -1}', "friction must be > 0"),
        ('{"points": [[0,0,0]], "normals": [[0,0,1]], "friction": 0.5, "colour": 1}', "unknown key 'colour'"),
        ("[1, 2]", "expected a grasp object"),
    ],
)
def test_bad_files_exit_2_with_one_line(tmp_path, capsys, content, message):
    """Malformed input: exit code 2 and one line on stderr naming the problem."""
    path = tmp_path / "g.json"
    path.write_text(content)
    assert main(["evaluate", str(path)]) == 2
    err = capsys.readouterr().err.strip()
    assert message in err and len(err.splitlines()) == 1


def test_missing_file_exits_2(capsys):
    """A path that does not exist is an error, not a traceback."""
    assert main(["evaluate", "/nonexistent/grasps.json"]) == 2
    assert "cannot be read" in capsys.readouterr().err


def test_bad_option_exits_2_from_argparse(capsys):
    """An unknown method is refused by the parser: exit code 2, one line, no usage."""
    assert main(["evaluate", str(EXAMPLE), "--method", "simplex"]) == 2
    err = capsys.readouterr().err
    assert err.startswith("ellipgrasp: error: argument --method: invalid choice") and len(err.splitlines()) == 1


def test_defaults_fill_missing_keys():
    """Keys a grasp leaves out come from 'defaults'."""
    grasps = grasps_from_data({"defaults": {"friction": 0.7, "max_force": 3.0},
                               "grasps": [{"points": [[0, 0, 0]], "normals": [[0, 0, 1]]}]})
    assert grasps[0][1].friction[0] == 0.7 and grasps[0][1].max_force[0] == 3.0


@pytest.mark.slow
def test_module_entry_and_demo_run():
    """python -m ellipgrasp demo prints both methods and the speed ratio."""
    result = subprocess.run([sys.executable, "-m", "ellipgrasp", "demo"], capture_output=True, text=True, timeout=300)
    assert result.returncode == 0, result.stderr
    assert "ellipsoid" in result.stdout and "polyhedral" in result.stdout
    assert "3 contacts:" in result.stdout and "4 contacts:" in result.stdout and "faster" in result.stdout


def test_evaluate_refine_flag_gives_the_refined_quality(capsys):
    from ellipgrasp import evaluate
    from ellipgrasp.io import read_grasps

    assert main(["evaluate", str(EXAMPLE), "--refine", "--format", "json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["options"]["refine"] is True
    for item, (_, grasp) in zip(out["grasps"], read_grasps(EXAMPLE)):
        assert item["quality"] == pytest.approx(float(evaluate(grasp, refine=True).quality), rel=1e-12)


def test_evaluate_preset_flag_gives_the_presets_options(capsys):
    from ellipgrasp import evaluate
    from ellipgrasp.io import read_grasps

    assert main(["evaluate", str(EXAMPLE), "--preset", "accurate", "--format", "json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["options"]["preset"] == "accurate" and out["options"]["weights"] == "optimal"
    for item, (_, grasp) in zip(out["grasps"], read_grasps(EXAMPLE)):
        expected = evaluate(grasp, cone="single", weights="optimal", scaling=True, refine=True)
        assert item["quality"] == pytest.approx(float(expected.quality), rel=1e-12)


def _one_error_line(capsys) -> str:
    """The one line on stderr of a run that failed (asserts there is one and no traceback)."""
    err = capsys.readouterr().err
    assert len(err.splitlines()) == 1 and "Traceback" not in err, err
    assert err.startswith("ellipgrasp: error: ")
    return err.strip()


@pytest.mark.parametrize(
    "argv, message",
    [
        ([], "the following arguments are required: command"),
        (["evaluate"], "the following arguments are required: file"),
        (["simplex"], "argument command: invalid choice: 'simplex'"),
        (["evaluate", str(EXAMPLE), "--bogus"], "unrecognized arguments: --bogus"),
        (["evaluate", str(EXAMPLE), "--sides", "2"], "argument --sides: must be an integer from 3 to 64; got '2'"),
        (["plan", "box", "--sides", "65"], "argument --sides: must be an integer from 3 to 64; got '65'"),
        (["plan", "box", "--sides", "six"], "argument --sides: must be an integer from 3 to 64; got 'six'"),
        (["plan", "box", "--fingers", "1"], "argument --fingers: must be an integer from 2 to 16"),
        (["plan", "box", "--fingers", "17"], "argument --fingers: must be an integer from 2 to 16"),
        (["plan", "box", "--top", "0"], "argument --top: must be an integer >= 1; got '0'"),
        (["plan", "box", "--time-budget", "nan"], "argument --time-budget: must be a finite number > 0; got 'nan'"),
        (["plan", "box", "--time-budget", "inf"], "argument --time-budget: must be a finite number > 0"),
        (["plan", "box", "--time-budget", "0"], "argument --time-budget: must be a finite number > 0"),
        (["plan", "box", "--friction", "-1"], "argument --friction: must be a finite number > 0"),
        (["plan", "box", "--max-force", "1e999"], "argument --max-force: must be a finite number > 0"),
        (["plan", "box", "--reach", "-0.1"], "argument --reach: must be a finite number >= 0"),
        (["plan", "box", "--rounds", "0"], "argument --rounds: must be an integer >= 1"),
        (["plan", "box", "--seed", "-1"], "argument --seed: must be an integer >= 0"),
        (["show", "box", "--grasp", str(EXAMPLE), "--index", "0"], "argument --index: must be an integer >= 1"),
        (["demo", "--seed", "1.5"], "argument --seed: must be an integer >= 0; got '1.5'"),
        (["plan", "box", "--seed", "9" * 5000], "argument --seed: must be an integer >= 0; got '9999"),
        (["evaluate", "a\nb", "c\nd"], "unrecognized arguments: c\\nd"),
    ],
)
def test_argument_errors_are_one_line(capsys, argv, message):
    """argparse errors: exit code 2, one line naming the argument, no usage text."""
    assert main(argv) == 2
    assert message in _one_error_line(capsys)


def test_help_still_works(capsys):
    """--help prints the usage and returns 0, for the program and a command."""
    assert main(["--help"]) == 0
    assert "usage: ellipgrasp" in capsys.readouterr().out
    assert main(["plan", "--help"]) == 0
    assert "--time-budget" in capsys.readouterr().out


def test_valid_numeric_options_still_parse():
    """The smallest and largest accepted values parse to numbers."""
    args = build_parser().parse_args(["plan", "box", "--sides", "3", "--fingers", "16", "--top", "1", "--reach", "0",
                                      "--time-budget", "1e-3", "--friction", "2", "--max-force", "0.5", "--rounds", "1",
                                      "--seed", "0"])
    assert (args.sides, args.fingers, args.top, args.reach, args.time_budget, args.rounds) == (3, 16, 1, 0.0, 1e-3, 1)
    assert build_parser().parse_args(["evaluate", "f.json", "--sides", "64"]).sides == 64


BASE = '"points": [[0, 0, 0.05], [0, 0, -0.05]], "normals": [[0, 0, -1], [0, 0, 1]]'
NUMBERS = "must be a number or a list of numbers"


def _grasp(extra: str) -> str:
    """The text of one two-contact grasp object with ``extra`` keys."""
    return "{" + BASE + ", " + extra + "}"


@pytest.mark.parametrize(
    "content, message",
    [
        (_grasp('"friction": true'), f"grasp 0: friction {NUMBERS}; got true."),
        (_grasp('"friction": [true, 1.0]'), f"grasp 0: friction[0] {NUMBERS}; got true."),
        (_grasp('"friction": "0.5"'), f"friction {NUMBERS}; got a string."),
        (_grasp('"friction": 0.5, "max_force": null'), f"max_force {NUMBERS}; got null."),
        (_grasp('"friction": 0.5, "center": {"x": 1}'), f"center {NUMBERS}; got an object."),
        (_grasp('"friction": 0.5, "torque_scale": []'),
         "torque_scale must be a number or a non-empty list of numbers; got an empty list."),
        ('{"points": [], "normals": [[0, 0, 1]], "friction": 0.5}',
         "points must be a number or a non-empty list of numbers; got an empty list."),
        (_grasp('"friction": 1e999'), "friction must be a finite number; got Infinity (or a number too large for float64"),
        (_grasp('"friction": NaN'), "friction must be a finite number; got NaN."),
        (_grasp('"friction": ' + "1" * 400),
         "friction must fit in float64 (at most about 1.8e308); got an integer of about 400 digits."),
        (_grasp('"friction": ' + "1" * 5000), "is not valid JSON: Exceeds the limit (4300 digits)"),
        ('{"points": [[0, 0, 0], [0, 0]], "normals": [[0, 0, 1]], "friction": 0.5}',
         "points must be a rectangular list of numbers (an array); points[0] has shape (3,) but points[1] has shape (2,)."),
        ('{"points": [[0, 0, 0], 5], "normals": [[0, 0, 1]], "friction": 0.5}',
         "points[0] has shape (3,) but points[1] has shape ()."),
        (_grasp('"friction": 0.5, "center": ' + "[" * 100000 + "]" * 100000), "nests arrays or objects too deeply to read."),
        (_grasp('"friction": 0.5, "center": ' + "[" * 40 + "0" + "]" * 40), "center must nest lists at most 32 deep"),
        ("3", "expected a grasp object with 'points' or an object with a 'grasps' list; got a number."),
        ('"grasps"', "got a string."),
        ('{"grasps": [{' + BASE + '}], "friction": 0.5}',
         "unknown key 'friction' beside 'grasps'; expected 'defaults' and 'grasps'."),
        (_grasp('"friction": 0.5, "name": 5'), "grasp 0: name must be a string; got a number."),
        (_grasp('"friction": 0.5, "name": "\\ud800"'), "grasp 0: name must be valid Unicode text; got a lone surrogate."),
        (_grasp('"friction": -1, "name": "two\\nlines"'), "g.json: two\\nlines: friction must be > 0"),
        ('{"defaults": {"friction": false}, "grasps": [{' + BASE + '}]}', f"g.json: defaults: friction {NUMBERS}; got false."),
        ("", "is not valid JSON: Expecting value at line 1, column 1."),
    ],
)
def test_malformed_values_name_the_grasp_and_key(tmp_path, capsys, content, message):
    """Wrong-typed, empty, ragged, huge or deeply nested values: exit 2, one line naming the key."""
    path = tmp_path / "g.json"
    path.write_text(content)
    assert main(["evaluate", str(path)]) == 2
    assert message in _one_error_line(capsys)


def test_non_utf8_file_and_folder_exit_2(tmp_path, capsys):
    """A file that is not UTF-8 and a folder instead of a file are one-line errors."""
    path = tmp_path / "latin.json"
    path.write_bytes(b'{"name": "caf\xe9"}')
    assert main(["evaluate", str(path)]) == 2
    assert "is not UTF-8 text: byte 0xe9 at position 13." in _one_error_line(capsys)
    assert main(["evaluate", str(tmp_path)]) == 2
    assert "cannot be read: Is a directory." in _one_error_line(capsys)


def test_reader_refuses_python_values_json_cannot_hold():
    """Huge Python ints and booleans in numpy arrays are refused; plain numpy arrays are read."""
    pts, nrm = [[0, 0, 0.05], [0, 0, -0.05]], [[0, 0, -1], [0, 0, 1]]
    with pytest.raises(ValueError, match=r"friction must fit in float64 \(at most about 1.8e308\); got an integer of about"):
        grasps_from_data({"points": pts, "normals": nrm, "friction": 10**400})
    with pytest.raises(ValueError, match=r"friction\[0\] must be a number or a list of numbers; got false"):
        grasps_from_data({"points": pts, "normals": nrm, "friction": np.array([False, True])})
    (name, grasp), = grasps_from_data({"points": np.array(pts), "normals": nrm, "friction": np.float64(0.5)})
    assert name == "grasp 0" and grasp.contact_count == 2


@pytest.mark.parametrize(
    "option, path, message",
    [
        ("--out", "missing/dir/page.html", "--out: cannot write 'MISSING': the folder"),
        ("--png", "missing/dir/view.png", "--png: cannot write 'MISSING': the folder"),
        ("--png", "view.nosuchformat", "--png: cannot write 'MISSING': unknown picture format 'nosuchformat'"),
        ("--out", "", "--out: cannot write 'MISSING': it is a folder."),
    ],
)
def test_show_output_paths_are_checked_first(tmp_path, capsys, monkeypatch, option, path, message):
    """An output path show cannot write is a one-line error naming the option, before any work (the
    object is never loaded)."""
    import ellipgrasp.mesh

    def loaded(*args, **kwargs):
        raise AssertionError("show loaded the object before checking its output paths")

    monkeypatch.setattr(ellipgrasp.mesh, "resolve_object", loaded)
    target = str(tmp_path / path) if path else str(tmp_path)
    assert main(["show", "box", "--grasp", str(EXAMPLE), option, target]) == 2
    assert message.replace("MISSING", target) in _one_error_line(capsys)


def test_show_write_failure_names_the_option(tmp_path, capsys, monkeypatch):
    """An OSError while writing the page becomes one line naming --out and the path."""
    import ellipgrasp.viz.page
    import ellipgrasp.viz.scene

    def refuse(path, scene):
        raise PermissionError(errno.EACCES, "Permission denied", path)

    monkeypatch.setattr(ellipgrasp.viz.scene, "grasp_scene", lambda *args, **kwargs: None)
    monkeypatch.setattr(ellipgrasp.viz.page, "write_scene_page", refuse)
    grasp = tmp_path / "one.json"
    grasp.write_text('{"points": [[0, 0, 0.05], [0, 0, -0.05], [0.05, 0, 0]], "normals": [[0, 0, -1], [0, 0, 1], '
                     '[-1, 0, 0]], "friction": 0.5}')
    page = str(tmp_path / "page.html")
    assert main(["show", "box", "--grasp", str(grasp), "--out", page]) == 2
    assert f"--out: cannot write {page!r}: Permission denied." in _one_error_line(capsys)


@pytest.mark.parametrize(
    "raised, code, message",
    [
        (MemoryError("Unable to allocate 8 EiB"), 2,
         "ellipgrasp: error: out of memory (Unable to allocate 8 EiB): the input is too large."),
        (TypeError("bad type"), 2, "ellipgrasp: error: bad type"),
        (FileNotFoundError(errno.ENOENT, "No such file or directory", "x.json"), 2,
         "ellipgrasp: error: No such file or directory ('x.json')."),
        (KeyboardInterrupt(), 130, "ellipgrasp: interrupted."),
    ],
)
def test_memory_interrupt_and_os_errors_are_one_line(capsys, monkeypatch, raised, code, message):
    """MemoryError, TypeError and OSError exit 2, Ctrl-C 130, each with one line on stderr."""
    def fail(path):
        raise raised

    monkeypatch.setattr("ellipgrasp.cli.commands.read_grasps", fail)
    assert main(["evaluate", "x.json"]) == code
    err = capsys.readouterr().err
    assert err.strip() == message and len(err.splitlines()) == 1


def test_unexpected_exceptions_keep_their_traceback(monkeypatch):
    """A bug (any other exception) is not swallowed."""
    def fail(path):
        raise RuntimeError("a bug")

    monkeypatch.setattr("ellipgrasp.cli.commands.read_grasps", fail)
    with pytest.raises(RuntimeError, match="^a bug"):
        main(["evaluate", "x.json"])


def test_warnings_print_as_one_line(capsys, monkeypatch):
    """A warning before an error is one line of its own, ``ellipgrasp: warning: ...``."""
    import warnings

    def warn_then_fail(path):
        warnings.warn("first line\nsecond line", UserWarning, stacklevel=1)
        raise ValueError("bad")

    monkeypatch.setattr("ellipgrasp.cli.commands.read_grasps", warn_then_fail)
    assert main(["evaluate", "x.json"]) == 2
    assert capsys.readouterr().err.splitlines() == ["ellipgrasp: warning: first line\\nsecond line",
                                                     "ellipgrasp: error: bad"]


@pytest.mark.parametrize("content, message", [(b"\x00\x01garbage" * 20, "is neither a binary STL"),
                                              (b"v nan 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n", "must have finite vertex")])
def test_plan_bad_mesh_is_one_line(tmp_path, capsys, content, message):
    """Garbage and NaN meshes given to plan: exit 2 and one line."""
    path = tmp_path / ("mesh.stl" if content.startswith(b"\x00") else "mesh.obj")
    path.write_bytes(content)
    assert main(["plan", str(path)]) == 2
    assert message in _one_error_line(capsys)


def test_broken_pipe_exits_quietly():
    """stdout closed before the output is written (``| head``): exit code 1, nothing on stderr."""
    proc = subprocess.Popen([sys.executable, "-m", "ellipgrasp", "evaluate", str(EXAMPLE)], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE)
    proc.stdout.close()  # long before the interpreter has imported numpy
    err = proc.stderr.read().decode()
    assert proc.wait(timeout=120) == 1
    assert err == "", err


def _fuzz_module():
    path = Path(__file__).resolve().parents[1] / "benchmarks" / "fuzz_cli.py"
    spec = importlib.util.spec_from_file_location("fuzz_cli", path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_fuzz_of_malformed_files_and_meshes_never_crashes():
    """150 malformed grasp files and 30 meshes: each run is ok or a one-line named error."""
    counts, failures = _fuzz_module().fuzz(150, 30, seed=0)
    assert not failures, failures[:3]
    files, meshes = counts["grasp files"], counts["meshes"]
    assert files["ok"] + files["named error"] == 150 and meshes["ok"] + meshes["named error"] == 30
    assert files["named error"] > 100 and meshes["named error"] > 15 and meshes["ok"] > 0
