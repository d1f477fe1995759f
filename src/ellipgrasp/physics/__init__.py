"""Physics checks in MuJoCo (the ``physics`` extra): a grasp's MuJoCo scene (:func:`build_scene`)
and the largest disturbance of each direction the simulated grasp holds (:func:`simulate_directions`),
against the exact method's predicted resistance."""

from ellipgrasp.physics.check import AXES, HoldSettings, SimulationResult, hold_test, simulate_directions
from ellipgrasp.physics.scene import CONTROLLERS, GraspScene, build_scene

__all__ = ["AXES", "CONTROLLERS", "GraspScene", "HoldSettings", "SimulationResult", "build_scene", "hold_test",
           "simulate_directions"]
