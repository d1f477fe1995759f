"""Command line: ``ellipgrasp evaluate FILE``, ``demo``, ``reproduce``, ``accuracy``, ``plan MESH``,
``show MESH``, ``bench``.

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
        if args.refine:
            options.update(refine=True)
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


def _plan_command(args: argparse.Namespace) -> int:
    from .mesh import resolve_object
    from .plan import plan_grasps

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


def _show_command(args: argparse.Namespace) -> int:
    from .mesh import resolve_object
    from .scene import grasp_scene

    obj = resolve_object(args.mesh)
    grasps = read_grasps(args.grasp)
    if not 1 <= args.index <= len(grasps):
        raise ValueError(f"index must be between 1 and {len(grasps)} (the grasps in {args.grasp}); got {args.index}.")
    name, grasp = grasps[args.index - 1]
    if grasp.batch_shape != () or grasp.dim != 3:
        raise ValueError(f"grasp must be one spatial grasp; {name} in {args.grasp} has batch shape {grasp.batch_shape} "
                         f"and {grasp.dim}-D contacts.")
    if args.out is None and args.png is None:
        raise ValueError("out: give --out PAGE.html, --png PICTURE.png or both.")
    scene = grasp_scene(obj, grasp, args.cone, args.sides)
    if args.out is not None:
        from .view import write_scene_page

        write_scene_page(args.out, scene)
        print(f"wrote {args.out} (interactive page of {name})")
    if args.png is not None:
        from .plot import grasp_figure

        grasp_figure(scene).savefig(args.png, dpi=110)
        print(f"wrote {args.png} (picture of {name})")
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
    ev.add_argument("--refine", action="store_true", help="quality measured on the true cones (ellipsoid method)")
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

    plan = commands.add_parser("plan", help="the best grasps of a mesh within a time budget")
    plan.add_argument("mesh", help="mesh file (OBJ, STL, PLY, GLB, ...), 'bunny', or a built-in shape: "
                                   "box, capsule, cylinder, icosphere, cone, torus")
    plan.add_argument("--fingers", type=int, default=4)
    plan.add_argument("--top", type=int, default=5, help="how many grasps to list (default 5)")
    plan.add_argument("--time-budget", type=float, default=0.5, help="seconds of search (default 0.5)")
    plan.add_argument("--friction", type=float, default=0.5)
    plan.add_argument("--max-force", type=float, default=5.0, help="max normal force per finger [N]")
    plan.add_argument("--cone", choices=["paper", "single"], default="paper", help="ellipsoid cone model")
    plan.add_argument("--sides", type=int, default=6, help="pyramid sides of the polyhedral check")
    plan.add_argument("--no-check", action="store_true", help="skip the polyhedral epsilon of the chosen grasps")
    plan.add_argument("--reach", type=float, default=0.01,
                      help="contacts within this share of the object's size of its convex hull (default 0.01)")
    plan.add_argument("--anywhere", action="store_true", help="contacts anywhere on the surface (no --reach)")
    plan.add_argument("--rounds", type=int, default=None,
                      help="exactly this many refinement rounds instead of the time budget (reproducible)")
    plan.add_argument("--seed", type=int, default=0)
    plan.add_argument("--format", choices=["table", "json"], default="table")
    plan.set_defaults(run=_plan_command)

    show = commands.add_parser("show", help="a grasp on its mesh as an interactive 3-D page and/or a picture")
    show.add_argument("mesh", help="mesh file, 'bunny' or a built-in shape (as for plan)")
    show.add_argument("--grasp", required=True, help="JSON grasp file (the output of plan --format json works)")
    show.add_argument("--index", type=int, default=1, help="which grasp of the file (1 = first, the best of a plan)")
    show.add_argument("--out", help="write the interactive page here (self-contained HTML)")
    show.add_argument("--png", help="write a static picture here")
    show.add_argument("--cone", choices=["paper", "single"], default="paper", help="ellipsoid cone model drawn")
    show.add_argument("--sides", type=int, default=6, help="pyramid sides of the polyhedral GWS")
    show.set_defaults(run=_show_command)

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
