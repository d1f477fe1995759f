"""The commands behind ``ellipgrasp evaluate``, ``demo``, ``reproduce``, ``accuracy``, ``plan``, ``show``,
``bench`` and ``warmup``: each takes the parsed arguments, does the work through the library and prints; returns 0.
Bad input raises ValueError (``main`` prints it as one line)."""

from __future__ import annotations

import argparse
import json
import os
import time
from collections.abc import Callable, Collection
from typing import Any

import numpy as np

from ellipgrasp.evaluation import evaluate
from ellipgrasp.io import grasps_document, read_grasp_items, read_grasps
from ellipgrasp.studies.tables import text_table


def _task_wrench(text: str) -> tuple[list[float], list[float]]:
    """``"fx,fy,fz,tx,ty,tz"`` (N and N m) -> (force, torque); ValueError naming --resist otherwise."""
    try:
        values = [float(word) for word in text.split(",")]
    except ValueError:
        values = []
    if len(values) != 6 or not all(np.isfinite(values)) or not any(values):
        raise ValueError(f"--resist must be six numbers 'fx,fy,fz,tx,ty,tz' (N and N m, not all zero); got {text!r}.")
    return values[:3], values[3:]


def _resist_command(args: argparse.Namespace, grasps: list) -> int:
    """``evaluate FILE --resist W``: whether, and with which margin, each grasp holds the task wrench."""
    from ellipgrasp.methods.resistance import RESISTANCE_METHODS, resistance

    if args.method not in RESISTANCE_METHODS:
        raise ValueError(f"--resist takes --method {', '.join(RESISTANCE_METHODS)}; got {args.method!r}.")
    force, torque = _task_wrench(args.resist)
    takes = {"ellipsoid": ("cone",), "exact": ("norm",), "polyhedral": ("sides", "norm")}[args.method]
    given = {"cone": args.cone, "sides": args.sides, "norm": args.norm, "refine": args.refine or None,
             "preset": args.preset, "confocal": args.confocal, "test": args.test}
    for key, value in given.items():
        if value is not None and key not in takes:
            raise ValueError(f"--{key} is not an option of --resist with --method {args.method} (it takes "
                             f"{', '.join('--' + k for k in takes)}).")
    options = {key: given[key] for key in takes if given[key] is not None}
    rows, out = [], []
    for name, grasp in grasps:
        if grasp.dim != 3:
            raise ValueError(f"{os.path.basename(args.file)}: {name}: --resist needs spatial grasps.")
        try:
            res = resistance(grasp, method=args.method, force=force, torque=torque, **options)
        except (ValueError, TypeError) as error:
            raise ValueError(f"{os.path.basename(args.file)}: {name}: {error}") from None
        for index in np.ndindex(grasp.batch_shape):
            label = name + (f"[{','.join(map(str, index))}]" if index else "")
            margin, value = float(res.margin[index][0]), float(res.resistance[index][0])
            rows.append([label, grasp.contact_count, margin >= 1.0, margin, value])
            out.append({"name": label, "holds": margin >= 1.0, "margin": margin, "resistance": value})
    if args.format == "json":
        print(json.dumps({"method": args.method, "force": force, "torque": torque, "grasps": out}, indent=2))
        return 0
    print(f"task wrench: force {force} N, torque {torque} N m; method: {args.method}")
    print(text_table(["grasp", "contacts", "holds", "margin", "resistance"], rows))
    return 0


def evaluate_command(args: argparse.Namespace) -> int:
    grasps = read_grasps(args.file)
    if args.resist is not None:
        return _resist_command(args, grasps)
    given = {"cone": args.cone, "confocal": args.confocal, "refine": args.refine or None, "preset": args.preset,
             "sides": args.sides, "norm": args.norm, "test": args.test}
    takes = {"ellipsoid": ("cone", "confocal", "refine", "preset"), "exact": ("norm",), "sound": (),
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


def demo_command(args: argparse.Namespace) -> int:
    from ellipgrasp.studies.demo import demo_report

    print(demo_report(seed=args.seed))
    return 0


def reproduce_command(args: argparse.Namespace) -> int:
    from ellipgrasp.studies.reproduce import run_reproduction

    results = run_reproduction(args.out, quick=args.quick, seed=args.seed, show=not args.no_progress)
    sw = results["switching_angle_deg"]
    rows = results["table1"]["rows"]
    print(f"report: {args.out}/report.md ({results['elapsed_s']:.0f} s)")
    print(f"2-D switching angle: ellipsoid {sw['ellipsoid']:.2f} deg, polyhedral {sw['polyhedral']:.2f} deg (paper 120)")
    for m in ("3", "4"):
        print(f"{m} contacts: polyhedral {rows[m]['polyhedral_seconds']:.4f} s, "
              f"ellipsoid {rows[m]['ellipsoid_seconds']:.5f} s, "
              f"ratio {rows[m]['ratio']:.0f}")
    spatial = results["spatial"]
    corr = spatial["correlation_both_fc"]
    print(f"agreement {100 * spatial['agreement']:.1f} % of {spatial['grasps']} (paper 90 %), correlation "
          f"{'-' if corr is None else f'{corr:.3f}'} (paper 0.96)")
    return 0


def accuracy_command(args: argparse.Namespace) -> int:
    from ellipgrasp.studies.accuracy import run_accuracy

    results = run_accuracy(args.out, quick=args.quick, seed=args.seed, show=not args.no_progress)
    print(f"report: {args.out}/report.md ({results['elapsed_s']:.0f} s)")
    head = ["model", "object", "grasps", "agreement", "false pos.", "false neg.", "Pearson", "time/grasp"]
    rows = [[h["model"], h["object"], h["grasps"], f"{100 * h['agreement']:.1f} %", f"{100 * h['false_positive_rate']:.1f} %",
             f"{100 * h['false_negative_rate']:.1f} %", "-" if h["pearson"] is None else f"{h['pearson']:.3f}",
             f"{1e6 * h['seconds_per_grasp']:.0f} us"] for h in results["headline"]]
    print(text_table(head, rows))
    return 0


def plan_command(args: argparse.Namespace) -> int:
    from ellipgrasp.mesh import resolve_object
    from ellipgrasp.mesh.planning import plan_grasps

    obj = resolve_object(args.mesh)
    result = _plan(obj, args, plan_grasps)
    search = {"seconds": result.seconds, "grasps_scored": result.evaluated, "rounds": result.rounds,
              "restarts": result.settings["restarts"], "check_seconds": result.check_seconds,
              "kernel_load_seconds": result.settings["kernel_load_seconds"]}
    if args.format == "json":
        out = grasps_document([p.to_dict() for p in result.grasps], mesh=obj.name, units=obj.units,
                              settings=result.settings, search=search)
        print(json.dumps(out, indent=2))
        return 0
    print(obj.describe())
    print(f"searched {result.seconds:.3f} s (after {search['kernel_load_seconds']:.2f} s loading the compiled kernels): "
          f"{result.evaluated:,} grasps scored in {result.rounds} refinement rounds"
          + ("" if args.no_check else f"; polyhedral check {result.check_seconds:.2f} s"))
    rows = [[rank + 1, p.force_closure, p.quality, "-" if p.exact_epsilon is None else p.exact_epsilon,
             "-" if p.polyhedral_epsilon is None else p.polyhedral_epsilon]
            + ([] if p.jaw is None else [p.jaw["width"]]) for rank, p in enumerate(result.grasps)]
    print(text_table(["grasp", "force closure", "quality (d_min)", "exact epsilon",
                      f"polyhedral epsilon ({args.sides} sides)"] + (["jaw width"] if args.gripper == "parallel" else []),
                     rows))
    for rank, p in enumerate(result.grasps):
        print(f"grasp {rank + 1}:")
        print(text_table(["contact", "point", "inward normal"],
                         [[i + 1, " ".join(f"{x:+.4f}" for x in p.grasp.points[i]),
                           " ".join(f"{x:+.4f}" for x in p.grasp.normals[i])] for i in range(p.grasp.contact_count)]))
    return 0


def _plan(obj, args: argparse.Namespace, plan_grasps):
    """The fingertip planner, or with ``--gripper parallel`` the parallel-jaw one (soft pads)."""
    torsion = 0.005 if args.pad_torsion_given is None else args.pad_torsion_given
    if args.gripper == "parallel":
        from ellipgrasp.mesh.jaw_planning import plan_jaw_grasps

        given = [flag for flag, value in (("--fingers", args.fingers), ("--reach", args.reach)) if value is not None]
        if given or args.anywhere:
            raise ValueError(f"{(given or ['--anywhere'])[0]} is an option of --gripper fingertips; a parallel jaw has "
                             "two pads where it closes (set --max-width and --pad-torsion).")
        width = float(np.max(obj.mesh.extents)) if args.max_width is None else args.max_width
        return plan_jaw_grasps(obj, max_width=width, torsion=torsion, friction=args.friction,
                               max_force=args.max_force, top=args.top, time_budget=args.time_budget, rounds=args.rounds,
                               cone=args.cone, check=not args.no_check, sides=args.sides, seed=args.seed,
                               objective=args.objective or "refined")
    given = [flag for flag, value in (("--max-width", args.max_width), ("--pad-torsion", args.pad_torsion_given))
             if value is not None]
    if given:
        raise ValueError(f"{given[0]} is an option of --gripper parallel.")
    return plan_grasps(obj, fingers=4 if args.fingers is None else args.fingers, top=args.top,
                       time_budget=args.time_budget, friction=args.friction, max_force=args.max_force, cone=args.cone,
                       seed=args.seed, check=not args.no_check, sides=args.sides,
                       reach=None if args.anywhere else (0.01 if args.reach is None else args.reach), rounds=args.rounds,
                       objective=args.objective or "refined")


def _jaw_of(item: Any, path: str, index: int) -> dict | None:
    """The checked ``jaw`` object of a decoded grasp object (``plan --gripper parallel`` writes one),
    or None; ``path`` and ``index`` name it in errors."""
    jaw = item.get("jaw") if isinstance(item, dict) else None
    if jaw is None:
        return None
    try:
        axis, approach = (np.asarray(jaw[key], dtype=float) for key in ("axis", "approach"))
    except (TypeError, KeyError, ValueError):
        raise ValueError(f"{os.path.basename(path)}: grasp {index}: jaw must hold 'axis' and 'approach' vectors.") from None
    if (axis.shape != (3,) or approach.shape != (3,) or not (np.all(np.isfinite(axis)) and np.all(np.isfinite(approach)))
            or np.linalg.norm(axis) == 0.0 or np.linalg.norm(approach) == 0.0):
        raise ValueError(f"{os.path.basename(path)}: grasp {index}: jaw 'axis' and 'approach' must be non-zero "
                         "vectors of 3 finite numbers.")
    return {"axis": axis / np.linalg.norm(axis), "approach": approach / np.linalg.norm(approach)}


def _check_output(option: str, path: str, formats: Collection[str] | None = None) -> None:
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


def show_command(args: argparse.Namespace) -> int:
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
    grasps, items = read_grasp_items(args.grasp)
    if not 1 <= args.index <= len(grasps):
        raise ValueError(f"index must be between 1 and {len(grasps)} (the grasps in {args.grasp}); got {args.index}.")
    name, grasp = grasps[args.index - 1]
    if grasp.batch_shape != () or grasp.dim != 3:
        raise ValueError(f"grasp must be one spatial grasp; {name} in {args.grasp} has batch shape {grasp.batch_shape} "
                         f"and {grasp.dim}-D contacts.")
    scene = grasp_scene(obj, grasp, args.cone, args.sides, jaw=_jaw_of(items[args.index - 1], args.grasp, args.index - 1))
    if args.out is not None:
        from ellipgrasp.viz.page import write_scene_page

        _write_output("--out", args.out, lambda: write_scene_page(args.out, scene))
        print(f"wrote {args.out} (interactive page of {name})")
    if args.png is not None:
        from ellipgrasp.viz.figures import grasp_figure

        _write_output("--png", args.png, lambda: grasp_figure(scene).savefig(args.png, dpi=110))
        print(f"wrote {args.png} (picture of {name})")
    return 0


def bench_command(args: argparse.Namespace) -> int:
    from ellipgrasp.studies.bench import bench_json, format_bench, run_bench

    results = run_bench(quick=args.quick, seed=args.seed, show=not args.json)
    print(bench_json(results) if args.json else format_bench(results))
    return 0


def warmup_command(args: argparse.Namespace) -> int:
    from ellipgrasp.studies.warmup import warm_up

    start = time.perf_counter()
    warm_up(show=True)
    print(f"kernels compiled or loaded in {time.perf_counter() - start:.1f} s")
    return 0
