"""The accuracy study (``ellipgrasp accuracy --out DIR``): fast methods against the exact references.

Random facet grasps and antipodal-style candidates (an antipodal pair plus surface contacts: mostly
force closure, what a planner scores, where the verdict is harder) on the Stanford bunny (when the
paper extra is installed) and on an icosphere, 3, 4 and 5 contacts, several friction values, max
force 5 N. Every method is compared with ``method="exact"`` (circular cones: SOCP verdict,
support-function L-infinity epsilon, with its certified lower bound): verdict agreement,
false-positive rate (says force closure, exact says not: optimistic), false-negative rate, Pearson
and Spearman correlation of quality with the exact epsilon on the grasps both call force closure,
and the time per grasp (every option compiled).
"""

from __future__ import annotations

import json
import os
import sys
import time
from typing import Any

import numpy as np
from scipy import stats

from ellipgrasp.choices import Method
from ellipgrasp.cones import model_fit
from ellipgrasp.evaluation import evaluate
from ellipgrasp.grasp import Grasp
from ellipgrasp.mesh import SHAPES, MeshObject, antipodal_grasps, bunny_object, facet_grasps, mesh_object
from ellipgrasp.studies.tables import markdown_table

#: name -> (method, options): the fast methods judged against the exact reference.
MODELS: dict[str, tuple[Method, dict[str, Any]]] = {
    "ellipsoid paper (2 ellipsoids)": ("ellipsoid", {"cone": "paper"}),
    "ellipsoid single (1 ellipsoid)": ("ellipsoid", {"cone": "single"}),
    "ellipsoid tight (2 ellipsoids)": ("ellipsoid", {"cone": "tight"}),
    "ellipsoid paper, optimal weights": ("ellipsoid", {"cone": "paper", "weights": "optimal"}),
    "ellipsoid single, optimal weights": ("ellipsoid", {"cone": "single", "weights": "optimal"}),
    "ellipsoid single, optimal weights, scaled": ("ellipsoid", {"cone": "single", "weights": "optimal",
                                                                "scaling": True}),
    "ellipsoid paper, refined quality": ("ellipsoid", {"cone": "paper", "refine": True}),
    "ellipsoid single, optimal weights, scaled, refined": ("ellipsoid", {"cone": "single", "weights": "optimal",
                                                                         "scaling": True, "refine": True}),
    "sound (inner ellipsoids)": ("sound", {}),
}
#: Grasp samplers of the study: random facet grasps, antipodal-style candidates.
SAMPLERS = {"facet": facet_grasps, "antipodal": antipodal_grasps}
FULL: dict[str, Any] = {"grasps": 300, "contacts": (3, 4, 5), "frictions": (0.3, 0.5, 0.8),
                        "soft_grasps": 200, "soft_contacts": (2, 3, 4), "torsions": (0.001, 0.01)}
QUICK: dict[str, Any] = {"grasps": 40, "contacts": (4,), "frictions": (0.5,),
                         "soft_grasps": 30, "soft_contacts": (2,), "torsions": (0.01,)}
#: The soft-contact rows' models (the refined and scaled variants as above; friction 0.5).
SOFT_MODELS = ("ellipsoid paper (2 ellipsoids)", "ellipsoid single (1 ellipsoid)", "ellipsoid paper, refined quality",
               "ellipsoid single, optimal weights, scaled", "sound (inner ellipsoids)")


def study_objects() -> list[MeshObject]:
    """The bunny (when pybullet is installed) and a unit icosphere."""
    objects = [mesh_object(SHAPES["icosphere"]().apply_scale(20.0), "sphere")]  # radius 1
    try:
        objects.insert(0, bunny_object())
    except ValueError:
        pass
    return objects


def compare(fast, exact) -> dict:
    """Verdict and quality agreement of one Evaluation against the exact one (same grasps)."""
    a, b = np.asarray(fast.force_closure), np.asarray(exact.force_closure)
    both = a & b
    out = {
        "grasps": int(a.size),
        "exact_fc": int(b.sum()),
        "agreement": float(np.mean(a == b)),
        "false_positive_rate": float(np.mean(a & ~b)),
        "false_negative_rate": float(np.mean(~a & b)),
        "both_fc": int(both.sum()),
        "pearson": None,
        "spearman": None,
    }
    if both.sum() >= 3:
        q, e = np.asarray(fast.quality)[both], np.asarray(exact.quality)[both]
        out["pearson"] = float(np.corrcoef(q, e)[0, 1])
        out["spearman"] = float(stats.spearmanr(q, e).statistic)
    return out


def run_accuracy(out: str, quick: bool = False, seed: int = 0, show: bool = True) -> dict:
    """Run the study; write ``report.md``, ``results.json`` and one scatter figure per model."""
    settings = QUICK if quick else FULL
    os.makedirs(out, exist_ok=True)
    rows: list[dict[str, Any]] = []
    scatter: dict[str, tuple[list, list, list, list]] = {name: ([], [], [], []) for name in MODELS}
    start = time.perf_counter()
    for obj, sampler, fingers, friction in _cases(settings):
        if show:
            print(f"{obj.name}, {sampler}, {fingers} contacts, friction {friction} ...", file=sys.stderr)
        grasps = SAMPLERS[sampler](obj, fingers, settings["grasps"], friction, 5.0, seed=seed + 100 * fingers)
        t0 = time.perf_counter()
        exact = evaluate(grasps, "exact")
        exact_time = (time.perf_counter() - t0) / grasps.size
        bounds = _certified_share(exact)
        for name, (method, options) in MODELS.items():
            evaluate(grasps[:2], method, **options)  # compile / warm up
            t0 = time.perf_counter()
            fast = evaluate(grasps, method, **options)
            seconds = (time.perf_counter() - t0) / grasps.size
            row = {"object": "bunny" if "bunny" in obj.name.lower() else obj.name, "sampler": sampler,
                   "contacts": fingers, "friction": friction, "model": name, "seconds_per_grasp": seconds,
                   "exact_seconds_per_grasp": exact_time, "exact_certified_share": bounds,
                   **compare(fast, exact)}
            rows.append(row)
            for store, value in zip(scatter[name], (fast.quality, exact.quality, fast.force_closure,
                                                     exact.force_closure)):
                store.append(np.asarray(value))
    soft = soft_rows(study_objects()[0], settings, seed, show)
    figures = _figures(out, scatter)
    fits = {name: model_fit(name, 0.5) for name in ("single", "paper", "tight")}
    results = {"model_fit": fits, "targets": targets(rows, scatter),
               "settings": {k: list(v) if isinstance(v, tuple) else v for k, v in settings.items()},
               "rows": rows, "soft_rows": soft, "headline": headline(rows),
               "headline_antipodal": headline(rows, "antipodal"), "elapsed_s": time.perf_counter() - start,
               "figures": figures}
    with open(os.path.join(out, "results.json"), "w") as handle:
        json.dump(results, handle, indent=2)
    with open(os.path.join(out, "report.md"), "w") as handle:
        handle.write(_markdown(results, quick))
    return results


def _cases(settings: dict):
    """(object, sampler, contacts, friction) of every configuration of the study."""
    for obj in study_objects():
        for sampler in SAMPLERS:
            for fingers in settings["contacts"]:
                for friction in settings["frictions"]:
                    yield obj, sampler, fingers, friction


def _certified_share(exact) -> float | None:
    """Median of the exact reference's certified lower bound over its epsilon (its search's upper
    bound) on the grasps it calls force closure: how tight its epsilon is certified."""
    fc = np.asarray(exact.force_closure)
    if not fc.any():
        return None
    return float(np.median(np.asarray(exact.epsilon_lower)[fc] / np.asarray(exact.quality)[fc]))


def soft_rows(obj: MeshObject, settings: dict, seed: int, show: bool) -> list[dict]:
    """Soft contacts (torsion ``settings["torsions"]``, length units of the mesh) on ``obj``, friction
    0.5: each of :data:`SOFT_MODELS` against the exact soft reference."""
    rows = []
    for fingers in settings["soft_contacts"]:
        for torsion in settings["torsions"]:
            if show:
                print(f"{obj.name}, {fingers} soft contacts, torsion {torsion} ...", file=sys.stderr)
            hard = facet_grasps(obj, fingers, settings["soft_grasps"], 0.5, 5.0, seed=seed + 7 + 100 * fingers)
            grasps = Grasp(hard.points, hard.normals, 0.5, 5.0, 0.0, hard.torque_scale, hard.center,
                           contact="soft", torsion=torsion)
            exact = evaluate(grasps, "exact")
            for name in SOFT_MODELS:
                method, options = MODELS[name]
                t0 = time.perf_counter()
                fast = evaluate(grasps, method, **options)
                rows.append({"object": "bunny" if "bunny" in obj.name.lower() else obj.name, "contacts": fingers,
                             "torsion": torsion, "model": name, "seconds_per_grasp": (time.perf_counter() - t0) / grasps.size,
                             **compare(fast, exact)})
    return rows


def headline(rows: list[dict], sampler: str = "facet") -> list[dict]:
    """Per model, the row of 4-contact bunny grasps of ``sampler`` at friction 0.5 (the paper's
    setting), or the first such 4-contact row where the bunny is missing."""
    out = []
    for name in MODELS:
        mine = [r for r in rows if r["model"] == name and r["contacts"] == 4 and r.get("sampler", "facet") == sampler]
        pick = [r for r in mine if r["friction"] == 0.5 and r["object"] == "bunny"] or mine
        if pick:
            out.append(dict(pick[0]))
    return out


def targets(rows: list[dict], scatter: dict) -> dict:
    """The issue's targets: best non-sound agreement and correlation on 4-contact bunny grasps at
    friction 0.5, and the sound model's false positives and acceptance of clearly stable grasps."""
    head = [r for r in headline(rows) if not r["model"].startswith("sound")]
    best = max(head, key=lambda r: (r["agreement"], r["pearson"] if r["pearson"] is not None else -1.0))
    best_corr = max((r for r in head if r["pearson"] is not None), key=lambda r: r["pearson"])
    sound = next(name for name in MODELS if name.startswith("sound"))
    q, e, a, b = (np.concatenate(x) for x in scatter[sound])
    big = b & (e > 0.1 * e.max())
    return {"best_agreement": {"model": best["model"], "value": best["agreement"], "target": 0.97,
                               "pearson": best["pearson"]},
            "best_pearson": {"model": best_corr["model"], "value": best_corr["pearson"], "target": 0.98},
            "sound_false_positives": int(np.sum(a & ~b)), "sound_grasps": int(a.size),
            "sound_quality_above_epsilon": int(np.sum(q > e + 1e-9)),
            "sound_acceptance_large_epsilon": float(a[big].mean()) if big.any() else None,
            "sound_large_epsilon_grasps": int(big.sum())}


def _figures(out: str, scatter: dict) -> dict:
    from ellipgrasp.viz.figures import _figure

    names = {}
    for index, (name, (q, e, a, b)) in enumerate(scatter.items()):
        q, e, a, b = (np.concatenate(x) for x in (q, e, a, b))
        fig = _figure(5.5, 4.5)
        ax = fig.subplots()
        for mask, label, color in ((a & b, "both force closure", "tab:green"), (a & ~b, "false positive", "tab:red"),
                                   (~a & b, "false negative", "tab:purple")):
            ax.scatter(e[mask], q[mask], s=8, color=color, label=f"{label} ({mask.sum()})")
        ax.axhline(0.0, color="black", lw=0.8)
        ax.set_xlabel("exact L-inf epsilon (circular cones) [wrench units]")
        ax.set_ylabel("quality [wrench units]")
        ax.set_title(name)
        ax.legend(fontsize=8)
        ax.grid(alpha=0.3)
        file = f"accuracy_{index}.png"
        fig.savefig(os.path.join(out, file), dpi=110)
        names[name] = file
    return names


def _fmt(x, pct=False):
    if x is None:
        return "-"
    return f"{100 * x:.1f} %" if pct else f"{x:.3f}"


def _markdown(results: dict, quick: bool) -> str:
    lines = ["# Accuracy against exact circular cones", "",
             f"Command: `ellipgrasp accuracy{' --quick' if quick else ''}`; {results['elapsed_s']:.0f} s. Max force 5 N, "
             "min force 0, L-infinity GWS, torque scale 1 / (largest vertex distance from the centre of mass).", "",
             "## Headline (4 contacts, friction 0.5)", ""]
    for key, title in (("headline", "random facet grasps"), ("headline_antipodal", "antipodal-style candidates")):
        lines += [f"{title}:", "", _headline_table(results.get(key) or []), ""]
    t = results["targets"]
    met = lambda ok: "met" if ok else "missed"  # noqa: E731
    lines += ["", "## Targets", "",
              f"- Best non-sound verdict agreement (4 contacts, friction 0.5): {_fmt(t['best_agreement']['value'], True)} "
              f"by {t['best_agreement']['model']} (target 97 %: {met(t['best_agreement']['value'] >= 0.97)}).",
              f"- Its quality's correlation with the exact epsilon on both-FC grasps: "
              f"{_fmt(t['best_agreement']['pearson'])} (target 0.98: {met((t['best_agreement']['pearson'] or 0) >= 0.98)}); "
              f"the best of any model: {_fmt(t['best_pearson']['value'])} by {t['best_pearson']['model']}. d1, d2 and "
              "d_min measure an approximate GWS whose shape relative to the true one differs from grasp to grasp, so "
              "they rank grasps only roughly like epsilon; the refined quality (`refine=True`) is the true cones' "
              "support function at the ellipsoids' weakest directions after a short local search.",
              f"- Sound model, every configuration ({t['sound_grasps']} grasps): {t['sound_false_positives']} false "
              f"positives, {t['sound_quality_above_epsilon']} qualities above the exact epsilon; it accepts "
              f"{_fmt(t['sound_acceptance_large_epsilon'], True)} of the {t['sound_large_epsilon_grasps']} exact "
              "force-closure grasps with epsilon above 10 % of the largest (target 80 %). The 100,000-grasp check is "
              "`python benchmarks/sound_guarantee.py`."]
    lines += ["", "## Cone models: fit to the truncated cone (friction 0.5) and cost", "",
              "Volume of the common set inside the cone over the cone's; the largest distance from the cone's "
              "section (side and top) to the common set's, over max force; the smallest normal force in the set; "
              "the k^m combinations each grasp needs.", ""]
    head = ["model", "ellipsoids k", "volume share", "outside share", "largest gap", "lowest f_n", "3 / 4 / 5 contacts"]
    lines.append(markdown_table(head, [[name, f["ellipsoids"], _fmt(f["volume_share"], True), _fmt(f["outside_share"], True),
                                        _fmt(f["largest_gap"]), _fmt(f["lowest_force"]),
                                        " / ".join(str(f["ellipsoids"] ** m) for m in (3, 4, 5))]
                                       for name, f in results["model_fit"].items()]))
    lines += ["", "## Every configuration", ""]
    lines += ["The exact reference's epsilon is its direction search's value, an upper bound; `certified` is the median "
              "of its certified lower bound over it on the grasps it calls force closure.", ""]
    head = ["object", "grasps of", "contacts", "friction", "model", "exact FC", "agreement", "FP", "FN", "Pearson",
            "Spearman", "time / grasp", "exact time / grasp", "certified"]
    lines.append(markdown_table(head, [[r["object"], r.get("sampler", "facet"), r["contacts"], r["friction"], r["model"],
                                        r["exact_fc"],
                                        _fmt(r["agreement"], True), _fmt(r["false_positive_rate"], True),
                                        _fmt(r["false_negative_rate"], True), _fmt(r["pearson"]), _fmt(r["spearman"]),
                                        _fmt_time(r["seconds_per_grasp"]),
                                        f"{1e3 * r['exact_seconds_per_grasp']:.1f} ms",
                                        _fmt(r.get("exact_certified_share"), True)] for r in results["rows"]]))
    lines += ["", "## Figures", ""]
    lines += [f"![{name}]({file})" for name, file in results["figures"].items()]
    lines += _soft_markdown(results)
    return "\n".join(lines) + "\n"


__all__ = ["compare", "headline", "run_accuracy", "study_objects"]


def _headline_table(rows: list[dict]) -> str:
    head = ["model", "object", "grasps", "exact FC", "agreement", "false positive", "false negative", "Pearson",
            "Spearman", "time / grasp"]
    return markdown_table(head, [[h["model"], h["object"], h["grasps"], h["exact_fc"], _fmt(h["agreement"], True),
                                  _fmt(h["false_positive_rate"], True), _fmt(h["false_negative_rate"], True),
                                  _fmt(h["pearson"]), _fmt(h["spearman"]), _fmt_time(h["seconds_per_grasp"])]
                                 for h in rows])


def _fmt_time(seconds: float) -> str:
    return f"{1e6 * seconds:.1f} us" if seconds < 1e-4 else f"{1e6 * seconds:.0f} us"


def _soft_markdown(results: dict) -> list[str]:
    """The soft-contact section: every soft row against the exact soft reference."""
    rows = results.get("soft_rows") or []
    if not rows:
        return []
    head = ["object", "contacts", "torsion", "model", "exact FC", "agreement", "FP", "FN", "Pearson", "time / grasp"]
    return ["", "## Soft contacts", "",
            "Soft fingers (elliptic cone, torsion in the mesh's length units; the pybullet bunny is about 2.2 "
            "units across), friction 0.5, against `method=\"exact\"` with the same soft contacts.", "",
            markdown_table(head, [[r["object"], r["contacts"], r["torsion"], r["model"], r["exact_fc"],
                                   _fmt(r["agreement"], True), _fmt(r["false_positive_rate"], True),
                                   _fmt(r["false_negative_rate"], True), _fmt(r["pearson"]),
                                   f"{1e6 * r['seconds_per_grasp']:.0f} us"] for r in rows])]
