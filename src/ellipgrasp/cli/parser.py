"""The argument parser of the command line: one sub-parser per command, argument types that refuse
bad values with one line, and choices taken from the library's registries (``ellipgrasp.choices``)."""

from __future__ import annotations

import argparse
import math
import sys
from collections.abc import Callable

from ellipgrasp.choices import CONE_NAMES, CONFOCAL_ROOTS, METHOD_NAMES, NORMS, PRESETS, SHAPE_NAMES, SPACES, TESTS
from ellipgrasp.cli import commands
from ellipgrasp.cli.dataset import add_dataset_parser
from ellipgrasp.cli.simulate import add_simulate_parser

#: Most pyramid sides accepted (a 64-sided pyramid is within 0.12 % of its circular cone; the
#: L-infinity hull of m contacts has (sides + 1)^m points).
MAX_SIDES = 64


#: Most fingers ``plan`` accepts: the paper cone model scores 2^m ellipsoid combinations per grasp,
#: so that 12 fingers already take 17 s for two refinement rounds on a 2-core machine.
MAX_FINGERS = 16


class UsageError(Exception):
    """A command line that argparse refused; its message is one line."""


class ParserExit(Exception):
    """argparse is done (``--help``): exit with ``status``."""

    def __init__(self, status: int) -> None:
        super().__init__(status)
        self.status = status


class Parser(argparse.ArgumentParser):
    """ArgumentParser whose errors are one line (no usage) and which returns instead of exiting."""

    def error(self, message: str):
        raise UsageError(f"{message.rstrip('.')} (see '{self.prog} --help').")

    def exit(self, status: int = 0, message: str | None = None):
        if message:
            print(one_line(message.strip()), file=sys.stderr)
        raise ParserExit(status)


def one_line(text: str) -> str:
    """``text`` with line breaks and other unprintable characters escaped, so that it is one line."""
    return "".join(c if c.isprintable() else repr(c)[1:-1] for c in text)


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
    """The ``ellipgrasp`` parser; each sub-parser's ``run`` default is its command function."""
    parser = Parser(prog="ellipgrasp", description="Force closure and grasp quality by ellipsoidal friction cones.")
    sub = parser.add_subparsers(dest="command", required=True)
    _evaluate_parser(sub.add_parser("evaluate", help="judge the grasps of a JSON file"))
    demo = sub.add_parser("demo", help="grasps on a built-in shape, both methods, timings")
    demo.add_argument("--seed", type=_SEED, default=0)
    demo.set_defaults(run=commands.demo_command)
    rep = sub.add_parser("reproduce", help="the paper's experiments as a report with figures")
    _study_arguments(rep, "report", "a smaller version in under a minute")
    rep.set_defaults(run=commands.reproduce_command)
    acc = sub.add_parser("accuracy", help="fast methods against exact circular-cone references")
    _study_arguments(acc, "accuracy", "one small configuration (seconds)")
    acc.set_defaults(run=commands.accuracy_command)
    _plan_parser(sub.add_parser("plan", help="the best grasps of a mesh within a time budget"))
    _show_parser(sub.add_parser("show", help="a grasp on its mesh as an interactive 3-D page and/or a picture"))
    bench = sub.add_parser("bench", help="throughput, latency, start-up and memory against the polyhedral baseline")
    bench.add_argument("--json", action="store_true", help="print the figures as one JSON object")
    bench.add_argument("--quick", action="store_true", help="small batches (seconds, not minutes)")
    bench.add_argument("--seed", type=_SEED, default=0)
    bench.set_defaults(run=commands.bench_command)
    add_dataset_parser(sub, integer, positive_number, _SEED)
    add_simulate_parser(sub, positive_number)
    warm = sub.add_parser("warmup", help="compile every kernel once, ahead of time (cached for later runs)")
    warm.set_defaults(run=commands.warmup_command)
    return parser


def _evaluate_parser(ev: argparse.ArgumentParser) -> None:
    ev.add_argument("file", help="JSON file of grasps (see the README)")
    ev.add_argument("--method", choices=METHOD_NAMES, default="ellipsoid")
    ev.add_argument("--format", choices=["table", "json"], default="table")
    ev.add_argument("--space", choices=SPACES, default="wrench")
    ev.add_argument("--cone", choices=CONE_NAMES, help="ellipsoid cone model (default paper)")
    ev.add_argument("--confocal", choices=CONFOCAL_ROOTS, help="d2's confocal root (ellipsoid; default exact)")
    ev.add_argument("--refine", action="store_true", help="quality measured on the true cones (ellipsoid method)")
    ev.add_argument("--preset", choices=PRESETS, help="ellipsoid option set: paper (the paper's model) or accurate "
                                                      "(closest to the exact cones, about 1 ms a grasp)")
    ev.add_argument("--sides", type=_SIDES, help=f"pyramid sides, 3 to {MAX_SIDES} (polyhedral; default 6)")
    ev.add_argument("--norm", choices=NORMS, help="GWS kind (polyhedral, exact; default linf)")
    ev.add_argument("--test", choices=TESTS, help="force-closure test (polyhedral; default hull)")
    ev.add_argument("--resist", metavar="FX,FY,FZ,TX,TY,TZ",
                    help="whether each grasp holds this task wrench (N and N m, e.g. the object's weight "
                         "'0,0,-9.81,0,0,0'), and its margin; --method exact, ellipsoid or polyhedral")
    ev.set_defaults(run=commands.evaluate_command)


def _plan_parser(plan: argparse.ArgumentParser) -> None:
    plan.add_argument("mesh", help="mesh file (OBJ, STL, PLY, GLB, ...) or URDF, 'bunny', or a built-in shape: "
                                   + ", ".join(SHAPE_NAMES))
    plan.add_argument("--gripper", choices=("fingertips", "parallel"), default="fingertips",
                      help="fingertips (point contacts, the default) or a parallel jaw with soft pads")
    plan.add_argument("--fingers", type=integer(2, MAX_FINGERS), default=None,
                      help=f"contacts per grasp, 2 to {MAX_FINGERS} (fingertips; default 4)")
    plan.add_argument("--max-width", type=positive_number(), default=None,
                      help="the parallel jaw's opening, length units (default: the object's largest extent)")
    plan.add_argument("--pad-torsion", type=positive_number(zero=True), default=None, dest="pad_torsion_given",
                      help="the pads' torsional friction mu_tau, length units (parallel; default 0.005)")
    plan.add_argument("--top", type=_COUNT, default=5, help="how many grasps to list (default 5)")
    plan.add_argument("--time-budget", type=positive_number(), default=0.5, help="seconds of search (default 0.5)")
    plan.add_argument("--friction", type=positive_number(), default=0.5)
    plan.add_argument("--max-force", type=positive_number(), default=5.0, help="max normal force per finger [N]")
    plan.add_argument("--cone", choices=CONE_NAMES, default="paper", help="ellipsoid cone model")
    plan.add_argument("--sides", type=_SIDES, default=6, help=f"pyramid sides of the polyhedral check, 3 to {MAX_SIDES}")
    plan.add_argument("--no-check", action="store_true", help="skip the polyhedral epsilon of the chosen grasps")
    plan.add_argument("--reach", type=positive_number(zero=True), default=None,
                      help="contacts within this share of the object's size of its convex hull (fingertips; default 0.01)")
    plan.add_argument("--anywhere", action="store_true", help="contacts anywhere on the surface (no --reach)")
    plan.add_argument("--rounds", type=_COUNT, default=None,
                      help="exactly this many refinement rounds instead of the time budget (reproducible)")
    plan.add_argument("--objective", choices=("dmin", "refined", "exact"), default=None,
                      help="what the best candidates are ranked by after the d_min search (default refined)")
    plan.add_argument("--seed", type=_SEED, default=0)
    plan.add_argument("--format", choices=["table", "json"], default="table")
    plan.set_defaults(run=commands.plan_command)


def _show_parser(show: argparse.ArgumentParser) -> None:
    show.add_argument("mesh", help="mesh file, 'bunny' or a built-in shape (as for plan)")
    show.add_argument("--grasp", required=True, help="JSON grasp file (the output of plan --format json works)")
    show.add_argument("--index", type=_COUNT, default=1, help="which grasp of the file (1 = first, the best of a plan)")
    show.add_argument("--out", help="write the interactive page here (self-contained HTML)")
    show.add_argument("--png", help="write a static picture here")
    show.add_argument("--cone", choices=CONE_NAMES, default="paper", help="ellipsoid cone model drawn")
    show.add_argument("--sides", type=_SIDES, default=6, help=f"pyramid sides of the polyhedral GWS, 3 to {MAX_SIDES}")
    show.set_defaults(run=commands.show_command)
