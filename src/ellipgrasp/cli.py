"""Command line: ``ellipgrasp evaluate FILE``, ``ellipgrasp demo``.

Only argument parsing and printing live here; everything is reachable from Python.
"""

from __future__ import annotations

import argparse
import json
import sys
from typing import Sequence

import numpy as np

from .evaluate import evaluate
from .grasp_io import read_grasps
from .tables import text_table


def _evaluate_command(args: argparse.Namespace) -> int:
    grasps = read_grasps(args.file)
    options = {}
    if args.method == "ellipsoid":
        options.update(cone=args.cone, space=args.space, confocal=args.confocal)
    elif args.method == "exact":
        options.update(norm=args.norm, space=args.space)
    elif args.method == "sound":
        options.update(space=args.space)
    else:
        options.update(sides=args.sides, norm=args.norm, space=args.space, test=args.test)
    results = []
    for name, grasp in grasps:
        ev = evaluate(grasp, args.method, **options)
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
    from .demo import demo_report

    print(demo_report(seed=args.seed))
    return 0


def _reproduce_command(args: argparse.Namespace) -> int:
    from .reproduce import run_reproduction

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
    from .accuracy import run_accuracy

    results = run_accuracy(args.out, quick=args.quick, seed=args.seed, show=not args.no_progress)
    print(f"report: {args.out}/report.md ({results['elapsed_s']:.0f} s)")
    head = ["model", "object", "grasps", "agreement", "false pos.", "false neg.", "Pearson", "time/grasp"]
    rows = [[h["model"], h["object"], h["grasps"], f"{100 * h['agreement']:.1f} %", f"{100 * h['false_positive_rate']:.1f} %",
             f"{100 * h['false_negative_rate']:.1f} %", "-" if h["pearson"] is None else f"{h['pearson']:.3f}",
             f"{1e6 * h['seconds_per_grasp']:.0f} us"] for h in results["headline"]]
    print(text_table(head, rows))
    return 0


def _bench_command(args: argparse.Namespace) -> int:
    from .bench import bench_json, format_bench, run_bench

    results = run_bench(quick=args.quick, seed=args.seed, show=not args.json)
    print(bench_json(results) if args.json else format_bench(results))
    return 0


def _study_arguments(parser: argparse.ArgumentParser, out: str, quick_help: str) -> None:
    """--out, --quick, --seed and --no-progress of the report-writing commands."""
    parser.add_argument("--out", default=out, help=f"output folder (default: {out})")
    parser.add_argument("--quick", action="store_true", help=quick_help)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--no-progress", action="store_true", help="no progress output on stderr")


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="ellipgrasp", description="Force closure and grasp quality by ellipsoidal friction cones.")
    commands = parser.add_subparsers(dest="command", required=True)

    ev = commands.add_parser("evaluate", help="judge the grasps of a JSON file")
    ev.add_argument("file", help="JSON file of grasps (see the README)")
    ev.add_argument("--method", choices=["ellipsoid", "polyhedral", "exact", "sound"], default="ellipsoid")
    ev.add_argument("--format", choices=["table", "json"], default="table")
    ev.add_argument("--space", choices=["wrench", "force"], default="wrench")
    ev.add_argument("--cone", choices=["paper", "single"], default="paper", help="ellipsoid cone model")
    ev.add_argument("--confocal", choices=["exact", "paper"], default="exact", help="d2's confocal root")
    ev.add_argument("--sides", type=int, default=6, help="pyramid sides (polyhedral)")
    ev.add_argument("--norm", choices=["linf", "l1"], default="linf", help="GWS kind (polyhedral)")
    ev.add_argument("--test", choices=["hull", "lp"], default="hull", help="force-closure test (polyhedral)")
    ev.set_defaults(run=_evaluate_command)

    demo = commands.add_parser("demo", help="grasps on a built-in shape, both methods, timings")
    demo.add_argument("--seed", type=int, default=0)
    demo.set_defaults(run=_demo_command)

    rep = commands.add_parser("reproduce", help="the paper's experiments as a report with figures")
    _study_arguments(rep, "report", "a smaller version in under a minute")
    rep.set_defaults(run=_reproduce_command)

    acc = commands.add_parser("accuracy", help="fast methods against exact circular-cone references")
    _study_arguments(acc, "accuracy", "one small configuration (seconds)")
    acc.set_defaults(run=_accuracy_command)

    bench = commands.add_parser("bench", help="throughput, latency, start-up and memory against the polyhedral baseline")
    bench.add_argument("--json", action="store_true", help="print the figures as one JSON object")
    bench.add_argument("--quick", action="store_true", help="small batches (seconds, not minutes)")
    bench.add_argument("--seed", type=int, default=0)
    bench.set_defaults(run=_bench_command)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return args.run(args)
    except ValueError as error:
        print(f"ellipgrasp: error: {error}", file=sys.stderr)
        return 2
