"""The physics study (``ellipgrasp physics-study --out DIR``): the grasp set of
:mod:`ellipgrasp.studies.physics_grasps` simulated in MuJoCo with both controllers, spread over the
cores. Reports the ideal controller's simulated / predicted resistance, every method's verdict
against the simulation's, how well each quality ranks the grasps by what the preload controller
holds, and the times; a figure of predicted against simulated resistance."""

from __future__ import annotations

import json
import multiprocessing
import os
import time
from concurrent.futures import ProcessPoolExecutor
from typing import Any

import numpy as np
from scipy import stats

from ellipgrasp.studies.physics_grasps import FULL, PRELOAD, QUICK, run_case, study_grasps
from ellipgrasp.studies.progress import Progress
from ellipgrasp.studies.tables import markdown_table

METHODS = ("ellipsoid", "exact", "sound", "polyhedral")
#: A direction is held by the simulation's verdict when it holds this share of the grasp's largest
#: predicted resistance (the zero-resistance test).
SMALL = 0.01


def _run_all(cases: list[dict[str, Any]], workers: int, show: bool) -> list[dict[str, Any]]:
    results: list[dict[str, Any] | None] = [None] * len(cases)
    with Progress("grasps", len(cases), enabled=show, time_left=True) as bar:
        if workers <= 1:
            for k, case in enumerate(cases):
                results[k] = run_case(case)
                bar.update()
        else:
            with ProcessPoolExecutor(workers, mp_context=multiprocessing.get_context("spawn")) as pool:
                for k, result in enumerate(pool.map(run_case, cases)):
                    results[k] = result
                    bar.update()
    return [r for r in results if r is not None]


def simulation_holds(result: dict[str, Any]) -> bool:
    """The simulation's verdict: the grasp holds a positive disturbance in every tested direction
    (12 axes and the exact weakest direction; a direction of zero predicted resistance counts as
    held only where it held the test at :data:`SMALL` x the largest predicted resistance)."""
    return bool(np.all(np.asarray(result["ideal"]["simulated"]) > 0.0))


def _ratios(results: list[dict[str, Any]]) -> dict[str, Any]:
    """Simulated / predicted over every direction of nonzero predicted resistance (ideal controller)."""
    p = np.concatenate([np.asarray(r["ideal"]["predicted"]) for r in results])
    s = np.concatenate([np.asarray(r["ideal"]["simulated"]) for r in results])
    zero_failed = np.concatenate([np.asarray(r["ideal"]["zero_failed"])[np.asarray(r["ideal"]["predicted"]) == 0]
                                  for r in results])
    ratio = s[p > 0] / p[p > 0]
    return {"directions": int(ratio.size), "median": float(np.median(ratio)),
            "p05": float(np.quantile(ratio, 0.05)), "p95": float(np.quantile(ratio, 0.95)),
            "min": float(ratio.min()), "max": float(ratio.max()),
            "within_3_percent": float(np.mean(np.abs(ratio - 1) <= 0.03)),
            "zero_directions": int(zero_failed.size), "zero_failed": int(np.sum(zero_failed)),
            "predicted": p.tolist(), "simulated": s.tolist()}


def _verdict_rows(results: list[dict[str, Any]]) -> list[list[Any]]:
    truth = np.array([simulation_holds(r) for r in results])
    rows = []
    for method in METHODS:
        says = np.array([r["fc"][method] for r in results])
        rows.append([method, f"{int(np.sum(says == truth))} / {len(results)}", int(np.sum(says & ~truth)),
                     int(np.sum(~says & truth))])
    return rows


def _ranking(results: list[dict[str, Any]]) -> list[list[Any]]:
    """Spearman correlation of each quality with the preload controller's simulated minimum resistance,
    over the grasps the exact method calls force closure."""
    fc = [r for r in results if r["fc"]["exact"]]
    held = np.array([min(r["preload"]["simulated"]) for r in fc])
    qualities = {"d_min (ellipsoid)": [r["quality"]["d_min"] for r in fc],
                 "epsilon (exact)": [r["quality"]["epsilon"] for r in fc],
                 "refined quality (ellipsoid)": [r["quality"]["refined"] for r in fc],
                 "minimum resistance at the squeeze (exact)": [min(r["preload"]["predicted_squeeze"]) for r in fc],
                 "minimum resistance (exact)": [min(r["ideal"]["predicted"]) for r in fc]}
    rows = []
    for name, values in qualities.items():
        v = np.asarray(values, dtype=float)
        ok = np.isfinite(v)
        rho = stats.spearmanr(v[ok], held[ok]).statistic if ok.sum() > 2 else float("nan")
        rows.append([name, int(ok.sum()), f"{rho:.3f}"])
    return rows


def _figure(out: str, ratios: dict[str, Any]) -> str:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    p, s = np.asarray(ratios["predicted"]), np.asarray(ratios["simulated"])
    fig, ax = plt.subplots(figsize=(5, 5))
    ax.scatter(p, s, s=8, alpha=0.6)
    top = float(max(p.max(), s.max())) * 1.05
    ax.plot([0, top], [0, top], "k--", lw=0.8, label="simulated = predicted")
    ax.fill_between([0, top], [0, 0.97 * top], [0, 1.03 * top], color="grey", alpha=0.2, label="+-3 %")
    ax.set_xlabel("predicted resistance (exact, wrench units)")
    ax.set_ylabel("simulated resistance (MuJoCo, ideal controller)")
    ax.legend(loc="upper left")
    fig.tight_layout()
    name = "predicted-vs-simulated.png"
    fig.savefig(os.path.join(out, name), dpi=110)
    plt.close(fig)
    return name


def run_physics_study(out: str, quick: bool = False, seed: int = 0, workers: int | None = None,
                      show: bool = True) -> dict[str, Any]:
    """Run the study; write ``report.md``, ``results.json`` and the figure into ``out``."""
    os.makedirs(out, exist_ok=True)
    start = time.perf_counter()
    cases = study_grasps(QUICK if quick else FULL, seed)
    workers = (len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else 2) if workers is None else workers
    results = _run_all(cases, workers, show)
    ratios = _ratios(results)
    summary = {"grasps": len(results), "workers": workers, "elapsed_s": time.perf_counter() - start,
               "ratios": {k: v for k, v in ratios.items() if k not in ("predicted", "simulated")},
               "verdicts": _verdict_rows(results), "ranking": _ranking(results),
               "seconds_per_grasp": {c: float(np.mean([r[c]["seconds"] for r in results])) for c in ("ideal", "preload")},
               "simulation_force_closure": int(sum(simulation_holds(r) for r in results))}
    summary["figure"] = _figure(out, ratios)
    with open(os.path.join(out, "results.json"), "w") as handle:
        json.dump({"summary": summary, "grasps": results}, handle, indent=1)
    with open(os.path.join(out, "report.md"), "w") as handle:
        handle.write(report_text(summary, results, quick, seed))
    return summary


def report_text(summary: dict[str, Any], results: list[dict[str, Any]], quick: bool, seed: int) -> str:
    r = summary["ratios"]
    kinds = {(x["object"], x["kind"], x["contact"]) for x in results}
    objects = sorted({k[0] for k in kinds})
    lines = [
        "# Physics study: predicted against simulated resistance (MuJoCo)", "",
        f"`ellipgrasp physics-study --out DIR{' --quick' if quick else ''} --seed {seed}` "
        f"({time.strftime('%Y-%m-%d')}, {summary['workers']} worker processes, {summary['elapsed_s']:.0f} s). "
        f"{summary['grasps']} grasps on {', '.join(objects)}: the planner's top 4-finger grasps, antipodal-style and "
        "random 3-finger grasps (contacts on the convex hull, which MuJoCo collides), each with hard and with soft "
        f"contacts (torsion 5 mm); friction 0.5, max force 5 N; {summary['simulation_force_closure']} of them hold a "
        "small disturbance in every tested direction in the simulation. Directions: the 12 signed force and torque "
        "axes and the exact method's weakest direction. Method: docs/physics.md.", "",
        "## Ideal controller: simulated / predicted resistance", "",
        markdown_table(["directions", "median", "5 %", "95 %", "min", "max", "within +-3 %", "zero-resistance "
                        "directions failing at 1 %"],
                       [[r["directions"], f"{r['median']:.4f}", f"{r['p05']:.4f}", f"{r['p95']:.4f}", f"{r['min']:.3f}",
                         f"{r['max']:.3f}", f"{100 * r['within_3_percent']:.1f} %",
                         f"{r['zero_failed']} of {r['zero_directions']}"]]), "",
        f"![predicted against simulated]({summary['figure']})", "",
        "## Force-closure verdicts against the simulation's", "",
        "The simulation's verdict (ideal controller): the grasp holds a positive disturbance in every tested "
        f"direction; a direction of zero predicted resistance is tested at {SMALL:g} x the largest predicted one.", "",
        markdown_table(["method", "agrees", "says force closure, simulation does not", "says not, simulation holds"],
                       summary["verdicts"]), "",
        f"## Preload controller ({PRELOAD:g} x max force squeeze): ranking the force-closure grasps", "",
        "Spearman correlation of each quality with the smallest simulated resistance over the tested directions:", "",
        markdown_table(["quality", "grasps", "Spearman"], summary["ranking"]), "",
        "## Times", "",
        f"{summary['seconds_per_grasp']['ideal']:.2f} s per grasp with the ideal controller and "
        f"{summary['seconds_per_grasp']['preload']:.2f} s with the preload one (13 directions, one core each, "
        f"{summary['workers']} grasps at a time; the ideal figure includes building the scene and the four methods' "
        "verdicts).", "",
    ]
    return "\n".join(lines)
