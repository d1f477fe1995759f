"""ellipgrasp: fast force closure and grasp quality by ellipsoidal friction cones.

Start with :func:`evaluate` on a :class:`Grasp`.
"""

from ellipgrasp.cones import EllipsoidCone
from ellipgrasp.evaluation import METHODS, evaluate, evaluate_stream, method_options
from ellipgrasp.grasp import Grasp
from ellipgrasp.methods.ellipsoid import ellipsoid_force_closure, evaluate_ellipsoid, gws_ellipsoids
from ellipgrasp.methods.exact import evaluate_exact
from ellipgrasp.methods.polyhedral import evaluate_polyhedral, polyhedral_epsilon, polyhedral_force_closure
from ellipgrasp.methods.resistance import resistance
from ellipgrasp.methods.sound import evaluate_sound
from ellipgrasp.result import Evaluation, Resistance

__version__ = "0.1.0"

__all__ = [
    "EllipsoidCone",
    "Evaluation",
    "Grasp",
    "METHODS",
    "ellipsoid_force_closure",
    "evaluate",
    "evaluate_ellipsoid",
    "evaluate_exact",
    "evaluate_polyhedral",
    "evaluate_sound",
    "evaluate_stream",
    "gws_ellipsoids",
    "method_options",
    "polyhedral_epsilon",
    "polyhedral_force_closure",
    "resistance",
    "Resistance",
]
