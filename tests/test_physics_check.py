"""The load-and-hold test on hand-computed cases: an object far from its fingers drifting or pushed
(its displacement summed step by step from semi-implicit Euler: the ramp's shares and the step
counts), thresholds at zero, a diverging run, the settled states, the ideal forces' fallback and
bounds, the pose measures at a half turn and about a general axis, and the search's bracket and
bisection (simulated_resistance, simulate_directions) against a stand-in hold test whose limit is
known."""

from types import SimpleNamespace

import numpy as np
import pytest

pytest.importorskip("mujoco")

import ellipgrasp as eg  # noqa: E402
from ellipgrasp.mesh import resolve_object  # noqa: E402
from ellipgrasp.physics import build_scene, check  # noqa: E402
from ellipgrasp.physics._mujoco import mujoco  # noqa: E402
from ellipgrasp.physics.check import HoldSettings, contact_motion, contact_slip, hold_test  # noqa: E402

#: The box's mass (500 kg/m^3 x 0.06 x 0.04 x 0.1 m) and largest extent [m].
BOX_MASS, BOX_EXTENT = 0.12, 0.1


@pytest.fixture(scope="module")
def box():
    return resolve_object("box")


def _pair(obj, min_force=0.0):
    """Two hard fingers on the box's x faces."""
    return eg.Grasp([[-0.03, 0.0, 0.01], [0.03, 0.0, 0.01]], [[1.0, 0.0, 0.0], [-1.0, 0.0, 0.0]], 0.5, 5.0,
                    min_force, torque_scale=obj.torque_scale, center=obj.center)


@pytest.fixture(scope="module")
def scene(box):
    return build_scene(box, _pair(box))


def _far(scene, velocity=(0.0, 0.0, 0.0)):
    """A start with the object 1 m above its fingers (nothing touches it), moving at ``velocity``."""
    start = mujoco.MjData(scene.model)
    start.qpos[2] += 1.0
    start.qvel[:3] = velocity
    return start


def _pushed(force, mass, timestep, ramp, hold):
    """Displacement of a free mass under a force ramped in over ``ramp`` steps (share k / ramp at step
    k) and held for ``hold`` steps, by semi-implicit Euler (velocity first, then position)."""
    velocity = position = 0.0
    for share in [k / ramp for k in range(1, ramp + 1)] + [1.0] * hold:
        velocity += share * force / mass * timestep
        position += velocity * timestep
    return position


def test_a_free_object_drifts_and_is_pushed_by_the_ramped_disturbance(scene):
    """From the far start the contacts' slip is the object's tangential (y) displacement over the
    extent: a drift at 0.25 m/s for 60 + 400 steps of 0.5 ms (ramp 0.03 s, hold 0.2 s), the 0.12 N
    push along y summed step by step (60 ramp steps, 400 held; with ramp = hold = 0, one step each).
    A drift along the contacts' normals (x) slips nowhere yet moves them: the test fails."""
    drift = hold_test(scene, np.zeros(6), np.zeros(2), HoldSettings(), _far(scene, (0.0, 0.25, 0.0)))
    assert drift == (False, pytest.approx(0.25 * 460 * 5e-4 / BOX_EXTENT, rel=1e-9))
    push = np.array([0.0, 0.12, 0.0, 0.0, 0.0, 0.0])
    for settings, ramp, hold in ((HoldSettings(), 60, 400), (HoldSettings(ramp=0.0, hold=0.0), 1, 1)):
        _, slip = hold_test(scene, push, np.zeros(2), settings, _far(scene))
        assert slip == pytest.approx(_pushed(0.12, BOX_MASS, 5e-4, ramp, hold) / BOX_EXTENT, rel=1e-9)
    assert hold_test(scene, np.zeros(6), np.zeros(2), HoldSettings(), _far(scene, (0.125, 0.0, 0.0))) == (False, 0.0)


def test_thresholds_are_inclusive_and_a_diverging_run_fails(scene):
    """An object at rest that nothing touches stays exactly put: it holds at zero slip and motion
    thresholds ("at most"); a 1e12 N push makes MuJoCo reset a diverging state: it fails, slip inf.
    Without a start the test settles the scene itself (fingers touching, no force: it holds)."""
    assert hold_test(scene, np.zeros(6), np.zeros(2), HoldSettings(slip=0.0, motion=0.0), _far(scene)) == (True, 0.0)
    assert hold_test(scene, np.array([1e12, 0.0, 0.0, 0.0, 0.0, 0.0]), np.zeros(2)) == (False, float("inf"))
    assert hold_test(scene, np.zeros(6), np.zeros(2)) == (True, 0.0)


def test_unstable_reads_the_bad_acceleration_warning_and_the_positions(scene):
    """_unstable: a fresh state is not; one bad-acceleration warning is; a NaN position alone is."""
    data = mujoco.MjData(scene.model)
    assert not check._unstable(data)
    data.warning[mujoco.mjtWarning.mjWARN_BADQACC].number = 1
    assert check._unstable(data)
    data = mujoco.MjData(scene.model)
    data.qpos[0] = np.nan
    assert check._unstable(data)


def test_settled_states(box, scene):
    """The ideal fingers start where they are (time 0, no command); the preload fingers' targets are
    1 % of the extent (0.001 m) and they settle for 0.1 s (200 steps of 0.5 ms)."""
    ideal = check._settled(scene)
    assert ideal.time == 0.0 and np.all(ideal.ctrl == 0.0)
    preload = check._settled(build_scene(box, _pair(box), controller="preload"))
    assert preload.time == pytest.approx(0.1, rel=1e-9)
    np.testing.assert_allclose(preload.ctrl, 0.001, rtol=1e-12)


def test_ideal_forces_fall_back_to_the_internal_forces_and_keep_the_bounds(box):
    """Beyond what any forces within the bounds apply (1000 N across the pair) the fingers take the
    forces that hold no disturbance with the largest margin: max force, 5 N each; where even 1e-9 of
    the wrench is beyond them they take their min force (0.5 N). A program's answer outside the bounds
    (a stand-in solver) is clipped to them."""
    scene = build_scene(box, _pair(box, min_force=0.5))
    np.testing.assert_allclose(check._ideal_forces(scene, np.array([1e3, 0, 0, 0, 0, 0.0])), [5.0, 5.0], rtol=1e-5)
    np.testing.assert_array_equal(check._ideal_forces(scene, np.array([1e13, 0, 0, 0, 0, 0.0])), [0.5, 0.5])
    scene.solver = lambda wrench: (0.0, np.array([0.1, 7.0]))
    np.testing.assert_array_equal(check._ideal_forces(scene, np.zeros(6)), [0.5, 5.0])


def _one_contact(normal, soft=True):
    return SimpleNamespace(points=np.zeros((1, 3)), normals=np.array([normal], dtype=float), extent=1.0,
                           grasp=SimpleNamespace(soft=np.array([soft])))


def test_spin_about_a_general_axis_and_the_motion_of_a_half_turn():
    """A turn by 0.3 about (2, 3, 6) / 7 through a soft contact at the origin spins it by 0.3 times
    its normal's part along the axis (normals x, y, z: 0.3 x 2/7, 3/7, 6/7); a half turn about
    (1, 0, 1) / sqrt 2 (R = 2 u u^T - I, its trace rounded below -1) moves the contact nowhere but
    turns the object by pi: motion pi x the extent."""
    u = np.array([2.0, 3.0, 6.0]) / 7.0
    K = np.array([[0.0, -u[2], u[1]], [u[2], 0.0, -u[0]], [-u[1], u[0], 0.0]])
    R = np.eye(3) + np.sin(0.3) * K + (1 - np.cos(0.3)) * K @ K  # Rodrigues
    for normal, part in zip(np.eye(3), u):
        assert contact_slip(_one_contact(normal), np.zeros(3), np.eye(3), np.zeros(3), R) == pytest.approx(0.3 * part)
    axis = np.array([1.0, 0.0, 1.0]) / np.sqrt(2)
    half = 2 * np.outer(axis, axis) - np.eye(3)
    assert np.trace(half) < -1.0
    assert contact_motion(_one_contact([0.0, 0.0, 1.0]), np.zeros(3), np.eye(3), np.zeros(3), half) == np.pi


@pytest.mark.parametrize("normal, spin", [([0.0, 0.0, 1.0], np.pi), ([1.0, 0.0, 0.0], 0.0)])
def test_the_spin_of_a_half_turn_about_the_normal(normal, spin):
    """A half turn about z (R = diag(-1, -1, 1), whose antisymmetric part is zero) spins a soft contact
    of normal z by pi and one of normal x not at all (x is perpendicular to the axis)."""
    half = np.diag([-1.0, -1.0, 1.0])
    slip = contact_slip(_one_contact(normal), np.zeros(3), np.eye(3), np.zeros(3), half)
    assert slip == pytest.approx(spin, abs=1e-12)


START = object()  # a stand-in settled state


@pytest.fixture
def limited(monkeypatch):
    """A stand-in world: hold_test holds a load s x e_x exactly when s <= the limit set on the
    returned record, which lists the loads tested (and the starts they got); _settled returns START."""
    record = SimpleNamespace(limit=0.0, loads=[], starts=[], settled=[])

    def hold(scene, wrench, forces, settings, start):
        record.loads.append(float(wrench[0]))
        record.starts.append(start)
        return float(wrench[0]) <= record.limit, 0.0

    def settled(scene):
        record.settled.append(scene)
        return START

    monkeypatch.setattr(check, "hold_test", hold)
    monkeypatch.setattr(check, "_settled", settled)
    return record


#: Binary fractions so that the search's loads are exact: precision 2^-8, bracket 2^-8 x 2^3 either side.
BINARY = HoldSettings(precision=2.0 ** -8, refinements=3, upper=1.5)
PUSH = np.eye(6)[0]


@pytest.mark.parametrize("expected, limit, loads, found", [
    # inside the bracket 2 (1 -+ 2^-5): bisected 4 times down to 2^-8 x 2
    (2.0, 2.02, [1.9375, 2.0625, 2.0, 2.03125, 2.015625, 2.0234375], 2.015625),
    (0.5, 0.49, [0.484375, 0.515625, 0.5, 0.4921875, 0.48828125, 0.490234375], 0.48828125),
    # above it: widened to 1.5 x 2 = 3, which fails, then bisected 7 times to below 2^-7
    (2.0, 2.5, [1.9375, 2.0625, 3.0, 2.53125, 2.296875, 2.4140625, 2.47265625, 2.501953125, 2.4873046875,
                2.49462890625], 2.49462890625),
    (2.0, 10.0, [1.9375, 2.0625, 3.0], 3.0),  # everything holds: the upper end
    # below it: bisected from [0, 1.9375] down to 2^-7; nothing holds: 0
    (2.0, 0.5, [1.9375, 0.96875, 0.484375, 0.7265625, 0.60546875, 0.544921875, 0.5146484375, 0.49951171875,
                0.507080078125], 0.49951171875),
    (2.0, -1.0, [1.9375] + [1.9375 / 2 ** k for k in range(1, 9)], 0.0),
])
def test_search_brackets_and_bisects_to_the_precision(limited, expected, limit, loads, found):
    """simulated_resistance against a known limit: the bracket expected x (1 -+ precision x 2^3) first,
    widened or moved below, then halved while wider than precision x expected; every load is tested
    from the given start. The loads are worked out by hand from the limit."""
    limited.limit = limit
    scene = SimpleNamespace(controller="preload")
    assert check.simulated_resistance(scene, PUSH, expected, BINARY, START) == found
    assert limited.loads == loads and all(s is START for s in limited.starts) and limited.settled == []
    del limited.loads[:], limited.starts[:]
    check.simulated_resistance(scene, PUSH, expected, BINARY)  # no start: it settles the scene once
    assert limited.settled == [scene] and all(s is START for s in limited.starts)


@pytest.mark.parametrize("controller", ["ideal", "preload"])
def test_simulate_directions_tests_zero_directions_at_a_share_of_the_largest(monkeypatch, controller):
    """simulate_directions with stand-ins: directions 2 e_x, 3 e_y, 4 e_z (made unit) predicted 0.5, 0
    and 0 by the exact method; the zero ones are tested at 0.01 x 0.5 for zero_hold seconds from the
    one settled state (the ideal fingers with their forces for that load), e_y holds there (then
    searched below 0.005), e_z fails (0); the search (a stand-in) finds 0.9 x what it is given."""
    calls = SimpleNamespace(resistance=[], hold=[], search=[], settled=[])

    def resistance(grasp, U, method="exact"):  # the real default
        calls.resistance.append((U.copy(), method))
        return SimpleNamespace(resistance=np.array([0.5, 0.0, 0.0]))

    def hold(scene, wrench, forces, settings, start):
        calls.hold.append((wrench.copy(), forces, settings.hold, start))
        return bool(wrench[1] > 0), 0.0

    def search(scene, u, expected, settings, start):
        calls.search.append((scene, u.copy(), expected, settings, start))
        return 0.9 * expected

    monkeypatch.setattr(check, "resistance", resistance)
    monkeypatch.setattr(check, "hold_test", hold)
    monkeypatch.setattr(check, "simulated_resistance", search)
    monkeypatch.setattr(check, "_settled", lambda scene: calls.settled.append(scene) or START)
    monkeypatch.setattr(check, "_ideal_forces", lambda scene, wrench: ("forces for", tuple(wrench)))
    scene = SimpleNamespace(grasp=SimpleNamespace(max_force=np.array([5.0, 5.0])), controller=controller)
    settings = HoldSettings(zero_hold=0.7)
    result = check.simulate_directions(scene, np.diag([2, 3, 4, 0, 0, 0])[:3], settings)
    unit = np.eye(6)[:3]
    np.testing.assert_array_equal(result.directions, unit)
    np.testing.assert_array_equal(calls.resistance[0][0], unit)
    assert calls.resistance[0][1] == "exact" and calls.settled == [scene]
    tested = [0.005 * unit[1], 0.005 * unit[2]]
    for (wrench, forces, hold_seconds, start), load in zip(calls.hold, tested):
        np.testing.assert_allclose(wrench, load, rtol=1e-15)
        assert forces == (("forces for", tuple(wrench)) if controller == "ideal" else None)
        assert hold_seconds == 0.7 and start is START
    assert len(calls.hold) == 2 and [c[2] for c in calls.search] == pytest.approx([0.5, 0.005], rel=1e-15)
    for (s, u, _, given, start), k in zip(calls.search, (0, 1)):
        assert s is scene and given is settings and start is START
        np.testing.assert_array_equal(u, unit[k])
    np.testing.assert_allclose(result.simulated, [0.45, 0.0045, 0.0], rtol=1e-15)
    np.testing.assert_array_equal(result.predicted, [0.5, 0.0, 0.0])
    assert result.zero_failed.dtype == bool and result.zero_failed.tolist() == [False, False, True]
    assert result.controller == controller
