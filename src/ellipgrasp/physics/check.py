"""Does the simulated grasp hold? Load-and-hold tests of a disturbance wrench in MuJoCo, and the
largest disturbance of each direction the simulated grasp holds.

A test starts from the scene's settled state (ideal controller: fingers touching, no force;
preload controller: fingers squeezed to their preload), ramps the disturbance in over ``ramp``
seconds (the ideal fingers' forces with it, so the object stays balanced while it loads; a step
would add the object's inertia), holds it for ``hold`` seconds, and fails when the object has
slipped at a contact by more than ``slip`` x its extent since the settled state
(:func:`contact_slip`: tangential motion of the contact's material point, and spin about a soft
contact's normal), or a contact point has moved (or the object turned) by more than ``motion`` x
its extent (:func:`contact_motion`: pushed off its force-controlled fingers, the object slips
nowhere and still goes). A grasp loaded past its limit may slip a little and then hold, its faces
turned against the fingers: that counts as slipping. The largest held disturbance is found by a
bracket around the prediction and bisection (:func:`simulated_resistance`).
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace

import numpy as np
from scipy.spatial.transform import Rotation

from ellipgrasp.methods.resistance import holding_solver, resistance
from ellipgrasp.physics._mujoco import mujoco
from ellipgrasp.physics.scene import GraspScene

#: The 12 signed force and torque axes (in scaled wrench units): the default directions.
AXES = np.concatenate([np.eye(6), -np.eye(6)])


@dataclass(frozen=True)
class HoldSettings:
    """Seconds of ``ramp`` and ``hold``, the ``slip`` threshold and the ``motion`` threshold (shares
    of the object's extent: slip at a contact, and any motion of a contact point), the search's
    ``precision`` (share of the predicted resistance), its first bracket (``precision`` x
    2^``refinements`` either side of the prediction) and its largest value ``upper`` x the
    prediction, and ``zero_test``: the share of the grasp's largest predicted resistance at which a
    direction of zero predicted resistance is tested (it must fail there), held for ``zero_hold``
    seconds (a grasp that misses a direction's resistance by a hair only creeps)."""

    ramp: float = 0.03
    hold: float = 0.2
    slip: float = 1e-3
    motion: float = 1e-2
    precision: float = 0.004
    refinements: int = 3
    upper: float = 1.5
    zero_test: float = 0.01
    zero_hold: float = 1.0


def _rotation(quaternion: np.ndarray) -> np.ndarray:
    R = np.zeros(9)
    mujoco.mju_quat2Mat(R, quaternion)
    return R.reshape(3, 3)


def _unstable(data: mujoco.MjData) -> bool:
    """Whether MuJoCo found non-finite or huge accelerations (and reset the state) in this run."""
    return bool(data.warning[mujoco.mjtWarning.mjWARN_BADQACC].number > 0 or not np.all(np.isfinite(data.qpos)))


def _settled(scene: GraspScene) -> mujoco.MjData:
    """The state each test starts from: fingers touching (ideal), or squeezed and settled (preload)."""
    data = mujoco.MjData(scene.model)
    if scene.controller == "preload":
        data.ctrl[:] = 0.01 * scene.extent  # position targets 1 % of the extent inside the object
        for _ in range(int(round(0.1 / scene.timestep))):
            mujoco.mj_step(scene.model, data)
    return data


def hold_test(scene: GraspScene, wrench: np.ndarray, finger_forces: np.ndarray | None = None,
              settings: HoldSettings = HoldSettings(), start: mujoco.MjData | None = None) -> tuple[bool, float]:
    """Whether the simulated grasp holds the disturbance ``wrench`` (6,) (scaled wrench units: force
    [N], then torque_scale x torque about the centre of mass), and its slip (share of the extent).
    ``finger_forces`` (m,) [N]: the ideal fingers' normal forces at full load (ideal controller)."""
    model = scene.model
    data = mujoco.MjData(model)
    mujoco.mj_copyData(data, model, start if start is not None else _settled(scene))
    force, torque = wrench[:3], wrench[3:] / float(scene.grasp.torque_scale)
    base = data.ctrl.copy()
    position, rotation = data.qpos[:3].copy(), _rotation(data.qpos[3:7])
    ramp = max(1, int(round(settings.ramp / scene.timestep)))
    for k in range(ramp):
        share = (k + 1) / ramp
        if finger_forces is not None:
            data.ctrl[:] = share * finger_forces
        else:
            data.ctrl[:] = base
        data.xfrc_applied[scene.body, :3] = share * force
        data.xfrc_applied[scene.body, 3:] = share * torque
        mujoco.mj_step(model, data)
    mujoco.mj_step(model, data, nstep=max(1, int(round(settings.hold / scene.timestep))))
    if _unstable(data):  # MuJoCo reset a diverging simulation: the object flew off
        return False, float("inf")
    pose = (position, rotation, data.qpos[:3], _rotation(data.qpos[3:7]))
    slip, motion = contact_slip(scene, *pose), contact_motion(scene, *pose)
    return bool(np.isfinite(slip) and slip <= settings.slip and motion <= settings.motion), slip


def contact_slip(scene: GraspScene, position0: np.ndarray, rotation0: np.ndarray, position: np.ndarray,
                 rotation: np.ndarray) -> float:
    """How far the object slipped at its contacts between two poses, as a share of its extent: the
    largest, over contacts, of the tangential displacement of the contact's material point (the
    fingers move along their normals only, so that is slip; the normal part is the contact's
    compression) plus, at a soft contact, the extent times the turn about its normal (spin: a hard
    contact does not resist it)."""
    moved = (scene.points @ rotation.T + position) - (scene.points @ rotation0.T + position0)
    normals = scene.normals
    tangential = moved - np.einsum("md,md->m", moved, normals)[:, None] * normals
    # the turn's rotation vector (angle x axis); scipy's stays exact at a half turn, where the
    # antisymmetric part of the matrix, and with it the usual axis formula, vanishes
    vector = Rotation.from_matrix(rotation @ rotation0.T).as_rotvec()
    spin = np.where(scene.grasp.soft, np.abs(normals @ vector), 0.0)  # a hard contact spins freely
    return float(np.max(np.linalg.norm(tangential, axis=1) + scene.extent * spin)) / scene.extent


def contact_motion(scene: GraspScene, position0: np.ndarray, rotation0: np.ndarray, position: np.ndarray,
                   rotation: np.ndarray) -> float:
    """The largest displacement of a contact's material point, or the object's turn times its extent,
    between two poses (share of the extent): an object pushed off its force-controlled fingers moves
    without slipping at them, and one spinning about the axis of two hard contacts moves neither."""
    moved = (scene.points @ rotation.T + position) - (scene.points @ rotation0.T + position0)
    angle = float(np.arccos(np.clip((np.trace(rotation @ rotation0.T) - 1.0) / 2.0, -1.0, 1.0)))
    return max(float(np.max(np.linalg.norm(moved, axis=1))), angle * scene.extent) / scene.extent


def _ideal_forces(scene: GraspScene, wrench: np.ndarray) -> np.ndarray:
    """The ideal fingers' normal forces for a disturbance: the exact model's largest-margin forces
    that hold it (its least-violating ones beyond the resistance; none can apply it: the internal
    forces that hold no disturbance), one cone program on the scene's cached contact data."""
    if scene.solver is None:
        scene.solver = holding_solver(scene.grasp)
    _, found = scene.solver(wrench)
    if not np.all(np.isfinite(found)):
        _, found = scene.solver(1e-9 * wrench)
    forces = np.where(np.isfinite(found), found, 0.0)
    return np.clip(forces, scene.grasp.min_force, scene.grasp.max_force)


def simulated_resistance(scene: GraspScene, direction: np.ndarray, expected: float,
                         settings: HoldSettings = HoldSettings(), start: mujoco.MjData | None = None) -> float:
    """The largest s for which the simulated grasp holds s x ``direction`` (unit, scaled wrench
    units), to ``settings.precision`` x ``expected`` (the predicted resistance, or the range to
    search below): a bracket of ``expected`` x (1 -+ precision x 2^(refinements)) tested first,
    widened by halving (below) or to ``settings.upper`` x ``expected`` (above) where it does not
    hold the answer, then bisected with :func:`hold_test`; 0 when even the smallest load slips.
    ``start``: the settled state (made here when not given)."""
    start = _settled(scene) if start is None else start

    def holds(s: float) -> bool:
        wrench = s * direction
        forces = _ideal_forces(scene, wrench) if scene.controller == "ideal" else None
        return hold_test(scene, wrench, forces, settings, start)[0]

    width = settings.precision * expected * 2.0 ** settings.refinements
    low, high = max(0.0, expected - width), expected + width
    if not holds(low):
        low, high = 0.0, low
    elif holds(high):
        low, high = high, settings.upper * expected
        if holds(high):
            return high
    while high - low > settings.precision * expected:
        mid = 0.5 * (low + high)
        low, high = (mid, high) if holds(mid) else (low, mid)
    return low


@dataclass(frozen=True)
class SimulationResult:
    """Per direction (N,): the unit ``directions`` (N, 6), the exact ``predicted`` resistance, the
    ``simulated`` one and ``ratio`` (simulated / predicted, NaN where 0 is predicted); ``zero_failed``:
    for directions of zero predicted resistance, whether the grasp failed the zero test."""

    directions: np.ndarray
    predicted: np.ndarray
    simulated: np.ndarray
    controller: str
    zero_failed: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=bool))

    @property
    def ratio(self) -> np.ndarray:
        with np.errstate(invalid="ignore", divide="ignore"):
            return np.where(self.predicted > 0, self.simulated / self.predicted, np.nan)


def simulate_directions(scene: GraspScene, directions: np.ndarray | None = None,
                        settings: HoldSettings = HoldSettings()) -> SimulationResult:
    """The predicted (exact) and simulated resistance of the scene's grasp in each direction
    (default: the 12 signed axes). A direction of zero predicted resistance is tested at
    ``settings.zero_test`` x the largest predicted one (``zero_failed``: it slipped there) and
    its simulated value bisected below that."""
    U = AXES if directions is None else np.asarray(directions, dtype=float)
    U = U / np.linalg.norm(U, axis=1, keepdims=True)
    predicted = resistance(scene.grasp, U, "exact").resistance
    reference = float(np.max(predicted)) if np.any(predicted > 0) else float(np.sum(scene.grasp.max_force))
    simulated, zero_failed = np.zeros(len(U)), np.zeros(len(U), dtype=bool)
    start = _settled(scene)
    for k, u in enumerate(U):
        if predicted[k] > 0:
            simulated[k] = simulated_resistance(scene, u, float(predicted[k]), settings, start)
            continue
        test = settings.zero_test * reference * u
        forces = _ideal_forces(scene, test) if scene.controller == "ideal" else None
        zero_failed[k] = not hold_test(scene, test, forces, replace(settings, hold=settings.zero_hold), start)[0]
        simulated[k] = 0.0 if zero_failed[k] else simulated_resistance(scene, u, settings.zero_test * reference,
                                                                       settings, start)
    return SimulationResult(U, predicted, simulated, scene.controller, zero_failed)
