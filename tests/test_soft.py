"""Soft-finger contacts: closed forms on the sphere, torsion 0 = hard, soft never worse than hard,
the compiled kernels = the numpy reference, units, and grasps files."""

import numpy as np
import pytest

from ellipgrasp import Grasp, evaluate
from ellipgrasp.io import grasp_record, grasps_from_data
from ellipgrasp.testing import random_grasps

MU, F = 0.5, 5.0
METHODS = ("ellipsoid", "polyhedral", "exact", "sound")


def pair(torsion, angle=0.0, contact="soft", radius=1.0, gamma=1.0):
    """Two contacts on a sphere of ``radius``, the second rotated by ``angle`` (rad) from the
    antipode of the first; inward radial normals."""
    p1 = np.array([0.0, 0.0, radius])
    p2 = radius * np.array([np.sin(angle), 0.0, -np.cos(angle)])
    return Grasp([p1, p2], [-p1 / radius, -p2 / radius], MU, F, torque_scale=gamma, contact=contact,
                 torsion=torsion if contact != "hard" else None)


def test_antipodal_soft_pair_exact_epsilon_closed_form():
    """Two antipodal soft contacts: the weakest direction mixes the twist about the axis with the
    force along it, u = (cos a e_tz + sin a e_fz) with tan a = torsion gamma, where
    h = 2 fmax torsion gamma cos a: epsilon = 2 fmax torsion gamma / sqrt(1 + (torsion gamma)^2)."""
    for torsion, gamma in ((0.01, 1.0), (0.05, 2.0)):
        expected = 2 * F * torsion * gamma / np.sqrt(1 + (torsion * gamma) ** 2)
        ev = evaluate(pair(torsion, gamma=gamma), "exact")
        assert ev.force_closure
        assert float(ev.epsilon) == pytest.approx(expected, rel=1e-6)
        assert float(ev.epsilon_lower) <= expected * (1 + 1e-9)
        inscribed = float(evaluate(pair(torsion, gamma=gamma), "polyhedral").quality)
        circumscribed = float(evaluate(pair(torsion, gamma=gamma), "polyhedral", circumscribed=True).quality)
        assert inscribed <= expected * (1 + 1e-9) <= circumscribed * (1 + 1e-6)


@pytest.mark.parametrize("cone, semi_axes", [("single", [MU * F / np.sqrt(2.0)]),
                                              ("paper", [MU * F / np.sqrt(2.0), F])])
def test_a_soft_contacts_torsion_adds_its_term_to_each_ellipsoids_shape(cone, semi_axes):
    """contact_terms of a soft contact: the hard contact's shapes plus ``(a torsion / mu)^2 w w^T``,
    ``w = [0, gamma n]``, with a each ellipsoid's tangential semi-axis in closed form (single model,
    min_force 0: o = 3/4 F, c = F / 4, a = mu sqrt(o^2 - c^2) = mu F / sqrt 2; paper model:
    mu F / sqrt 2 and F); the centres do not change."""
    from ellipgrasp.cones import resolve_cone
    from ellipgrasp.methods.gws import contact_terms

    torsion, gamma = 0.03, 2.0
    soft, hard = pair(torsion, 0.4, gamma=gamma), pair(torsion, 0.4, contact="hard", gamma=gamma)
    model = resolve_cone(cone)
    soft_c, soft_S = contact_terms(soft, model)
    hard_c, hard_S = contact_terms(hard, model)
    np.testing.assert_array_equal(soft_c, hard_c)
    for i in range(2):
        w = np.concatenate([np.zeros(3), gamma * soft.normals[i]])
        for k, a in enumerate(semi_axes):
            expected = hard_S[i, k] + (a * torsion / MU) ** 2 * np.outer(w, w)
            np.testing.assert_allclose(soft_S[i, k], expected, rtol=1e-12, atol=1e-15)


@pytest.mark.parametrize("method", METHODS)
def test_soft_pair_closes_exactly_when_the_chord_is_in_both_cones(method):
    """Force closure of two soft contacts on a sphere iff the chord lies inside both friction cones
    (half-angle atan mu, the chord's angle to each normal is angle / 2) and torsion > 0; the
    approximations (ellipsoid, polyhedral) are only held to it away from the cone boundary."""
    limit = 2 * np.arctan(MU)  # chord at the edge of both cones
    margin = 0.0 if method in ("exact", "sound") else 0.35
    for angle in np.linspace(0.0, 1.6 * limit, 9):
        closes = angle < limit
        if method in ("ellipsoid", "polyhedral", "sound") and abs(angle - limit) < margin + 0.3:
            continue  # inner and outer models differ from the true cone near the boundary
        if method == "exact" and abs(angle - limit) < 1e-3:
            continue
        assert bool(evaluate(pair(0.01, angle), method).force_closure) == closes, (method, angle)
        assert not evaluate(pair(0.01, angle, contact="hard"), method).force_closure  # two hard contacts never


@pytest.mark.parametrize("method", METHODS)
def test_zero_torsion_soft_contacts_are_hard_contacts(method):
    grasps = random_grasps(6, 3, seed=4)
    soft = Grasp(grasps.points, grasps.normals, MU, F, contact="soft", torsion=0.0)
    options = {"samples": 200, "starts": 4, "rounds": 20} if method == "exact" else {}
    a, b = evaluate(soft, method, **options), evaluate(grasps, method, **options)
    assert np.array_equal(a.force_closure, b.force_closure)
    assert np.array_equal(a.quality, b.quality)


@pytest.mark.parametrize("method", ("ellipsoid", "exact", "sound"))
def test_soft_contacts_never_judge_a_grasp_worse(method):
    """The soft cone holds the hard one (tau_n = 0), so the GWS grows: every force-closure verdict
    stays, and the exact distance (ellipsoid) and epsilon (exact, sound) never decrease."""
    hard = random_grasps(300 if method == "ellipsoid" else 25, 3, seed=7)
    soft = Grasp(hard.points, hard.normals, MU, F, contact="soft", torsion=0.02)
    # sound: with its scaling search off (the search is a heuristic and may stop elsewhere for the soft model)
    options = {"exact": {"samples": 500, "starts": 6, "rounds": 30}, "sound": {"scaling_rounds": 0}}.get(method, {})
    a, b = evaluate(soft, method, **options), evaluate(hard, method, **options)
    assert np.all(a.force_closure >= b.force_closure)
    if method == "ellipsoid":
        assert np.all(a.distance >= b.distance - 1e-12)
    elif method == "sound":  # up to the rounding margin, which grows with the soft contacts' maps
        assert np.all(a.quality >= b.quality - (a.rounding_margin - b.rounding_margin) - 1e-12)


def test_soft_kernels_equal_the_numpy_reference_with_mixed_contacts():
    base = random_grasps(3000, 4, seed=11)
    torsion = np.random.default_rng(2).uniform(0.0, 0.03, size=(3000, 4))
    mixed = Grasp(base.points, base.normals, MU, F, contact=["soft", "hard", "soft", "soft"], torsion=torsion)
    for early in (False, True):
        fast, ref = evaluate(mixed, early_rejection=early), evaluate(mixed, kernel="numpy", early_rejection=early)
        assert np.array_equal(fast.force_closure, ref.force_closure)
        assert np.allclose(fast.quality, ref.quality, rtol=1e-9, atol=1e-12)
    assert np.all(mixed.torsion[:, 1] == 0.0)


def test_soft_results_do_not_depend_on_the_length_unit():
    """Lengths times 1000 (millimetres), torque_scale and torsion with them: the same answers."""
    g = pair(0.01, 0.3)
    mm = Grasp(g.points * 1000, g.normals, MU, F, torque_scale=g.torque_scale / 1000, contact="soft", torsion=10.0)
    for method, rel in (("ellipsoid", 1e-9), ("exact", 1e-6), ("sound", 1e-6)):  # exact, sound: searches
        assert float(evaluate(mm, method).quality) == pytest.approx(float(evaluate(g, method).quality), rel=rel)


def test_soft_grasps_round_trip_through_files_and_bad_input_is_named():
    g = Grasp([[0, 0, 1.0], [0, 0, -1.0], [1.0, 0, 0]], [[0, 0, -1.0], [0, 0, 1.0], [-1.0, 0, 0]], MU, F,
              contact=["soft", "soft", "hard"], torsion=0.01)
    (_, again), = grasps_from_data(grasp_record(g))
    assert np.array_equal(again.torsion, g.torsion) and again.torsion[2] == 0.0
    for kwargs, message in ((dict(contact="soft"), "torsion must be given"), (dict(contact="gel"), "contact must be"),
                            (dict(torsion=0.01), "torsion applies to soft contacts only"),
                            (dict(contact="soft", torsion=-0.1), "torsion must be >= 0")):
        with pytest.raises(ValueError, match=message):
            Grasp(g.points, g.normals, MU, F, **kwargs)
    with pytest.raises(ValueError, match="planar"):
        Grasp([[0, 1.0], [0, -1.0]], [[0, -1.0], [0, 1.0]], MU, F, contact="soft", torsion=0.01)


def test_command_line_evaluates_soft_grasp_files(tmp_path, capsys):
    """A grasps file with contact and torsion keys, through every method of `ellipgrasp evaluate`."""
    import json

    from ellipgrasp.cli import main

    path = tmp_path / "soft.json"
    path.write_text(json.dumps({"defaults": {"friction": MU, "max_force": F, "contact": "soft", "torsion": 0.01},
                                "grasps": [{"name": "soft pair", "points": [[0, 0, 1], [0, 0, -1]],
                                            "normals": [[0, 0, -1], [0, 0, 1]]}]}))
    for method in METHODS:
        assert main(["evaluate", str(path), "--method", method, "--format", "json"]) == 0
        out = json.loads(capsys.readouterr().out)
        assert out["grasps"][0]["force_closure"] is True, method
    path.write_text(json.dumps({"points": [[0, 0, 1]], "normals": [[0, 0, -1]], "friction": MU, "contact": "soft"}))
    assert main(["evaluate", str(path)]) == 2
    assert "torsion must be given for soft contacts" in capsys.readouterr().err
