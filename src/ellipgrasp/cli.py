"""Command line: ``ellipgrasp evaluate FILE``, ``demo``, ``reproduce``, ``accuracy``, ``plan MESH``,
``show MESH``, ``bench``.

Only argument parsing and printing live here; everything is reachable from Python.

Exit codes: 0 done; 2 bad input (arguments, files, meshes) or an output file that cannot be written,
with one line ``ellipgrasp: error: ...`` on stderr; 1 when stdout is closed before all output is
written (``ellipgrasp evaluate f.json | head -1``: the rest is dropped quietly, as the Python docs
recommend for SIGPIPE); 130 on Ctrl-C. Any other exception is a bug and keeps its traceback.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import sys
import warnings
from typing import Callable, Sequence

import numpy as np

from ellipgrasp.cones import CONE_NAMES
from ellipgrasp.evaluation import evaluate
from ellipgrasp.io import read_grasps
from ellipgrasp.studies.tables import text_table


def _evaluate_command(args: argparse.Namespace) -> int:
    grasps = read_grasps(args.file)
    given = {"cone": args.cone, "confocal": args.confocal, "refine": args.refine or None, "sides": args.sides,
             "norm": args.norm, "test": args.test}
    takes = {"ellipsoid": ("cone", "confocal", "refine"), "exact": ("norm",), "sound": (),
             "polyhedral": ("sides", "norm", "test")}[args.method]
    for key, value in given.items():
        if value is not None and key not in takes:
            raise ValueError(f"--{key} is not an option of --method {args.method} (it takes "
                             f"{', '.join('--' + k for k in takes) or 'only --space'}).")
    options = {"space": args.space, **{key: given[key] for key in takes if given[key] is not None}}
    results = []
    for name, grasp in grasps:
        try:
            ev = evaluate(grasp, args.method, **options)
        except (ValueError, TypeError) as error:  # name the grasp that failed
            raise ValueError(f"{os.path.basename(args.file)}: {name}: {error}") from None
        results.append((name, grasp, ev))
    if args.format == "json":
        out = {
            "method": args.method,
            "options": results[0][2].options,
            "grasps": [{"name": name, "contacts": g.contact_count, **ev.summary()} for name, g, ev in results],
        }
        for item in out["grasps"]:
            item.pop("method", None)
        print(json.dumps(out, indent=2))
        return 0
    extra = ["d1", "d2", "distance"] if args.method == "ellipsoid" else []
    headers = ["grasp", "contacts", "force closure", "quality"] + extra
    rows = []
    for name, grasp, ev in results:
        for index in np.ndindex(ev.force_closure.shape):
            row = [name + (f"[{','.join(map(str, index))}]" if index else ""), grasp.contact_count,
                   bool(ev.force_closure[index]), float(ev.quality[index])]
            row += [float(getattr(ev, key)[index]) for key in extra]
            rows.append(row)
    print(f"method: {args.method}  options: {results[0][2].options}")
    print(text_table(headers, rows))
    return 0


def _demo_command(args: argparse.Namespace) -> int:
    from ellipgrasp.studies.demo import demo_report

    print(demo_report(seed=args.seed))
    return 0


def _reproduce_command(args: argparse.Namespace) -> int:
    from ellipgrasp.studies.reproduce import run_reproduction

    results = run_reproduction(args.out, quick=args.quick, seed=args.seed, show=not args.no_progress)
    sw = results["switching_angle_deg"]
    rows = results["table1"]["rows"]
    print(f"report: {args.out}/report.md ({results['elapsed_s']:.0f} s)")
    print(f"2-D switching angle: ellipsoid {sw['ellipsoid']:.2f} deg, polyhedral {sw['polyhedral']:.2f} deg (paper 120)")
    for m in ("3", "4"):
        print(f"{m} contacts: polyhedral {rows[m]['polyhedral_seconds']:.4f} s, ellipsoid {rows[m]['ellipsoid_seconds']:.5f} s, "
              f"ratio {rows[m]['ratio']:.0f}")
    spatial = results["spatial"]
    corr = spatial["correlation_both_fc"]
    print(f"agreement {100 * spatial['agreement']:.1f} % of {spatial['grasps']} (paper 90 %), correlation "
          f"{'-' if corr is None else f'{corr:.3f}'} (paper 0.96)")
    return 0


def _accuracy_command(args: argparse.Namespace) -> int:
    from ellipgrasp.studies.accuracy import run_accuracy

    results = run_accuracy(args.out, quick=args.quick, seed=args.seed, show=not args.no_progress)
    print(f"report: {args.out}/report.md ({results['elapsed_s']:.0f} s)")
    head = ["model", "object", "grasps", "agreement", "false pos.", "false neg.", "Pearson", "time/grasp"]
    rows = [[h["model"], h["object"], h["grasps"], f"{100 * h['agreement']:.1f} %", f"{100 * h['false_positive_rate']:.1f} %",
             f"{100 * h['false_negative_rate']:.1f} %", "-" if h["pearson"] is None else f"{h['pearson']:.3f}",
             f"{1e6 * h['seconds_per_grasp']:.0f} us"] for h in results["headline"]]
    print(text_table(head, rows))
    return 0


def _plan_command(args: argparse.Namespace) -> int:
    from ellipgrasp.mesh import resolve_object
    from ellipgrasp.mesh.planning import plan_grasps

    obj = resolve_object(args.mesh)
    result = plan_grasps(obj, fingers=args.fingers, top=args.top, time_budget=args.time_budget, friction=args.friction,
                         max_force=args.max_force, cone=args.cone, seed=args.seed, check=not args.no_check,
                         sides=args.sides, reach=None if args.anywhere else args.reach, rounds=args.rounds)
    search = {"seconds": result.seconds, "grasps_scored": result.evaluated, "rounds": result.rounds,
              "restarts": result.settings["restarts"], "check_seconds": result.check_seconds,
              "kernel_load_seconds": result.settings["kernel_load_seconds"]}
    if args.format == "json":
        out = {"mesh": obj.name, "units": obj.units, "settings": result.settings, "search": search,
               "grasps": [p.to_dict() for p in result.grasps]}
        print(json.dumps(out, indent=2))
        return 0
    print(obj.describe())
    print(f"searched {result.seconds:.3f} s (after {search['kernel_load_seconds']:.2f} s loading the compiled kernels): "
          f"{result.evaluated:,} grasps scored in {result.rounds} refinement rounds"
          + ("" if args.no_check else f"; polyhedral check {result.check_seconds:.2f} s"))
    rows = [[rank + 1, p.force_closure, p.quality, "-" if p.polyhedral_epsilon is None else p.polyhedral_epsilon]
            for rank, p in enumerate(result.grasps)]
    print(text_table(["grasp", "force closure", "quality (d_min)", f"polyhedral epsilon ({args.sides} sides)"], rows))
    for rank, p in enumerate(result.grasps):
        print(f"grasp {rank + 1}:")
        print(text_table(["contact", "point", "inward normal"],
                         [[i + 1, " ".join(f"{x:+.4f}" for x in p.grasp.points[i]),
                           " ".join(f"{x:+.4f}" for x in p.grasp.normals[i])] for i in range(p.grasp.contact_count)]))
    return 0


def _check_output(option: str, path: str, formats: Sequence[str] | None = None) -> None:
    """ValueError naming ``option`` unless ``path`` can be a new file (its folder exists), checked
    before the work; ``formats``: the extensions allowed (none: the default format)."""
    folder = os.path.dirname(os.path.abspath(path))
    if not os.path.isdir(folder):
        raise ValueError(f"{option}: cannot write {path!r}: the folder {folder!r} does not exist.")
    if os.path.isdir(path):
        raise ValueError(f"{option}: cannot write {path!r}: it is a folder.")
    extension = os.path.splitext(path)[1].lower().lstrip(".")
    if formats is not None and extension and extension not in formats:
        raise ValueError(f"{option}: cannot write {path!r}: unknown picture format {extension!r}; "
                         f"use one of {', '.join(sorted(formats))}.")


def _write_output(option: str, path: str, write: Callable[[], object]) -> None:
    """Run ``write``; an OSError becomes a ValueError naming ``option`` and ``path``."""
    try:
        write()
    except OSError as error:
        raise ValueError(f"{option}: cannot write {path!r}: {error.strerror or error}.") from None


def _show_command(args: argparse.Namespace) -> int:
    from ellipgrasp.mesh import resolve_object
    from ellipgrasp.viz.scene import grasp_scene

    if args.out is None and args.png is None:
        raise ValueError("out: give --out PAGE.html, --png PICTURE.png or both.")
    if args.out is not None:
        _check_output("--out", args.out)
    if args.png is not None:
        from matplotlib.backend_bases import FigureCanvasBase

        _check_output("--png", args.png, FigureCanvasBase.get_supported_filetypes())
    obj = resolve_object(args.mesh)
    grasps = read_grasps(args.grasp)
    if not 1 <= args.index <= len(grasps):
        raise ValueError(f"index must be between 1 and {len(grasps)} (the grasps in {args.grasp}); got {args.index}.")
    name, grasp = grasps[args.index - 1]
    if grasp.batch_shape != () or grasp.dim != 3:
        raise ValueError(f"grasp must be one spatial grasp; {name} in {args.grasp} has batch shape {grasp.batch_shape} "
                         f"and {grasp.dim}-D contacts.")
    scene = grasp_scene(obj, grasp, args.cone, args.sides)
    if args.out is not None:
        from ellipgrasp.viz.page import write_scene_page

        _write_output("--out", args.out, lambda: write_scene_page(args.out, scene))
        print(f"wrote {args.out} (interactive page of {name})")
    if args.png is not None:
        from ellipgrasp.viz.figures import grasp_figure

        _write_output("--png", args.png, lambda: grasp_figure(scene).savefig(args.png, dpi=110))
        print(f"wrote {args.png} (picture of {name})")
    return 0


def _bench_command(args: argparse.Namespace) -> int:
    from ellipgrasp.studies.bench import bench_json, format_bench, run_bench

    results = run_bench(quick=args.quick, seed=args.seed, show=not args.json)
    print(bench_json(results) if args.json else format_bench(results))
    return 0


#: Most pyramid sides accepted (a 64-sided pyramid is within 0.12 % of its circular cone; the
#: L-infinity hull of m contacts has (sides + 1)^m points).
MAX_SIDES = 64
#: Most fingers ``plan`` accepts: the paper cone model scores 2^m ellipsoid combinations per grasp,
#: so that 12 fingers already take 17 s for two refinement rounds on a 2-core machine.
MAX_FINGERS = 16


class _UsageError(Exception):
    """A command line that argparse refused; its message is one line."""


class _ParserExit(Exception):
    """argparse is done (``--help``): exit with ``status``."""

    def __init__(self, status: int) -> None:
        super().__init__(status)
        self.status = status


class _Parser(argparse.ArgumentParser):
    """ArgumentParser whose errors are one line (no usage) and which returns instead of exiting."""

    def error(self, message: str):
        raise _UsageError(f"{message.rstrip('.')} (see '{self.prog} --help').")

    def exit(self, status: int = 0, message: str | None = None):
        if message:
            print(_one_line(message.strip()), file=sys.stderr)
        raise _ParserExit(status)


def _shown(text: str, limit: int = 40) -> str:
    """``repr(text)``, cut to about ``limit`` characters."""
    return repr(text) if len(text) <= limit else repr(text[:limit]) + "..."


def integer(low: int, high: int | None = None) -> Callable[[str], int]:
    """argparse type: an integer from ``low`` (to ``high``)."""
    bounds = f">= {low}" if high is None else f"from {low} to {high}"

    def parse(text: str) -> int:
        try:
            value = int(text)
        except ValueError:
            value = None
        if value is None or value < low or (high is not None and value > high):
            raise argparse.ArgumentTypeError(f"must be an integer {bounds}; got {_shown(text)}.")
        return value

    return parse


def positive_number(zero: bool = False) -> Callable[[str], float]:
    """argparse type: a finite number > 0 (>= 0 with ``zero``); NaN and inf are refused."""
    bounds = ">= 0" if zero else "> 0"

    def parse(text: str) -> float:
        try:
            value = float(text)
        except ValueError:
            value = math.nan
        if not math.isfinite(value) or value < 0.0 or (value == 0.0 and not zero):
            raise argparse.ArgumentTypeError(f"must be a finite number {bounds}; got {_shown(text)}.")
        return value

    return parse


_SIDES = integer(3, MAX_SIDES)
_COUNT = integer(1)
_SEED = integer(0)


def _study_arguments(parser: argparse.ArgumentParser, out: str, quick_help: str) -> None:
    """--out, --quick, --seed and --no-progress of the report-writing commands."""
    parser.add_argument("--out", default=out, help=f"output folder (default: {out})")
    parser.add_argument("--quick", action="store_true", help=quick_help)
    parser.add_argument("--seed", type=_SEED, default=0)
    parser.add_argument("--no-progress", action="store_true", help="no progress output on stderr")


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(prog="ellipgrasp", description="Force closure and grasp quality by ellipsoidal friction cones.")
    commands = parser.add_subparsers(dest="command", required=True)

    ev = commands.add_parser("evaluate", help="judge the grasps of a JSON file")
    ev.add_argument("file", help="JSON file of grasps (see the README)")
    ev.add_argument("--method", choices=["ellipsoid", "polyhedral", "exact", "sound"], default="ellipsoid")
    ev.add_argument("--format", choices=["table", "json"], default="table")
    ev.add_argument("--space", choices=["wrench", "force"], default="wrench")
    ev.add_argument("--cone", choices=list(CONE_NAMES), help="ellipsoid cone model (default paper)")
    ev.add_argument("--confocal", choices=["exact", "paper"], help="d2's confocal root (ellipsoid; default exact)")
    ev.add_argument("--refine", action="store_true", help="quality measured on the true cones (ellipsoid method)")
    ev.add_argument("--sides", type=_SIDES, help=f"pyramid sides, 3 to {MAX_SIDES} (polyhedral; default 6)")
    ev.add_argument("--norm", choices=["linf", "l1"], help="GWS kind (polyhedral, exact; default linf)")
    ev.add_argument("--test", choices=["hull", "lp"], help="force-closure test (polyhedral; default hull)")
    ev.set_defaults(run=_evaluate_command)

    demo = commands.add_parser("demo", help="grasps on a built-in shape, both methods, timings")
    demo.add_argument("--seed", type=_SEED, default=0)
    demo.set_defaults(run=_demo_command)

    rep = commands.add_parser("reproduce", help="the paper's experiments as a report with figures")
    _study_arguments(rep, "report", "a smaller version in under a minute")
    rep.set_defaults(run=_reproduce_command)

    acc = commands.add_parser("accuracy", help="fast methods against exact circular-cone references")
    _study_arguments(acc, "accuracy", "one small configuration (seconds)")
    acc.set_defaults(run=_accuracy_command)

    plan = commands.add_parser("plan", help="the best grasps of a mesh within a time budget")
    plan.add_argument("mesh", help="mesh file (OBJ, STL, PLY, GLB, ...), 'bunny', or a built-in shape: "
                                   "box, capsule, cylinder, icosphere, cone, torus")
    plan.add_argument("--fingers", type=integer(2, MAX_FINGERS), default=4, help=f"contacts per grasp, 2 to {MAX_FINGERS}")
    plan.add_argument("--top", type=_COUNT, default=5, help="how many grasps to list (default 5)")
    plan.add_argument("--time-budget", type=positive_number(), default=0.5, help="seconds of search (default 0.5)")
    plan.add_argument("--friction", type=positive_number(), default=0.5)
    plan.add_argument("--max-force", type=positive_number(), default=5.0, help="max normal force per finger [N]")
    plan.add_argument("--cone", choices=["paper", "single"], default="paper", help="ellipsoid cone model")
    plan.add_argument("--sides", type=_SIDES, default=6, help=f"pyramid sides of the polyhedral check, 3 to {MAX_SIDES}")
    plan.add_argument("--no-check", action="store_true", help="skip the polyhedral epsilon of the chosen grasps")
    plan.add_argument("--reach", type=positive_number(zero=True), default=0.01,
                      help="contacts within this share of the object's size of its convex hull (default 0.01)")
    plan.add_argument("--anywhere", action="store_true", help="contacts anywhere on the surface (no --reach)")
    plan.add_argument("--rounds", type=_COUNT, default=None,
                      help="exactly this many refinement rounds instead of the time budget (reproducible)")
    plan.add_argument("--seed", type=_SEED, default=0)
    plan.add_argument("--format", choices=["table", "json"], default="table")
    plan.set_defaults(run=_plan_command)

    show = commands.add_parser("show", help="a grasp on its mesh as an interactive 3-D page and/or a picture")
    show.add_argument("mesh", help="mesh file, 'bunny' or a built-in shape (as for plan)")
    show.add_argument("--grasp", required=True, help="JSON grasp file (the output of plan --format json works)")
    show.add_argument("--index", type=_COUNT, default=1, help="which grasp of the file (1 = first, the best of a plan)")
    show.add_argument("--out", help="write the interactive page here (self-contained HTML)")
    show.add_argument("--png", help="write a static picture here")
    show.add_argument("--cone", choices=["paper", "single"], default="paper", help="ellipsoid cone model drawn")
    show.add_argument("--sides", type=_SIDES, default=6, help=f"pyramid sides of the polyhedral GWS, 3 to {MAX_SIDES}")
    show.set_defaults(run=_show_command)

    bench = commands.add_parser("bench", help="throughput, latency, start-up and memory against the polyhedral baseline")
    bench.add_argument("--json", action="store_true", help="print the figures as one JSON object")
    bench.add_argument("--quick", action="store_true", help="small batches (seconds, not minutes)")
    bench.add_argument("--seed", type=_SEED, default=0)
    bench.set_defaults(run=_bench_command)
    return parser


def _one_line(text: str) -> str:
    """``text`` with line breaks and other unprintable characters escaped, so that it is one line."""
    return "".join(c if c.isprintable() else repr(c)[1:-1] for c in text)


def _error(message: str) -> None:
    """Print ``ellipgrasp: error: MESSAGE`` as one line on stderr."""
    print(_one_line(f"ellipgrasp: error: {message}"), file=sys.stderr)


def _show_warning(message, category, filename, lineno, file=None, line=None) -> None:
    """Warnings as one line each: ``ellipgrasp: warning: ...``."""
    print(_one_line(f"ellipgrasp: warning: {message}"), file=sys.stderr)


def _drop_stdout() -> None:
    """Point stdout at devnull so that the flush at exit does not fail again (the Python docs' note
    on SIGPIPE); a stdout without a file descriptor (captured in-process) is left as it is."""
    try:
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
    except (OSError, ValueError, AttributeError):
        pass


def _run(argv: Sequence[str] | None) -> int:
    """Parse and run one command; stdout is flushed here, so that a closed pipe raises here."""
    try:
        args = build_parser().parse_args(argv)
    except _ParserExit as done:
        code = done.status
    else:
        code = args.run(args)
    sys.stdout.flush()
    return code


def main(argv: Sequence[str] | None = None) -> int:
    """Run the command line on ``argv`` (default ``sys.argv[1:]``); returns the exit code.

    Bad input (an argument argparse refuses, ValueError, TypeError, an OSError such as an unreadable
    or unwritable path, MemoryError) prints one line ``ellipgrasp: error: ...`` on stderr and
    returns 2; stdout closed early (BrokenPipeError) returns 1 quietly; Ctrl-C returns 130.
    Warnings print as one line each. Any other exception is a bug and propagates with its traceback.
    """
    with warnings.catch_warnings():
        warnings.showwarning = _show_warning
        try:
            return _run(argv)
        except BrokenPipeError:
            _drop_stdout()
            return 1
        except _UsageError as error:
            _error(str(error))
        except (ValueError, TypeError) as error:
            _error(str(error) or type(error).__name__)
        except MemoryError as error:
            _error(f"out of memory{f' ({error})' if str(error) else ''}: the input is too large.")
        except OSError as error:
            _error(f"{error.strerror or error}{f' ({error.filename!r})' if error.filename else ''}.")
        except KeyboardInterrupt:
            print("ellipgrasp: interrupted.", file=sys.stderr)
            return 130
    return 2
