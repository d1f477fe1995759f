"""Laws every method in METHODS obeys, checked by Hypothesis on valid grasps of every kind (one
contact, collinear, coincident, coplanar and antipodal contacts, min_force > 0, forces from 1e-100
to 1e100, lengths from 1e-30 to 1e30) and on broken arguments. `make fuzz` runs the same laws with
many more examples (HYPOTHESIS_PROFILE=fuzz) and prints the outcome counts."""

from __future__ import annotations

import os

import numpy as np
import pytest
from conftest import OUTCOMES
from hypothesis import given, settings
from hypothesis import strategies as st
from strategies import grasp_specs

from ellipgrasp import METHODS, Grasp, evaluate
from ellipgrasp.grasp import default_tangents

#: Options that keep every method fast enough for thousands of examples.
FAST = {"ellipsoid": {}, "polyhedral": {"sides": 4}, "exact": {"samples": 300, "starts": 4, "rounds": 20},
        "sound": {}}
#: Contacts per grasp each method is fuzzed with (the polyhedral hull grows as 5^m).
MAX_CONTACTS = {"ellipsoid": 5, "polyhedral": 3, "exact": 4, "sound": 4}
#: Relative tolerance (of the grasp's wrench scale) within which two runs' qualities must agree, and
#: below which a quality counts as "at the boundary" (its verdict may flip by rounding or search).
TOLERANCE = {"ellipsoid": 1e-6, "polyhedral": 1e-6, "exact": 3e-2, "sound": 1e-3}
#: Laws that reorder or move the contacts change the path of the searches inside exact (random
#: directions in a fixed frame) and sound (per-contact scalings tried in contact order): their
#: qualities are bounds found by a search and agree to this looser tolerance.
SEARCH_TOLERANCE = {"ellipsoid": 1e-6, "polyhedral": 1e-6, "exact": 3e-2, "sound": 5e-2}


def options_for(method, grasp):
    """The fast options, less sides for planar grasps (their cone has exactly two edges)."""
    options = dict(FAST[method])
    if method == "polyhedral" and grasp.dim == 2:
        options.pop("sides")
    return options


def run(method, grasp, law):
    """Evaluate, check the result contract and count the outcome."""
    ev = evaluate(grasp, method, **options_for(method, grasp))
    fc, q = np.asarray(ev.force_closure), np.asarray(ev.quality)
    assert fc.shape == grasp.batch_shape and fc.dtype == bool
    assert q.shape == grasp.batch_shape and np.all(np.isfinite(q)), q
    assert np.all(q[fc] > 0.0), "force closure with a quality <= 0"
    if method != "exact":  # exact: the verdict is the SOCP's, the quality a search's upper bound
        assert np.all(q[~fc] <= 0.0), "not force closure with a quality > 0"
    OUTCOMES[law, method, "grasps: force closure"] += int(fc.sum())
    OUTCOMES[law, method, "grasps: not force closure"] += fc.size - int(fc.sum())
    return fc, q


def counted(law, method):
    """Count one example of a law (the outcome counts of `make fuzz`)."""
    OUTCOMES[law, method, "examples, law holds"] += 1


def wrench_scale(grasp):
    """(...) largest max_force times (1 + the largest torque arm): the size of the GWS."""
    arm = np.max(np.linalg.norm(grasp.relative_points, axis=-1), axis=-1) * grasp.torque_scale
    return np.max(grasp.max_force, axis=-1) * (1.0 + arm)


def assert_same(method, grasp, first, second, factor=1.0, tolerance=TOLERANCE):
    """Verdicts equal wherever the quality is clear of the boundary; qualities equal to tolerance."""
    (fc1, q1), (fc2, q2) = first, second
    tol = tolerance[method] * wrench_scale(grasp) * factor
    clear = np.abs(q1) > tol
    assert np.array_equal(fc1[clear], fc2[clear])
    assert np.all(np.abs(q1 - q2) <= tol + 1e-12 * np.abs(q1)), (q1, q2)


#: Examples per law and method: (quick profile in `make test`, fuzz profile in `make fuzz`).
EXAMPLES = {"ellipsoid": (25, 12_000), "polyhedral": (10, 1_000), "exact": (10, 500), "sound": (8, 150),
            "bad input": (60, 25_000), "cross-method": (8, 200)}


def examples(kind):
    """Hypothesis settings with the example count of this law for the active profile (the fuzz
    counts times FUZZ_SCALE, 1 by default)."""
    quick, fuzz = EXAMPLES[kind]
    fuzz = max(1, int(fuzz * float(os.environ.get("FUZZ_SCALE", "1"))))
    return settings(max_examples=fuzz if settings().max_examples > 100 else quick)


methods = pytest.mark.parametrize("method", list(METHODS))


def specs(method, **kwargs):
    kwargs.setdefault("max_contacts", MAX_CONTACTS[method])
    return grasp_specs(**kwargs)


@methods
def test_valid_input_gives_finite_results_of_the_batch_shape(method):
    """Every valid grasp gets a verdict and a finite quality of the batch shape, FC iff quality > 0."""

    @examples(method)
    @given(specs(method))
    def law(spec):
        run(method, spec.grasp(), "finite")
        counted("finite", method)

    law()


@methods
def test_batch_equals_loop(method):
    """A batch gives the same answers as its grasps one at a time."""

    @examples(method)
    @given(specs(method, max_batch=3))
    def law(spec):
        grasp = spec.grasp()
        if not grasp.batch_shape:
            return
        fc, q = run(method, grasp, "batch = loop")
        singles = [run(method, grasp[i], "batch = loop") for i in range(grasp.batch_shape[0])]
        assert_same(method, grasp, (fc, q), (np.array([s[0] for s in singles]), np.array([s[1] for s in singles])),
                    factor=1e-3 if method != "exact" else 1.0)
        counted("batch = loop", method)

    law()


@methods
def test_contact_order_does_not_matter(method):
    """Permuting the contacts leaves verdicts and qualities unchanged."""

    @examples(method)
    @given(specs(method), st.randoms(use_true_random=False))
    def law(spec, random):
        order = list(range(spec.points.shape[-2]))
        random.shuffle(order)
        grasp = spec.grasp()
        permuted = spec.grasp(points=spec.points[..., order, :], normals=spec.normals[..., order, :],
                              friction=spec.friction[..., order], max_force=spec.max_force[..., order],
                              min_force=spec.min_force[..., order],
                              **({"tangents": grasp.tangents[..., order, :]} if grasp.dim == 3 else {}),
                              **({} if spec.torsion is None else {"torsion": spec.torsion[..., order]}))
        assert_same(method, grasp, run(method, grasp, "contact order"), run(method, permuted, "contact order"),
                    tolerance=SEARCH_TOLERANCE)
        counted("contact order", method)

    law()


@methods
def test_rigid_motion_changes_nothing(method):
    """Rotating and translating the grasp with its reference point leaves the answers unchanged."""

    @examples(method)
    @given(specs(method, spatial_only=True), st.integers(0, 2**32 - 1))
    def law(spec, seed):
        rng = np.random.default_rng(seed)
        q, r = np.linalg.qr(rng.normal(size=(3, 3)))
        R = q * np.sign(np.diag(r))
        shift = rng.normal(size=3) * np.max(np.abs(spec.points) + 1e-300)
        tangents = default_tangents(spec.normals)
        grasp = spec.grasp(tangents=tangents)
        moved = spec.grasp(points=spec.points @ R.T + shift, normals=spec.normals @ R.T, tangents=tangents @ R.T,
                           center=shift)
        assert_same(method, grasp, run(method, grasp, "rigid motion"), run(method, moved, "rigid motion"),
                    factor=10.0, tolerance=SEARCH_TOLERANCE)
        counted("rigid motion", method)

    law()


@methods
def test_force_and_length_units_do_not_matter(method):
    """Forces times s scale qualities by s (exactly for powers of two); lengths times s with the
    torque scale over s change nothing."""

    @examples(method)
    @given(specs(method, force_exponent=(-40, 40), length_exponent=(-10, 10)), st.integers(-300, 300),
           st.integers(-90, 90))
    def law(spec, two_power, ten_power):
        grasp = spec.grasp()
        fc, q = run(method, grasp, "units")
        s = 2.0**two_power
        fc2, q2 = run(method, spec.grasp(max_force=spec.max_force * s, min_force=spec.min_force * s), "units")
        assert np.array_equal(fc, fc2) and np.array_equal(q * s, q2)
        fc3, q3 = run(method, spec.grasp(points=spec.points * s, torque_scale=spec.torque_scale / s,
                                         **({} if spec.torsion is None else {"torsion": spec.torsion * s})), "units")
        assert np.array_equal(fc, fc3) and np.array_equal(q, q3)
        t = 10.0**ten_power
        fc4, q4 = run(method, spec.grasp(max_force=spec.max_force * t, min_force=spec.min_force * t), "units")
        assert_same(method, grasp, (fc, q), (fc4, q4 / t), tolerance=SEARCH_TOLERANCE)
        counted("units", method)

    law()


@methods
def test_rank_deficient_grasps_are_never_force_closure(method):
    """Two hard contacts or collinear contacts span no full GWS: never force closure."""

    @examples(method)
    @given(specs(method, spatial_only=True, layouts=("antipodal", "collinear", "coincident"), max_contacts=4,
                 soft=False))
    def law(spec):
        fc, q = run(method, spec.grasp(), "rank deficient")
        assert not np.any(fc), q
        counted("rank deficient", method)

    law()


def test_sound_implies_exact_and_bounds_its_epsilon():
    """Sound force closure implies exact force closure, and sound's quality is at most epsilon."""

    @examples("cross-method")
    @given(grasp_specs(max_contacts=4, spatial_only=True, max_batch=2))
    def law(spec):
        grasp = spec.grasp()
        fc_sound, q_sound = run("sound", grasp, "sound => exact")
        fc_exact, q_exact = run("exact", grasp, "sound => exact")
        assert np.all(fc_exact[fc_sound])
        assert np.all(q_sound <= q_exact + 1e-9 * wrench_scale(grasp))
        counted("sound => exact", "sound+exact")

    law()


def test_more_pyramid_sides_approach_epsilon_from_below():
    """Doubling the inscribed pyramid's sides never lowers its epsilon (a signed distance, monotone
    under inclusion), which stays below exact's (clipped at 0 outside, so compared from 0 up)."""

    @examples("cross-method")
    @given(grasp_specs(max_contacts=3, spatial_only=True, max_batch=1, min_contacts=2))
    def law(spec):
        grasp = spec.grasp()
        previous = None
        for sides in (3, 6, 12):
            q = np.asarray(evaluate(grasp, "polyhedral", sides=sides).quality)
            if previous is not None:
                assert np.all(q >= previous - 1e-9 * wrench_scale(grasp))
            previous = q
        exact = np.maximum(np.asarray(evaluate(grasp, "exact", **FAST["exact"]).quality), 0.0)
        assert np.all(np.maximum(previous, 0.0) <= exact + 1e-6 * wrench_scale(grasp))
        counted("pyramid sides", "polyhedral")

    law()


GRASP_ARGUMENTS = ("points", "normals", "friction", "max_force", "min_force", "torque_scale", "center", "tangents")
#: Corruptions of one element (NaN, inf, a rule broken) or of the whole argument (type, shape).
CORRUPTIONS = ("nan", "inf", "rule", "bool", "complex", "string", "datetime", "masked", "shape", "huge int",
               "None", "ragged", "object")
#: The broken rule per argument and the words its message holds.
RULES = {"points": (np.inf, "finite"), "normals": (0.0, "non-zero"), "friction": (-0.5, "> 0"),
         "max_force": (0.0, "max_force must be > min_force"), "min_force": (-1.0, ">= 0"),
         "torque_scale": (0.0, "> 0"), "center": (np.nan, "finite"), "tangents": (np.nan, "finite")}


def corrupted(value, corruption, rng, argument):
    """``value`` (a valid array) broken in one way."""
    value = np.array(value, dtype=np.float64)
    flat = value.reshape(-1).copy()
    spot = rng.integers(flat.size) if flat.size else 0
    if corruption in ("nan", "inf", "rule"):
        if argument == "normals" and corruption == "rule":
            rows = value.reshape(-1, value.shape[-1]).copy()
            rows[rng.integers(len(rows))] = 0.0
            return rows.reshape(value.shape)
        flat[spot] = {"nan": np.nan, "inf": -np.inf, "rule": RULES[argument][0]}[corruption]
        return flat.reshape(value.shape)
    if corruption == "bool":
        return value.astype(bool) if rng.random() < 0.5 else [True] + flat.tolist()[1:]
    if corruption == "complex":
        return value + 1j
    if corruption == "string":
        return value.astype(str)
    if corruption == "datetime":
        return np.full(value.shape, np.datetime64("2026-12-16"))
    if corruption == "masked":
        return np.ma.masked_array(value, mask=np.zeros(value.shape, dtype=bool))
    if corruption == "shape":
        return np.zeros(value.shape[:-1] + (value.shape[-1] + 2,) if value.ndim else (2, 2, 7))
    if corruption == "huge int":
        items = flat.tolist()
        items[spot] = 10**400
        return items
    if corruption == "None":
        return None
    if corruption == "ragged":
        return [[1.0, 2.0], [1.0]]
    return [object()]


@examples("bad input")
@given(grasp_specs(max_contacts=4, spatial_only=True, max_batch=2, force_exponent=(-5, 5), length_exponent=(-5, 5)),
       st.sampled_from(GRASP_ARGUMENTS), st.sampled_from(CORRUPTIONS), st.integers(0, 2**32 - 1))
def test_bad_grasp_arguments_raise_value_errors_that_name_them(spec, argument, corruption, seed):
    """Every broken Grasp argument is a ValueError whose message starts with the argument's name."""
    grasp = spec.grasp()
    valid = {"points": spec.points, "normals": spec.normals, "friction": spec.friction, "max_force": spec.max_force,
             "min_force": spec.min_force, "torque_scale": spec.torque_scale, "center": np.zeros(3),
             "tangents": grasp.tangents}
    if corruption == "None" and argument in ("center", "tangents"):
        return  # None is their default
    args = dict(valid)
    args[argument] = corrupted(valid[argument], corruption, np.random.default_rng(seed), argument)
    with pytest.raises(ValueError) as info:
        Grasp(**args)
    message = str(info.value)
    named = message.split(" must ")[0].split(": ")[-1]
    assert argument in named or (argument == "max_force" and "min_force" in named), message
    OUTCOMES["bad grasp argument", "Grasp", f"ValueError naming it ({corruption})"] += 1


#: (method, option, bad value): each must be a ValueError naming the option.
BAD_OPTIONS = [
    ("ellipsoid", "early_rejection", "no"), ("ellipsoid", "early_rejection", 1), ("ellipsoid", "scaling", "yes"),
    ("ellipsoid", "refine", None), ("ellipsoid", "cone", "cubic"), ("ellipsoid", "cone", [(1.0, True, 1.0)]),
    ("ellipsoid", "cone", [(1.0, 1.0, 1.0)] * 17), ("ellipsoid", "space", 3), ("ellipsoid", "confocal", ["exact"]),
    ("ellipsoid", "kernel", "gpu"), ("ellipsoid", "weights", "best"), ("ellipsoid", "colour", "red"),
    ("polyhedral", "sides", 2), ("polyhedral", "sides", 10**9), ("polyhedral", "sides", 6.0),
    ("polyhedral", "sides", True), ("polyhedral", "norm", "l2"), ("polyhedral", "test", "qp"),
    ("polyhedral", "circumscribed", "no"), ("exact", "samples", 10**8), ("exact", "samples", 0),
    ("exact", "starts", -1), ("exact", "rounds", -1), ("exact", "seed", "x"), ("exact", "seed", -3),
    ("exact", "seed", 1.5), ("exact", "polish", "no"), ("exact", "sides", 8), ("exact", "bound", "box"),
    ("sound", "inner", "outer"), ("sound", "scaling_rounds", -1), ("sound", "scaling_rounds", 2.5),
    ("sound", "space", None),
]


@pytest.mark.parametrize("method, option, value", BAD_OPTIONS)
def test_bad_options_raise_value_errors_that_name_them(method, option, value):
    """Every malformed option is a ValueError that names the option (unknown options too)."""
    grasp = Grasp([[0.05, 0, 0], [-0.05, 0, 0], [0, 0.05, 0]], [[-1.0, 0, 0], [1, 0, 0], [0, -1, 0]], 0.5)
    with pytest.raises(ValueError, match=rf"\b{option}\b"):
        evaluate(grasp, method, **{option: value})
    OUTCOMES["bad option", method, "ValueError naming it"] += 1


def test_too_many_combinations_is_a_clear_error_not_gigabytes():
    """20 contacts with the paper model (2^20 combinations) is refused before any allocation."""
    rng = np.random.default_rng(0)
    p = rng.normal(size=(20, 3))
    grasp = Grasp(p, -p / np.linalg.norm(p, axis=-1, keepdims=True), 0.5)
    with pytest.raises(ValueError, match=r"^cone: 20 contacts with 2 ellipsoids each give 2\^20 combinations"):
        evaluate(grasp)
    assert np.isfinite(evaluate(grasp, cone="single").quality)


def test_forces_beyond_the_supported_range_are_a_clear_error():
    """max_force above 1e300 or contacts 1e250 apart in force are ValueErrors, not overflows."""
    n = np.array([[1, 1, 1], [1, -1, -1], [-1, 1, -1], [-1, -1, 1]]) / np.sqrt(3)
    for max_force, min_force, words in ((1e305, 0.0, r"max_force must lie within \[1e-300, 1e\+300\]"),
                                        ([1.0, 1.0, 1.0, 1e-260], 0.0, r"max_force must lie within a factor 1e\+250"),
                                        (1.0, [0.0, 1e-260, 0.0, 0.0], r"min_force must lie within a factor 1e\+250")):
        for lead in ((), (1,)):  # one grasp (its own scalar path) and a batch of one
            grasp = Grasp(np.broadcast_to(-0.05 * n, lead + (4, 3)), n, 0.5, max_force, min_force)
            with pytest.raises(ValueError, match=words):
                evaluate(grasp, "ellipsoid")


def test_one_grasp_gets_the_unit_scales_of_its_batch():
    """The one-grasp path of the unit normalisation (Python floats) gives the batch path's force and
    length scales and the same normalised grasp."""
    from ellipgrasp.testing import random_grasps
    from ellipgrasp.units import to_unit_free

    rng = np.random.default_rng(2)
    g = random_grasps(30, 4, seed=3)
    max_force = 10.0 ** rng.uniform(-5, 5, (30, 4))
    spatial = Grasp(g.points * 10.0 ** rng.uniform(-3, 3, (30, 1, 1)), g.normals, 0.5, max_force,
                    min_force=max_force * rng.uniform(0, 0.5, (30, 4)), center=rng.normal(size=(30, 3)),
                    contact=["soft", "hard", "soft", "hard"], torsion=rng.uniform(1e-3, 1e-1, (30, 4)))
    angle = rng.uniform(0, 2 * np.pi, (30, 4))
    circle = np.stack([np.cos(angle), np.sin(angle)], axis=-1)
    planar = Grasp(3.0 * circle, -circle, 0.4, max_force, torque_scale=7.0)
    for g in (spatial, planar):
        batch, F = to_unit_free(g)
        for i in range(30):
            one, f = to_unit_free(g[i])
            assert float(f) == float(F[i])
            for name in g.__dataclass_fields__:
                np.testing.assert_array_equal(getattr(one, name), getattr(batch, name)[i], err_msg=name)
    far = Grasp(spatial.points[0], spatial.normals[0], 0.5, torque_scale=1e104)
    for grasp in (far, far.reshape(1)):  # the torque-arm range, one grasp and a batch of one
        with pytest.raises(ValueError, match="^torque_scale times the largest contact distance"):
            to_unit_free(grasp)


#: Values each option is drawn from, valid and invalid mixed (None: leave the option out).
OPTION_VALUES = {
    "ellipsoid": {"cone": ["paper", "single", "tight", [(1.0, 0.4, 0.5), (0.5, 1.0, 0.5)], "cubic", [(1.0, -1.0, 1.0)]],
                  "space": ["wrench", "force", "torque"], "confocal": ["exact", "paper", 2],
                  "early_rejection": [True, False, "no"], "kernel": ["auto", "numba", "numpy", "gpu"],
                  "weights": ["uniform", "optimal", "best"], "scaling": [True, False, 1],
                  "refine": [True, False, "yes"]},
    "polyhedral": {"sides": [3, 4, 2, 6.5, 10**9], "norm": ["linf", "l1", "l2"], "space": ["wrench", "force"],
                   "test": ["hull", "lp", "qp"], "circumscribed": [True, False, "no"]},
    "exact": {"norm": ["linf", "l1", "l3"], "space": ["wrench", "force"], "samples": [50, 0, 10**8],
              "starts": [2, -1], "rounds": [5, -1], "polish": [0, 1, -2], "bound": ["axes", "pyramid", "box"],
              "sides": [3, 4, 2], "seed": [0, 7, "x", -1]},
    "sound": {"space": ["wrench", "force", "both"], "inner": ["all", "threshold", "sqrt", "certificate", "outer"],
              "scaling_rounds": [0, 2, -1, 2.5]},
}


@methods
def test_any_option_combination_gives_an_answer_or_names_an_option(method):
    """Random combinations of valid and invalid options: finite results, or a ValueError that names
    one of the options given (options that cannot go together are errors, never ignored)."""
    names = sorted(OPTION_VALUES[method])
    choice = st.fixed_dictionaries({name: st.sampled_from([None] + OPTION_VALUES[method][name]) for name in names})

    @examples(method)
    @given(specs(method, max_contacts=min(3, MAX_CONTACTS[method]), max_batch=2, min_contacts=2), choice)
    def law(spec, drawn):
        options = {name: value for name, value in drawn.items() if value is not None}
        if method == "exact":
            options.setdefault("samples", 50)
            options.setdefault("starts", 2)
            options.setdefault("rounds", 5)
        grasp = spec.grasp()
        try:
            ev = evaluate(grasp, method, **options)
        except ValueError as error:
            message = str(error)
            assert any(name in message for name in options) or "cone" in message, message
            OUTCOMES["option combinations", method, "ValueError naming an option"] += 1
            return
        q = np.asarray(ev.quality)
        assert q.shape == grasp.batch_shape and np.all(np.isfinite(q))
        assert np.array_equal(np.asarray(ev.force_closure), q > 0.0) or method == "exact"
        OUTCOMES["option combinations", method, "finite answer"] += 1

    law()


def test_kernels_equal_the_numpy_reference_on_every_kind_of_grasp():
    """The compiled kernels and the numpy reference give the same verdicts, the same flat
    combinations (infinite e) and the same values on every layout, degenerate ones included."""

    @examples("ellipsoid")
    @given(grasp_specs(max_contacts=5, spatial_only=True, max_batch=3), st.booleans())
    def law(spec, early):
        grasp = spec.grasp()
        compiled = evaluate(grasp, kernel="numba", early_rejection=early)
        reference = evaluate(grasp, kernel="numpy", early_rejection=early)
        assert np.array_equal(compiled.force_closure, reference.force_closure)
        scale = wrench_scale(grasp)
        assert np.all(np.abs(compiled.quality - reference.quality) <= 1e-9 * scale + 1e-9 * np.abs(reference.quality))
        if not early:
            assert np.array_equal(np.isfinite(compiled.combination_e), np.isfinite(reference.combination_e))
            finite = np.isfinite(reference.combination_e)
            assert np.allclose(compiled.combination_e[finite], reference.combination_e[finite], rtol=1e-8, atol=1e-12)
        counted("kernels = reference", "ellipsoid")

    law()


def test_unit_scales_are_the_nearest_powers_of_two():
    """F is the power of two nearest each grasp's largest max_force and L the one nearest its largest
    |coordinate| of points - center (nearest on a log scale: 2^k for values in [2^k / sqrt 2,
    2^k sqrt 2)); batch_wide: one F for the batch, from its largest max_force."""
    from ellipgrasp.units import unit_scales

    g = Grasp([[[0.0, 0.0, 5.0], [1.0, 0.0, 0.0]], [[0.0, 0.7, 0.0], [0.0, -0.1, 0.0]]],
              [[[0.0, 0.0, -1.0], [-1.0, 0.0, 0.0]]] * 2, 0.5, [[3.0, 1.0], [0.05, 0.01]],
              center=[[0.0, 0.0, 0.1], [0.0, 0.0, 0.0]])
    F, L = unit_scales(g)
    # 3 -> 4 (3 >= 4 / sqrt 2 = 2.83); 0.05 -> 1/16 (0.05 >= 0.0625 / sqrt 2 = 0.0442); |4.9| -> 4; 0.7 -> 0.5
    np.testing.assert_array_equal(F, [4.0, 1 / 16])
    np.testing.assert_array_equal(L, [4.0, 0.5])
    F_wide, _ = unit_scales(g, batch_wide=True)
    np.testing.assert_array_equal(F_wide, [4.0, 4.0])
