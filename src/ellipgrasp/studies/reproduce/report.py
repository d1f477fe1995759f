"""Run the paper's experiments and write ``report.md``, PNG figures and ``results.json``."""

from __future__ import annotations

import json
import os
import sys
import time
from datetime import UTC, datetime
from typing import Any

import numpy as np

from ellipgrasp.mesh import bunny_object
from ellipgrasp.studies.machine import machine_info
from ellipgrasp.studies.paper import SPATIAL_FRICTION, SPATIAL_MAX_FORCE, SPATIAL_SIDES, planar_study_grasp
from ellipgrasp.studies.reproduce.planar import planar_study
from ellipgrasp.studies.reproduce.spatial import PAPER, agreement_and_correlation, time_table
from ellipgrasp.studies.tables import markdown_table
from ellipgrasp.studies.timing import format_seconds

FULL: dict[str, Any] = {"table_grasps": 30, "agreement_grasps": 1000, "hull_grasps": None, "zero_checks": 10, "step_deg": 1.0}
QUICK: dict[str, Any] = {"table_grasps": 4, "agreement_grasps": 150, "hull_grasps": 12, "zero_checks": 3, "step_deg": 5.0}


def _save(fig, path: str) -> str:
    fig.savefig(path, dpi=110)
    return os.path.basename(path)


def _figures(out: str, planar: dict, spatial: dict, show: bool) -> dict[str, str]:
    from ellipgrasp.viz import figures as plot

    if show:
        print("figures ...", file=sys.stderr)
    names = {}
    alphas = [60.0, 100.0, 120.0, 140.0, 160.0, 180.0]
    fig = plot.planar_gws_figure(alphas, [planar_study_grasp(a, "ellipsoid") for a in alphas],
                                 [planar_study_grasp(a, "polyhedral") for a in alphas])
    names["fig8_gws"] = _save(fig, os.path.join(out, "fig8_gws.png"))
    a = np.array(planar["alpha_deg"])
    fig = plot.planar_quality_figure(a, np.array(planar["sweep"]["ellipsoid"]["quality"]),
                                     np.array(planar["sweep"]["polyhedral"]["quality"]),
                                     {k: planar["switching_angle_deg"][k] for k in ("ellipsoid", "polyhedral")})
    names["fig8_quality"] = _save(fig, os.path.join(out, "fig8_quality.png"))
    fig = plot.planar_combinations_figure(planar_study_grasp(150.0, "ellipsoid"),
                                          "alpha = 150 deg: GWS ellipses (Eqs. 17-21), common set")
    names["fig4"] = _save(fig, os.path.join(out, "fig4.png"))
    values = spatial["values"]
    eps = np.array([np.nan if x is None else x for x in values["epsilon"]])
    known = np.isfinite(eps)
    d_min = np.array(values["d_min"])[known]
    ell_fc, poly_fc = np.array(values["ellipsoid_fc"])[known], np.array(values["polyhedral_fc"])[known]
    index = np.flatnonzero(known)
    eps = eps[known]
    both = np.flatnonzero(ell_fc & poly_fc)
    if both.size:
        pick = int(index[both[np.argmax(eps[both])]])
        fig = plot.spatial_gws_figure(spatial["_batch"][pick], SPATIAL_SIDES)
        names["fig10"] = _save(fig, os.path.join(out, "fig10.png"))
        spatial["fig10_grasp"] = pick
    corr = spatial["correlation_both_fc"]
    fig = plot.quality_scatter_figure(d_min, eps, ell_fc, poly_fc, corr if corr is not None else float("nan"))
    names["fig11"] = _save(fig, os.path.join(out, "fig11.png"))
    return names


def _num(x) -> str:
    return "-" if x is None else f"{x:.3f}"


def _pct(x: float) -> str:
    return f"{100 * x:.1f} %"


def _markdown(results: dict, figures: dict[str, str], command: str) -> str:
    """The report: headline, the 2-D study, the 3-D study, where we differ, settings."""
    lines = _headline(results, command) + _planar_section(results, figures) + _spatial_section(results, figures)
    lines += _differences() + _settings_section(results, command)
    return "\n".join(lines)


def _table1_rows(table: dict) -> list[list]:
    """Table I's rows: times per grasp of both methods and their ratio, this run and the paper's."""
    rows1 = []
    for m in ("3", "4"):
        r = table["rows"][m]
        rows1.append([f"{m} contacts, polyhedral (6 sides, L-inf, qhull)", format_seconds(r["polyhedral_seconds"]),
                      format_seconds(PAPER["polyhedral_seconds"][m])])
        rows1.append([f"{m} contacts, ellipsoid (FC + d_min + exact distance)", format_seconds(r["ellipsoid_seconds"]),
                      format_seconds(PAPER["ellipsoid_seconds"][m])])
        rows1.append([f"{m} contacts, ellipsoid verdict only", format_seconds(r["ellipsoid_verdict_seconds"]), "-"])
        rows1.append([f"{m} contacts, ratio polyhedral / ellipsoid", f"{r['ratio']:.0f}",
                      f"{PAPER['polyhedral_seconds'][m] / PAPER['ellipsoid_seconds'][m]:.0f}"])
    qr = table["quick_rejection_seconds"]
    rows1.append([f"quick rejection (origin clearly outside: {table['quick_rejection_rule']}, 4 contacts)",
                  format_seconds(qr) if qr else "-",
                  format_seconds(PAPER["quick_rejection_seconds"])])
    return rows1


def _headline(results: dict, command: str) -> list[str]:
    settings, table, spatial = results["settings"], results["table1"], results["spatial"]
    sw, corr = results["planar"]["switching_angle_deg"], spatial["correlation_both_fc"]
    return [
        "# Reproduction of the paper's section IV",
        "",
        f"Generated {results['generated']} by `{command}` in {results['elapsed_s']:.0f} s"
        + (" (quick version: fewer grasps)" if settings["quick"] else "") + ".",
        "",
        "## Headline",
        "",
        markdown_table(["result", "this run", "paper"], [
            ["2-D switching angle, ellipsoid", f"{sw['ellipsoid']:.2f} deg", "120 deg"],
            ["2-D switching angle, polyhedral", f"{sw['polyhedral']:.2f} deg", "120 deg"],
            ["3 contacts: polyhedral / ellipsoid time", f"{format_seconds(table['rows']['3']['polyhedral_seconds'])} / "
             f"{format_seconds(table['rows']['3']['ellipsoid_seconds'])}", "0.1948 s / 0.0020 s"],
            ["4 contacts: polyhedral / ellipsoid time", f"{format_seconds(table['rows']['4']['polyhedral_seconds'])} / "
             f"{format_seconds(table['rows']['4']['ellipsoid_seconds'])}", "2.0704 s / 0.0046 s"],
            ["force-closure agreement (4 contacts)", f"{_pct(spatial['agreement'])} of {spatial['grasps']}", "90 %"],
            ["quality correlation", f"{corr:.3f}" if corr is not None else "-", "0.96"],
        ]),
        "",
    ]


def _planar_section(results: dict, figures: dict[str, str]) -> list[str]:
    planar = results["planar"]
    sw = planar["switching_angle_deg"]
    lines = [
        "## 2-D study (Figs. 7-8)",
        "",
        "Two fingers on a circle, force-only wrench space, friction 1/sqrt 3, maximum normal force 5 sqrt 3 N; "
        "the polyhedral cone (a planar cone is exactly its two edges) has normal force >= 5/sqrt 2 N, the ellipsoid "
        "method uses the paper's two ellipsoids (Eqs. 15-16).",
        "",
        markdown_table(["method", "switching angle (bisection to 0.01 deg)", "paper"], [
            ["ellipsoid", f"{sw['ellipsoid']:.3f} deg", "120 deg"],
            ["polyhedral, hull (epsilon > 0)", f"{sw['polyhedral']:.3f} deg", "120 deg"],
            ["polyhedral, LP test", f"{sw['polyhedral_lp']:.3f} deg", "-"],
        ]),
        "",
    ]
    a = planar["alpha_deg"]
    step = max(1, int(round(20.0 / (a[1] - a[0])))) if len(a) > 1 else 1
    sweep_rows = []
    for i in range(0, len(a), step):
        e, p = planar["sweep"]["ellipsoid"], planar["sweep"]["polyhedral"]
        sweep_rows.append([f"{a[i]:g}", e["force_closure"][i], f"{e['quality'][i]:.3f}", p["force_closure"][i],
                           f"{p['quality'][i]:.3f}"])
    return lines + [
        markdown_table(["alpha [deg]", "ellipsoid FC", "d_min [N]", "polyhedral FC", "epsilon [N]"], sweep_rows),
        "",
        f"![Fig. 8: GWS for several alpha]({figures['fig8_gws']})",
        "",
        f"![quality against alpha]({figures['fig8_quality']})",
        "",
        f"![Fig. 4: the four GWS ellipses and their common set]({figures['fig4']})",
        "",
    ]


def _spatial_section(results: dict, figures: dict[str, str]) -> list[str]:
    table, spatial, settings = results["table1"], results["spatial"], results["settings"]
    conf = spatial["confusion"]
    rows1 = _table1_rows(table)
    lines = [
        "## 3-D study on the Stanford bunny (Table I, Figs. 10-11)",
        "",
        f"Object: {results['bunny']['name']}, {results['bunny']['faces']} faces, watertight "
        f"{results['bunny']['watertight']}; reference point the centre of mass; torque scale "
        f"{results['bunny']['torque_scale']:.4f} (1 / largest vertex distance from it). Friction {SPATIAL_FRICTION}, "
        f"maximum normal force {SPATIAL_MAX_FORCE} N, minimum 0; contacts at the centroids of distinct random facets, "
        f"inward normals, seed {settings['seed']}.",
        "",
        "### Table I: time per grasp",
        "",
        f"Mean over {table['rows']['4']['grasps']} grasps per contact count, one grasp at a time, both methods in "
        "the same run on this machine; the paper's column is its Xeon 2.32 GHz.",
        "",
        markdown_table(["", "this run", "paper"], rows1),
        "",
        "### Force-closure agreement",
        "",
        f"{spatial['grasps']} random 4-contact grasps; the ellipsoid verdict (paper model) against the exact LP verdict "
        f"of the 6-sided L-infinity polyhedral model. Agreement {_pct(spatial['agreement'])} (paper: 90 %).",
        "",
        markdown_table(["", "polyhedral FC", "polyhedral not FC"], [
            ["ellipsoid FC", conf["both"], conf["ellipsoid_only"]],
            ["ellipsoid not FC", conf["polyhedral_only"], conf["neither"]],
        ]),
        "",
        f"Where the verdicts differ the grasp is marginal: median |d_min| {spatial['disagreeing_median_abs_d_min']:.3f} "
        f"against a median d_min of {spatial['agreeing_fc_median_d_min']:.3f} on grasps both call force closure."
        if spatial["disagreeing_median_abs_d_min"] is not None and spatial["agreeing_fc_median_d_min"] is not None else "",
        "",
    ]
    lines += _correlation_lines(spatial, figures)
    if "fig10" in figures:
        lines += [
            "### Fig. 10: one grasp's GWS",
            "",
            f"Grasp {spatial['fig10_grasp']} of the agreement set (both methods force closure, the largest "
            "epsilon). The polyhedral GWS is projected exactly (hull of the projected vertex sums); the ellipsoid "
            "common set by the hull of its projected boundary points along 40,000 random rays.",
            "",
            f"![Fig. 10: GWS in force and torque space]({figures['fig10']})",
            "",
        ]
    return lines


def _correlation_lines(spatial: dict, figures: dict[str, str]) -> list[str]:
    corr = spatial["correlation_both_fc"]
    return [
        "### Quality correlation (Fig. 11)",
        "",
        "With a zero minimum force the polyhedral GWS always contains the zero wrench, so every grasp the LP calls "
        "not force closure has epsilon exactly 0; the others got their epsilon from the qhull hull "
        f"({spatial['hulls']} hulls, {spatial['zero_checks']} of them on grasps that are not force closure to confirm "
        f"the 0; hull verdict = LP verdict on {spatial['hull_equals_lp']} of {spatial['hulls']}). We correlate the "
        "ellipsoid d_min with the polyhedral epsilon on the grasps both methods call force closure "
        f"({spatial['both_fc_pairs']} pairs): Pearson {_num(corr)}, Spearman {_num(spatial['spearman_both_fc'])} "
        "(paper: 0.96). Why those pairs: outside force closure epsilon is 0 while d_min is negative, so those pairs "
        "measure the verdicts again, not the quality. Over all "
        f"{spatial['known_pairs']} grasps with a known epsilon the Pearson correlation is {_num(spatial['correlation_all'])}, "
        f"and {_num(spatial['correlation_all_clipped'])} with d_min clipped at 0 (epsilon's own convention outside "
        "force closure).",
        "",
        f"![Fig. 11: quality scatter]({figures['fig11']})",
        "",
    ]


def _differences() -> list[str]:
    return [
        "## Where we differ from the paper",
        "",
        "- **Torque scale.** The paper does not give gamma. We use the project's rule "
        "([conventions](../conventions.md#reference-point-and-torque-scale)), 1 / (largest distance from the "
        "centre of mass to a vertex), which also makes the result independent of the bunny's scale (unstated in the "
        "paper; pybullet's bunny is about 2 units tall).",
        "- **Polyhedral cone.** The paper's 6-sided cone has no stated orientation or apex. Ours is inscribed in the "
        "circular cone, its first edge along each contact's default tangent (the coordinate axis least aligned with "
        "the normal, projected), and contains the zero force (apex), so each contact has 7 vertices and the "
        "4-contact L-infinity hull has 7^4 = 2401 input points.",
        "- **Which values are correlated.** Not stated in the paper; see above (d_min against epsilon on the grasps "
        "both methods call force closure). Our correlation there is lower than the paper's 0.96; d1, d2 and the "
        "exact distance to the ellipsoid common set correlate about as well as d_min, so the gap comes from the "
        "shape of the approximated GWS (Eq. 13 is an outer approximation of each Minkowski sum, and the paper "
        "itself notes that the ellipsoid GWS runs off the polyhedral one in torque space), not from d_min's "
        "approximation of the distance. The pair selection, the unstated torque scale and the paper's sample "
        "size (not given) may account for the rest.",
        "- **Polyhedral verdicts in the agreement study** come from the exact LP test (the same polyhedral model), "
        "and the hull (about a second per grasp) is built only where the LP finds force closure; elsewhere epsilon "
        "is 0 by construction, which the zero checks confirm.",
        "- **Timings.** Our machine is newer than the paper's; the ratios, measured side by side in one run, are the "
        "comparable figures. Our ellipsoid time includes d1, d2 (with the exact confocal root), d_min and the exact "
        "distance for all 2^m combinations.",
        "- **The 2-D study's figure.** The paper's Fig. 8 plots are not described numerically; we show the GWS for "
        "several alpha and the quality curves. Both methods switch at 120 deg as the paper says.",
        "",
    ]


def _settings_section(results: dict, command: str) -> list[str]:
    settings, machine = results["settings"], results["machine"]
    return [
        "## Settings and machine",
        "",
        "```",
        json.dumps({"settings": settings, "machine": machine}, indent=2),
        "```",
        "",
        f"Reproduce with `{command}`.",
        "",
    ]


def run_reproduction(out: str, quick: bool = False, seed: int = 0, show: bool = True) -> dict:
    """Run the 2-D and 3-D studies and write ``report.md``, figures and ``results.json`` into ``out``.

    Returns the results as a dict (what ``results.json`` holds).
    """
    start = time.perf_counter()
    sizes = QUICK if quick else FULL
    os.makedirs(out, exist_ok=True)
    obj = bunny_object()
    if show:
        print("2-D study ...", file=sys.stderr)
    planar = planar_study(step_deg=sizes["step_deg"])
    table = time_table(obj, sizes["table_grasps"], seed, show)
    spatial = agreement_and_correlation(obj, sizes["agreement_grasps"], sizes["hull_grasps"], seed, show,
                                        zero_checks=sizes["zero_checks"])
    figures = _figures(out, planar, spatial, show)
    spatial.pop("_batch")
    command = "ellipgrasp reproduce --out " + out + (" --quick" if quick else "") + (f" --seed {seed}" if seed else "")
    results = {
        "generated": datetime.now(UTC).strftime("%Y-%m-%d %H:%M UTC"),
        "settings": {
            "quick": quick,
            "seed": seed,
            **sizes,
            "friction": SPATIAL_FRICTION,
            "max_force": SPATIAL_MAX_FORCE,
            "sides": SPATIAL_SIDES,
            "ellipsoid_cone": "paper",
            "confocal": "exact",
            "torque_scale": obj.torque_scale,
        },
        "machine": machine_info(),
        "bunny": {"name": obj.name, "faces": int(len(obj.mesh.faces)), "watertight": obj.watertight,
                  "torque_scale": obj.torque_scale, "center": obj.center.tolist()},
        "planar": planar,
        "switching_angle_deg": planar["switching_angle_deg"],
        "table1": table,
        "spatial": spatial,
        "figures": figures,
    }
    results["elapsed_s"] = time.perf_counter() - start
    with open(os.path.join(out, "results.json"), "w", encoding="utf-8") as handle:
        json.dump(results, handle, indent=1)
    with open(os.path.join(out, "report.md"), "w", encoding="utf-8") as handle:
        handle.write(_markdown(results, figures, command))
    return results
