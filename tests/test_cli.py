"""Command line: evaluate a JSON file, errors as exit code 2, the demo."""

import json
import subprocess
import sys
from pathlib import Path

import pytest

from ellipgrasp.cli import main
from ellipgrasp.grasp_io import grasps_from_data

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


def test_bad_option_exits_2_from_argparse():
    """An unknown method is refused by the parser (exit code 2)."""
    with pytest.raises(SystemExit) as info:
        main(["evaluate", str(EXAMPLE), "--method", "simplex"])
    assert info.value.code == 2


def test_defaults_fill_missing_keys():
    """Keys a grasp leaves out come from 'defaults'."""
    grasps = grasps_from_data({"defaults": {"friction": 0.7, "max_force": 3.0},
                               "grasps": [{"points": [[0, 0, 0]], "normals": [[0, 0, 1]]}]})
    assert grasps[0][1].friction[0] == 0.7 and grasps[0][1].max_force[0] == 3.0


def test_module_entry_and_demo_run():
    """python -m ellipgrasp demo prints both methods and the speed ratio."""
    result = subprocess.run([sys.executable, "-m", "ellipgrasp", "demo"], capture_output=True, text=True, timeout=300)
    assert result.returncode == 0, result.stderr
    assert "ellipsoid" in result.stdout and "polyhedral" in result.stdout
    assert "3 contacts:" in result.stdout and "4 contacts:" in result.stdout and "faster" in result.stdout


def test_evaluate_refine_flag_gives_the_refined_quality(capsys):
    from ellipgrasp import evaluate
    from ellipgrasp.grasp_io import read_grasps

    assert main(["evaluate", str(EXAMPLE), "--refine", "--format", "json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["options"]["refine"] is True
    for item, (_, grasp) in zip(out["grasps"], read_grasps(EXAMPLE)):
        assert item["quality"] == pytest.approx(float(evaluate(grasp, refine=True).quality), rel=1e-12)
