"""``ellipgrasp simulate MESH --grasp FILE``: each grasp's predicted (exact) and simulated (MuJoCo)
resistance along the 12 signed force and torque axes; the arguments and the command."""

from __future__ import annotations

import argparse
import json
import time
from typing import Any

import numpy as np

AXIS_NAMES = ("+fx", "+fy", "+fz", "+tx", "+ty", "+tz", "-fx", "-fy", "-fz", "-tx", "-ty", "-tz")


def add_simulate_parser(sub: Any, positive_number: Any) -> None:
    sim = sub.add_parser("simulate", help="predicted against simulated resistance in MuJoCo (the physics extra)")
    sim.add_argument("mesh", help="mesh or URDF file, 'bunny' or a built-in shape (as for plan), in metres")
    sim.add_argument("--grasp", required=True, help="JSON grasp file (the output of plan --format json works)")
    sim.add_argument("--controller", choices=("ideal", "preload"), default="ideal",
                     help="ideal: finger forces from the exact method for each disturbance; preload: position "
                          "fingers squeezing with --preload x max force")
    sim.add_argument("--preload", type=positive_number(), default=0.3, help="preload share of max force (default 0.3)")
    sim.add_argument("--format", choices=["table", "json"], default="table")
    sim.set_defaults(run=simulate_command)
    study = sub.add_parser("physics-study", help="the physics study: predicted against simulated resistance (MuJoCo)")
    study.add_argument("--out", default="physics-study", help="output folder (default: physics-study)")
    study.add_argument("--quick", action="store_true", help="a few grasps (a minute)")
    study.add_argument("--seed", type=int, default=0)
    study.add_argument("--no-progress", action="store_true", help="no progress output on stderr")
    study.set_defaults(run=physics_study_command)


def _single_grasps(path: str) -> list:
    from ellipgrasp.io import read_grasps

    out = []
    for name, grasp in read_grasps(path):
        if grasp.dim != 3:
            raise ValueError(f"{path}: {name}: simulate needs spatial grasps.")
        for index in np.ndindex(grasp.batch_shape):
            out.append((name + (f"[{','.join(map(str, index))}]" if index else ""), grasp[index] if index else grasp))
    return out


def simulate_command(args: argparse.Namespace) -> int:
    try:
        from ellipgrasp.physics import build_scene, simulate_directions
    except ImportError:
        raise ValueError("simulate needs MuJoCo: pip install 'ellipgrasp[physics]'") from None
    from ellipgrasp.mesh import resolve_object
    from ellipgrasp.studies.tables import text_table

    if not 0.0 < args.preload <= 1.0:
        raise ValueError(f"--preload must be a share of max force in (0, 1]; got {args.preload!r}.")
    obj = resolve_object(args.mesh)
    if not obj.units.startswith("metres"):
        raise ValueError(f"simulate needs a mesh in metres; {obj.name} looks like {obj.units} (scale it to metres).")
    results = []
    for name, grasp in _single_grasps(args.grasp):
        start = time.perf_counter()
        try:
            scene = build_scene(obj, grasp, args.controller, args.preload)
        except ValueError as error:
            raise ValueError(f"{args.grasp}: {name}: {error}") from None
        result = simulate_directions(scene)
        results.append((name, result, time.perf_counter() - start, scene.normal_deviation))
    if args.format == "json":
        print(json.dumps({"mesh": obj.name, "controller": args.controller, "preload": args.preload, "grasps": [
            {"name": name, "seconds": seconds, "normal_deviation_deg": deviation,
             "directions": [{"u": u.tolist(), "predicted": float(p), "simulated": float(s)}
                            for u, p, s in zip(r.directions, r.predicted, r.simulated)]}
            for name, r, seconds, deviation in results]}, indent=2))
        return 0
    for name, r, seconds, deviation in results:
        print(f"{name}: {args.controller} controller, {seconds:.1f} s"
              + (f" (normals moved to the mesh faces by up to {deviation:.1f} deg)" if deviation > 0.01 else ""))
        rows = [[AXIS_NAMES[k], r.predicted[k], r.simulated[k], "-" if not np.isfinite(r.ratio[k]) else r.ratio[k]]
                for k in range(len(r.predicted))]
        print(text_table(["direction", "predicted", "simulated", "ratio"], rows))
    return 0


def physics_study_command(args: argparse.Namespace) -> int:
    try:
        from ellipgrasp.studies.physics_study import run_physics_study
    except ImportError:
        raise ValueError("physics-study needs MuJoCo: pip install 'ellipgrasp[physics]'") from None
    if args.seed < 0:
        raise ValueError(f"--seed must be an integer >= 0; got {args.seed}.")
    summary = run_physics_study(args.out, quick=args.quick, seed=args.seed, show=not args.no_progress)
    r = summary["ratios"]
    print(f"report: {args.out}/report.md ({summary['elapsed_s']:.0f} s, {summary['grasps']} grasps)")
    print(f"ideal controller: {100 * r['within_3_percent']:.1f} % of {r['directions']} directions within 3 % of the "
          f"prediction (median {r['median']:.4f}); {r['zero_failed']} of {r['zero_directions']} zero-resistance "
          "directions fail at 1 %")
    return 0
