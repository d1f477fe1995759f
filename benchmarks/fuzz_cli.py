"""Fuzz of the command line: seeded malformed grasp files and meshes through ``ellipgrasp.cli.main``.

Each grasp file is the README's example file (or one grasp of it) with one to three mutations:
keys dropped, values of the wrong type (booleans, null, strings, objects, empty lists), numbers
beyond float64 or NaN, deep nesting, wrong shapes and lengths, unknown keys, bad names, then now
and then truncated, spliced with random bytes or replaced by garbage. Each mesh is garbage bytes,
a truncated or byte-flipped export of a built-in shape, an OBJ with a NaN or infinite vertex,
an empty file, text under a binary extension, a degenerate mesh, and so on. ``main`` runs
in-process on each (``evaluate FILE`` with random options, ``plan MESH --rounds 1``) with stdout
and stderr captured, and every run is one of:

- ok: exit code 0;
- named error: exit code 2 and one line on stderr, ``ellipgrasp: error: ...`` (one-line
  ``ellipgrasp: warning: ...`` lines before it are allowed);
- multi-line error: exit code 2 and anything else on stderr;
- other exit code: an exit code other than 0 and 2;
- crash: an exception escaped ``main`` (a traceback).

Prints the count of each (and of the runs with a warning on stderr) for the grasp files and the
meshes, and exits with 1 if any run was not ok or a named error.

    python benchmarks/fuzz_cli.py --examples 350 --meshes 45 --seed 0
"""

from __future__ import annotations

import argparse
import contextlib
import copy
import io
import json
import random
import sys
import tempfile
import traceback
from collections import Counter
from pathlib import Path

import trimesh

from ellipgrasp.cli import main as cli_main

EXAMPLE = Path(__file__).resolve().parents[1] / "examples" / "grasps.json"
OUTCOMES = ("ok", "named error", "multi-line error", "other exit code", "crash")
FAILURES = OUTCOMES[2:]
KEYS = ("points", "normals", "friction", "max_force", "min_force", "torque_scale", "center", "tangents", "name")
#: Values of the wrong kind for a grasp key.
BAD_VALUES = (True, False, None, "0.5", "nan", "", {}, {"x": 1}, [], [[]], [[], []], [True, 1.0], [None], [[0, 0, "a"]],
              [[0, 0, 1], [0, 0]], [[[0, 0, 1]], [0, 0, 1]], 0, -1, 0.5, [0.5, 0.5, 0.5, 0.5, 0.5, 0.5, 0.5, 0.5, 0.5])
#: JSON text put in place of a value (json.dumps cannot write these).
RAW_TOKENS = ("1e999", "-1e999", "1" * 400, "-" + "9" * 400, "1" * 5000, "NaN", "Infinity", "-Infinity", "1e308",
              "-1e308", "5e-324", "-0.0", "[" * 40 + "1" + "]" * 40, "[" * 5000 + "1" + "]" * 5000,
              "[" * 200000 + "]" * 200000, '{"a":' * 3000 + "1" + "}" * 3000)
#: evaluate options tried (the slow L-infinity polyhedral hull is left out).
OPTIONS = ([], [], [], ["--format", "json"], ["--method", "exact"], ["--method", "sound"],
           ["--method", "polyhedral", "--norm", "l1"], ["--cone", "single"], ["--refine"], ["--space", "force"],
           ["--confocal", "paper"])


# ------------------------------------------------------------------ running and classifying
def run_cli(argv: list[str]) -> tuple[str, str]:
    """Run ``main(argv)`` in-process; (outcome, stderr or the traceback)."""
    out, err = io.StringIO(), io.StringIO()
    try:
        with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
            code = cli_main(argv)
    except BaseException:  # noqa: BLE001 - anything escaping main is a crash, SystemExit included
        return "crash", traceback.format_exc()
    return classify(code, err.getvalue()), err.getvalue()


def classify(code: int, stderr: str) -> str:
    """The outcome of one run from its exit code and stderr (see the module docstring)."""
    if code == 0:
        return "ok"
    if code != 2:
        return "other exit code"
    lines = [line for line in stderr.splitlines() if not line.startswith("ellipgrasp: warning: ")]
    if len(lines) == 1 and lines[0].startswith("ellipgrasp: error: ") and "Traceback" not in stderr:
        return "named error"
    return "multi-line error"


# ------------------------------------------------------------------ grasp file mutations
def _grasp_dicts(data) -> list[dict]:
    """The grasp objects (and defaults) of a decoded file that mutations may change."""
    if isinstance(data, dict) and isinstance(data.get("grasps"), list):
        found = [g for g in data["grasps"] if isinstance(g, dict)]
        return found + ([data["defaults"]] if isinstance(data.get("defaults"), dict) else [])
    return [data] if isinstance(data, dict) else []


def _number_slots(value, found: list) -> list:
    """(container, index) of every number inside ``value``."""
    items = value.items() if isinstance(value, dict) else enumerate(value) if isinstance(value, list) else ()
    for key, item in items:
        if isinstance(item, (int, float)) and not isinstance(item, bool):
            found.append((value, key))
        else:
            _number_slots(item, found)
    return found


def _raw(rng: random.Random, raws: list) -> str:
    """A placeholder string that the JSON text gets a raw token for."""
    raws.append(rng.choice(RAW_TOKENS))
    return f"@@RAW{len(raws) - 1}@@"


def _some_grasp(data, rng: random.Random):
    """A random grasp object (or the defaults) of ``data``, or None."""
    grasps = _grasp_dicts(data)
    return rng.choice(grasps) if grasps else None


def m_drop_key(data, rng, raws):
    """A key of a grasp (or of the defaults) removed."""
    grasp = _some_grasp(data, rng)
    if grasp:
        del grasp[rng.choice(sorted(grasp))]
    return data


def m_wrong_type(data, rng, raws):
    """A grasp key set to a value of the wrong kind or a raw token (1e999, NaN, deep nesting, ...)."""
    grasp = _some_grasp(data, rng)
    if grasp is not None:
        grasp[rng.choice(KEYS)] = copy.deepcopy(rng.choice(BAD_VALUES)) if rng.random() < 0.7 else _raw(rng, raws)
    return data


def m_replace_number(data, rng, raws):
    """One number anywhere replaced by a raw token or a value of the wrong kind."""
    slots = _number_slots(data, [])
    if slots:
        container, key = rng.choice(slots)
        container[key] = _raw(rng, raws) if rng.random() < 0.5 else copy.deepcopy(rng.choice(BAD_VALUES[:9]))
    return data


def m_wrong_shape(data, rng, raws):
    """points, normals, tangents or center given the wrong shape (rows cut, padded, nested, ...)."""
    grasp = _some_grasp(data, rng)
    if not grasp or not isinstance(grasp.get("points"), list) or not grasp["points"]:
        return data
    key = rng.choice(("points", "normals", "points", "normals", "tangents", "center"))
    rows = copy.deepcopy(grasp.get("points"))
    kind = rng.randrange(7)
    if kind == 0:
        rows = [row[:-1] if isinstance(row, list) else row for row in rows]  # 2 coordinates (planar, or wrong)
    elif kind == 1:
        rows = [row + [0.0] if isinstance(row, list) else row for row in rows]  # 4 coordinates
    elif kind == 2:
        rows = [rows]  # an extra batch dimension
    elif kind == 3:
        rows = [x for row in rows if isinstance(row, list) for x in row]  # flattened
    elif kind == 4:
        rows = rows + rows  # more contacts than the other key
    elif kind == 5:
        rows = rows[:1]
    else:
        rows = [list(col) for col in zip(*[r for r in rows if isinstance(r, list)])]  # transposed
    grasp[key] = rows
    return data


def m_wrong_length(data, rng, raws):
    """A per-contact or per-grasp key given a list of some length."""
    grasp = _some_grasp(data, rng)
    if grasp is not None:
        key = rng.choice(("friction", "max_force", "min_force", "torque_scale", "center"))
        grasp[key] = [round(rng.uniform(0.1, 2.0), 3) for _ in range(rng.choice((1, 2, 4, 5, 7)))]
    return data


def m_bad_physics(data, rng, raws):
    """Well-typed values that break the grasp: zero normals, friction <= 0, max <= min, 1e300, ..."""
    grasp = _some_grasp(data, rng)
    if grasp is None:
        return data
    kind = rng.randrange(6)
    if kind == 0 and isinstance(grasp.get("normals"), list) and grasp["normals"]:
        grasp["normals"][0] = [0, 0, 0] if rng.random() < 0.5 else [0, 0, 2]
    elif kind == 1:
        grasp["friction"] = rng.choice((0, -0.5, 1e-300, 1e300))
    elif kind == 2:
        grasp["max_force"], grasp["min_force"] = 1.0, rng.choice((1.0, 2.0, -1.0))
    elif kind == 3:
        grasp["torque_scale"] = rng.choice((0, -1, 1e-300, 1e300))
    elif kind == 4 and isinstance(grasp.get("normals"), list):
        grasp["tangents"] = copy.deepcopy(grasp["normals"])  # parallel to the normals
    elif kind == 5 and isinstance(grasp.get("points"), list):
        grasp["points"] = [[1e300 * x if isinstance(x, (int, float)) else x for x in row] if isinstance(row, list)
                           else row for row in grasp["points"]]
    return data


def m_unknown_key(data, rng, raws):
    """An unknown (or misspelt) key added to a grasp, the defaults or the top level."""
    target = rng.choice(_grasp_dicts(data) + ([data] if isinstance(data, dict) else []) or [None])
    if target is not None:
        target[rng.choice(("colour", "grasp", "Points", "friction ", "", "defaults"))] = 1
    return data


def m_deep(data, rng, raws):
    """A value wrapped in 1 to 60 lists."""
    grasp = _some_grasp(data, rng)
    if grasp is not None:
        key = rng.choice(KEYS[:-1])
        value = grasp.get(key, 1.0)
        for _ in range(rng.choice((1, 2, 31, 33, 60))):
            value = [value]
        grasp[key] = value
    return data


def m_top(data, rng, raws):
    """The top level or the grasps list replaced or re-wrapped."""
    kind = rng.randrange(8)
    if kind == 0:
        return rng.choice(([], [data], 3, "grasps", None, True))
    if isinstance(data, dict) and "grasps" in data:
        items = data["grasps"] if isinstance(data["grasps"], list) else []
        data["grasps"] = rng.choice(({}, [], [1], "x", None, [[]], items * 3))
        if kind == 1:
            data["defaults"] = rng.choice(([], 1, None, "x"))
        return data
    return {"grasps": [data]} if kind < 5 else {"defaults": data}


def m_name(data, rng, raws):
    """A name that is not a string, has line breaks or control characters, or a lone surrogate."""
    grasp = _some_grasp(data, rng)
    if grasp is not None:
        grasp["name"] = rng.choice((5, None, True, ["a"], {"a": 1}, "a\nb", "tab\there", "\ud800", "x" * 5000, "",
                                    "\u2028line", "\x1b[31mred"))
    return data


def m_many_contacts(data, rng, raws):
    """Contacts repeated, up to 8."""
    grasp = _some_grasp(data, rng)
    if grasp and isinstance(grasp.get("points"), list) and isinstance(grasp.get("normals"), list):
        times = rng.choice((2, 3))
        grasp["points"] = (grasp["points"] * times)[:8]
        grasp["normals"] = (grasp["normals"] * times)[:8]
    return data


MUTATIONS = (m_drop_key, m_wrong_type, m_replace_number, m_wrong_shape, m_wrong_length, m_bad_physics, m_unknown_key,
             m_deep, m_top, m_name, m_many_contacts)


def t_truncate(raw: bytes, rng) -> bytes:
    """The text cut at a random byte."""
    return raw[:rng.randrange(len(raw) + 1)]


def t_splice(raw: bytes, rng) -> bytes:
    """Random bytes put into the text."""
    at = rng.randrange(len(raw) + 1)
    return raw[:at] + rng.randbytes(rng.randrange(1, 16)) + raw[at:]


def t_garbage(raw: bytes, rng) -> bytes:
    """Empty, blank, BOM-prefixed, random, trailing garbage, Latin-1 or UTF-16 bytes."""
    return rng.choice((b"", b"   \n", b"\xef\xbb\xbf" + raw, rng.randbytes(rng.randrange(1, 400)), raw + b"}]garbage",
                       raw.replace(b'"antipodal', b'"caf\xe9 antipodal'), raw.decode("latin-1").encode("utf-16")))


TEXT_MUTATIONS = (t_truncate, t_splice, t_garbage)


def grasp_file(rng: random.Random) -> bytes:
    """One malformed grasps file (the example file mutated)."""
    data = json.loads(EXAMPLE.read_text())
    if rng.random() < 0.3:  # one grasp object with its defaults
        data = {**data["defaults"], **rng.choice(data["grasps"])}
    raws: list[str] = []
    for _ in range(rng.choice((1, 1, 2, 3))):
        data = rng.choice(MUTATIONS)(data, rng, raws)
    text = json.dumps(data)
    for index, token in enumerate(raws):
        text = text.replace(f'"@@RAW{index}@@"', token)
    raw = text.encode("utf-8", errors="surrogatepass")
    if rng.random() < 0.25:
        raw = rng.choice(TEXT_MUTATIONS)(raw, rng)
    return raw


# ------------------------------------------------------------------ meshes
def _exports() -> dict[str, bytes]:
    """Valid files of small built-in shapes, by kind: binary and ASCII STL, OBJ, PLY, GLB, OFF."""
    box, ball = trimesh.creation.box(extents=(0.06, 0.04, 0.1)), trimesh.creation.icosphere(1, 0.05)
    files = {"stl": box.export(file_type="stl"), "stl_ascii": ball.export(file_type="stl_ascii"),
             "obj": box.export(file_type="obj"), "ply": ball.export(file_type="ply"),
             "ply_ascii": box.export(file_type="ply", encoding="ascii"), "glb": box.export(file_type="glb"),
             "off": ball.export(file_type="off")}
    return {kind: data.encode() if isinstance(data, str) else data for kind, data in files.items()}


def _extension(kind: str) -> str:
    """The file extension of an export kind (stl_ascii: stl)."""
    return kind.split("_")[0]


BOX_OBJ = "".join(f"v {x} {y} {z}\n" for x in (0, 1) for y in (0, 1) for z in (0, 1)) + (
    "f 1 3 4\nf 1 4 2\nf 5 6 8\nf 5 8 7\nf 1 2 6\nf 1 6 5\nf 3 7 8\nf 3 8 4\nf 1 5 7\nf 1 7 3\nf 2 4 8\nf 2 8 6\n")
DEGENERATE_OBJ = (
    "v 0 0 0\n",  # one point
    "v 0 0 0\nv 1 0 0\nv 2 0 0\nf 1 2 3\n",  # collinear: zero area
    "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n",  # one flat triangle
    "v 0 0 0\nv 0 0 0\nv 0 0 0\nv 0 0 0\nf 1 2 3\nf 1 2 4\nf 1 3 4\nf 2 3 4\n",  # all one point
    "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 99\n",  # a face past the vertices
    "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 0 0 1\nf -1 -2 -3\nf -1 -2 -4\nf -9 -8 -7\n",  # relative indices, some bad
    "f 1 2 3\n",  # faces without vertices
    BOX_OBJ.replace("v 1 1 1", "v 1e200 1e200 1e200"),  # huge coordinates
    BOX_OBJ.replace("v 0 ", "v 1e-300 ").replace(" 1\n", " 1e-300\n").replace("v 1 ", "v 1e-300 "),  # tiny
    BOX_OBJ.replace("f 1 3 4\n", "f 1 3\n"),  # a face of two vertices
)


def mesh_file(rng: random.Random, folder: Path, number: int, exports: dict[str, bytes]) -> Path:
    """One malformed (or, now and then, valid) mesh file in ``folder``."""
    kind = rng.randrange(10)
    source = rng.choice(sorted(exports))
    ext = _extension(source)
    if kind == 0:  # garbage bytes
        ext, data = rng.choice(("stl", "obj", "ply", "glb", "off", "gltf")), rng.randbytes(rng.randrange(1, 3000))
    elif kind == 1:  # truncated export
        data = exports[source][:rng.randrange(1, len(exports[source]))]
    elif kind == 2:  # bytes flipped (same length)
        data = bytearray(exports[source])
        for _ in range(rng.randrange(1, 20)):
            data[rng.randrange(len(data))] = rng.randrange(256)
        data = bytes(data)
    elif kind == 3:  # a NaN or infinite vertex
        token = rng.choice(("nan", "inf", "-inf", "1e999", "NaN", "-nan"))
        ext, data = "obj", BOX_OBJ.replace("v 1 1 1", f"v {token} 1 1", 1).encode()
    elif kind == 4:  # empty or blank
        ext, data = rng.choice(("stl", "obj", "ply", "glb", "off")), rng.choice((b"", b" ", b"\n\n"))
    elif kind == 5:  # text under another extension
        ext, data = rng.choice(("stl", "ply", "glb", "off", "gltf")), rng.choice((BOX_OBJ.encode(), b"hello world\n"))
    elif kind == 6:  # degenerate meshes
        ext, data = "obj", rng.choice(DEGENERATE_OBJ).encode()
    elif kind == 7:  # headers that promise what is not there
        ext, data = rng.choice((("ply", b"ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\n"
                                        b"property float z\nelement face 99999999\nproperty list uchar int vertex_indices"
                                        b"\nend_header\n0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n"),
                                ("stl", b"\0" * 80 + (10**9).to_bytes(4, "little") + b"\0" * 50),
                                ("stl", b"solid x\nfacet normal 0 0 1\nouter loop\nvertex 0 0 0\nendsolid\n")))
    elif kind == 8:  # not a mesh file: unknown extension, none, a folder, a missing file
        choice = rng.randrange(4)
        if choice == 2:
            path = folder / f"folder{number}.stl"
            path.mkdir()
            return path
        if choice == 3:
            return folder / f"missing{number}.obj"
        ext, data = ("xyz123", b"abc") if choice == 0 else ("", BOX_OBJ.encode())
    else:  # valid: the control
        data = exports[source]
    path = folder / (f"mesh{number}.{ext}" if ext else f"mesh{number}")
    path.write_bytes(data)
    return path


# ------------------------------------------------------------------ the fuzz
def fuzz(examples: int, meshes: int, seed: int) -> tuple[dict[str, Counter], list[tuple[str, list, str]]]:
    """Run the fuzz: the count of each outcome for "grasp files" and "meshes" (and of runs with a
    warning on stderr, "warned"), and (outcome, argv, stderr) of every failing run."""
    rng = random.Random(seed)
    counts = {group: Counter({outcome: 0 for outcome in OUTCOMES + ("warned",)}) for group in ("grasp files", "meshes")}
    failures = []
    exports = _exports()
    with tempfile.TemporaryDirectory(prefix="ellipgrasp-fuzz-") as tmp:
        folder = Path(tmp)
        runs = []
        for number in range(examples):
            path = folder / f"grasps{number}.json"
            path.write_bytes(grasp_file(rng))
            runs.append(("grasp files", ["evaluate", str(path), *rng.choice(OPTIONS)]))
        for number in range(meshes):
            path = mesh_file(rng, folder, number, exports)
            runs.append(("meshes", ["plan", str(path), "--rounds", "1", "--no-check", "--top", "1", "--format", "json"]))
        for group, argv in runs:
            outcome, stderr = run_cli(argv)
            counts[group][outcome] += 1
            counts[group]["warned"] += "ellipgrasp: warning: " in stderr
            if outcome in FAILURES:
                failures.append((outcome, argv, stderr))
    return counts, failures


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--examples", type=int, default=350, help="malformed grasp files (default 350)")
    parser.add_argument("--meshes", type=int, default=45, help="malformed meshes (default 45)")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--show", type=int, default=5, help="failing runs to print in full (default 5)")
    args = parser.parse_args()
    counts, failures = fuzz(args.examples, args.meshes, args.seed)
    files, meshes = counts["grasp files"], counts["meshes"]
    print(f"seed {args.seed}: {'outcome':<17} {'grasp files':>11} {'meshes':>7} {'total':>6}")
    for outcome in OUTCOMES + ("warned",):
        label = "(with a warning)" if outcome == "warned" else outcome
        print(f"{'':>{len(str(args.seed)) + 6}} {label:<17} {files[outcome]:>11} {meshes[outcome]:>7} "
              f"{files[outcome] + meshes[outcome]:>6}")
    for outcome, argv, stderr in failures[:args.show]:
        print(f"\n{outcome}: ellipgrasp {' '.join(argv)}\n{stderr}", file=sys.stderr)
    return 1 if failures else 0


if __name__ == "__main__":
    raise SystemExit(main())
