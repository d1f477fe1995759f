"""``ellipgrasp dataset SOURCES... --out DIR`` (make a grasp data set) and ``ellipgrasp dataset
summary DIR`` (what one holds): the arguments and the command."""

from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Callable
from typing import Any

from ellipgrasp.choices import CONE_NAMES, PRESETS

#: Exit code when some objects failed (they are listed in the manifest; rerunning retries them).
FAILED = 3


def add_dataset_parser(sub: Any, integer: Callable, positive_number: Callable, seed: Callable) -> None:
    """The ``dataset`` sub-parser (the argument types are the parser module's)."""
    ds = sub.add_parser("dataset", help="a grasp data set (Parquet) over many objects, on Dask; 'dataset summary DIR'")
    ds.add_argument("sources", nargs="+", metavar="SOURCE",
                    help="mesh or URDF files, folders (searched recursively), globs, built-in shapes; or 'summary DIR'")
    ds.add_argument("--out", help="the data set's folder (objects/*.parquet and manifest.json)")
    ds.add_argument("--per-object", type=integer(1), default=100, help="grasps kept per object (default 100)")
    ds.add_argument("--gripper", choices=("fingertips", "parallel"), default="fingertips")
    ds.add_argument("--fingers", type=integer(2, 16), default=None, help="contacts per fingertip grasp (default 4)")
    ds.add_argument("--sampler", choices=("antipodal", "surface"), default="antipodal",
                    help="fingertip candidates: an antipodal pair plus surface points (default), or surface points")
    ds.add_argument("--friction", type=positive_number(), default=0.5)
    ds.add_argument("--max-force", type=positive_number(), default=5.0, help="max normal force per contact [N]")
    ds.add_argument("--min-force", type=positive_number(zero=True), default=0.0, help="min normal force per contact [N]")
    ds.add_argument("--max-width", type=positive_number(), default=None,
                    help="the parallel jaw's opening, length units (default: each object's largest extent)")
    ds.add_argument("--pad-torsion", type=positive_number(zero=True), default=None,
                    help="the parallel jaw's pads' torsional friction, length units (default 0.005)")
    ds.add_argument("--preset", choices=PRESETS, help="the ellipsoid method's option set (default: the paper's model)")
    ds.add_argument("--cone", choices=CONE_NAMES, help="the ellipsoid cone model")
    ds.add_argument("--plan", action="store_true", help="keep the planner's top grasps instead of all sampled ones")
    ds.add_argument("--plan-rounds", type=integer(1), default=20, help="the planner's refinement rounds (default 20)")
    ds.add_argument("--also", default="", help="also label a subsample by these methods: exact,sound,polyhedral")
    ds.add_argument("--also-share", type=positive_number(), default=0.1, help="the labelled share of each object's rows")
    ds.add_argument("--chunk", type=integer(64), default=20_000, help="most grasps per task (default 20,000)")
    ds.add_argument("--seed", type=seed, default=0)
    ds.add_argument("--workers", type=integer(0), default=None,
                    help="worker processes of the embedded Dask cluster (default: one per core; 0: this process)")
    ds.add_argument("--scheduler", help="tcp://HOST:PORT of an existing Dask scheduler instead of the embedded cluster")
    ds.add_argument("--overwrite", action="store_true", help="replace a data set already in --out")
    ds.add_argument("--format", choices=["table", "json"], default="table", help="summary: a table or JSON")
    ds.add_argument("--values", choices=("all", "dmin"), default="all",
                    help="every ellipsoid value (default) or the verdict and d_min only (early rejection, faster)")
    ds.add_argument("--quiet", action="store_true", help="no progress bar and no summary line (failures still warn)")
    ds.set_defaults(run=dataset_command)


def _summary_command(args: argparse.Namespace) -> int:
    from ellipgrasp.dataset import format_summary, summary

    if len(args.sources) != 2 or args.out is not None:
        raise ValueError("dataset summary takes one folder: 'ellipgrasp dataset summary DIR' (a source named "
                         "'summary' is given as ./summary).")
    result = summary(args.sources[1])
    print(json.dumps(result, indent=1) if args.format == "json" else format_summary(result))
    return 0


def _options(args: argparse.Namespace) -> dict[str, Any]:
    """The DatasetOptions fields the arguments set; ValueError for an option of the other gripper."""
    wrong = ([("--fingers", args.fingers)] if args.gripper == "parallel" else
             [("--max-width", args.max_width), ("--pad-torsion", args.pad_torsion)])
    for flag, value in wrong:
        if value is not None:
            raise ValueError(f"{flag} is not an option of --gripper {args.gripper}.")
    also = tuple(word.strip() for word in args.also.split(",") if word.strip())
    return {"per_object": args.per_object, "fingers": args.fingers or 4, "gripper": args.gripper,
            "sampler": args.sampler, "friction": args.friction, "max_force": args.max_force,
            "min_force": args.min_force, "max_width": args.max_width,
            "torsion": 0.005 if args.pad_torsion is None else args.pad_torsion, "preset": args.preset,
            "cone": args.cone, "values": args.values, "plan": args.plan, "plan_rounds": args.plan_rounds, "also": also,
            "also_share": args.also_share, "chunk": args.chunk, "seed": args.seed}


def dataset_command(args: argparse.Namespace) -> int:
    if args.sources[0] == "summary":
        return _summary_command(args)
    from ellipgrasp.dataset import DatasetOptions, build_dataset

    if args.out is None:
        raise ValueError("out: give the data set's folder, --out DIR.")
    options = DatasetOptions(**_options(args))
    manifest = build_dataset(args.sources, args.out, options, workers=args.workers, scheduler=args.scheduler,
                             overwrite=args.overwrite, show=not args.quiet)
    totals, engine = manifest["totals"], manifest["engine"]
    if not args.quiet:
        resumed = f", {engine['resumed_tasks']} tasks kept from an earlier run" if engine["resumed_tasks"] else ""
        print(f"wrote {args.out}: {totals['rows']:,} grasps of {totals['ok']} objects "
              f"({100 * totals['force_closure'] / max(totals['rows'], 1):.1f} % force closure), {totals['failed']} failed, "
              f"in {manifest['seconds']:.1f} s on {engine['engine']} ({engine['workers']} workers){resumed}")
    failed = [o for o in manifest["objects"] if o["status"] != "ok"]
    for entry in failed[:10]:
        print(f"ellipgrasp: warning: {entry['object_id']} ({entry['source']}) failed: {entry['error']}", file=sys.stderr)
    if len(failed) > 10:
        print(f"ellipgrasp: warning: {len(failed) - 10} more objects failed (see manifest.json)", file=sys.stderr)
    return FAILED if failed else 0
