"""A MuJoCo model of one grasp: the object as a free body with its mesh's mass properties, and one
fingertip sphere per contact on a slide joint along the contact's inward normal, touching the
object at the contact point, with MuJoCo's elliptic friction cones (condim 3 for hard contacts, 4
for soft ones: |f_t|^2 / mu^2 + tau^2 / mu_tau^2 <= f_n^2, the model of ``Grasp``).

Gravity is off: the disturbance under test is the only load. Contacts are stiff (a solref time
constant of twice the time step, a solimp close to 1): MuJoCo's defaults let a contact sink by
millimetres and soften friction. MuJoCo collides a mesh by its convex hull, so a contact point in a
concave region of the mesh is not where the fingertip touches; :func:`build_scene` refuses such
grasps (``hull_tolerance``) and moves the others onto the hull.
"""

from __future__ import annotations

import sys
import warnings
from dataclasses import dataclass
from types import FrameType
from typing import Any

import numpy as np

from ellipgrasp.grasp import Grasp
from ellipgrasp.mesh import MeshObject
from ellipgrasp.mesh.cloud import hull_depth, surface_normals
from ellipgrasp.physics._mujoco import mujoco

CONTROLLERS = ("ideal", "preload")
#: MuJoCo's no-slip iterations for soft contacts (without them their torsional friction creeps;
#: hard contacts hold as well without, and their steps cost less).
NOSLIP_ITERATIONS = 20
#: Each fingertip's mass as a share of the object's: light enough not to matter in a quasi-static
#: test, heavy enough that a stiff position servo stays many time steps per period.
FINGER_MASS = 0.02


@dataclass
class GraspScene:
    """A built MuJoCo model of a grasp: ``model``, ``data``, the object's body id, the contacts in
    the object's frame (``points``, ``normals``, (m, 3), relative to its centre of mass), the grasp
    as simulated (its normals the mesh faces', see :func:`build_scene`) and the object, the
    controller it was built for, the object's largest extent [m], the time step [s], the position
    fingers' preload share and stiffness [N/m], and the largest angle [deg] between a given normal
    and its face's."""

    model: mujoco.MjModel
    data: mujoco.MjData
    body: int
    points: np.ndarray
    normals: np.ndarray
    grasp: Grasp
    obj: MeshObject
    controller: str
    extent: float
    timestep: float
    preload: float = 0.0
    stiffness: float = 0.0
    normal_deviation: float = 0.0
    solver: Any = None  # the ideal controller's holding-force program, built on first use


def _outside_level() -> int:
    """``warnings.warn``'s stacklevel, for the function calling this one, of its first caller outside
    the package: the warning then names the user's line, whichever public function it came through."""
    frame: FrameType | None = sys._getframe(2)
    level = 2
    while frame is not None and frame.f_globals.get("__name__", "").startswith("ellipgrasp."):
        frame, level = frame.f_back, level + 1
    return level


def _mass_properties(obj: MeshObject, density: float) -> tuple[float, np.ndarray]:
    """Mass [kg] and inertia tensor about the centre of mass (3, 3) [kg m^2] of a uniform solid of
    ``density`` [kg/m^3]; the convex hull's where the mesh is not watertight (with a warning)."""
    mesh = obj.mesh
    if not obj.watertight:
        warnings.warn(f"{obj.name} is not watertight: the physics model uses its convex hull's mass properties.",
                      stacklevel=_outside_level())
        mesh = mesh.convex_hull
    volume = float(mesh.volume)
    inertia = np.asarray(mesh.moment_inertia, dtype=float) * density  # trimesh: unit density, about the centre
    return density * volume, inertia


def _finger_xml(i: int, start: np.ndarray, axis: np.ndarray, radius: float, mass: float) -> str:
    pos, ax = (" ".join(f"{x:.12g}" for x in v) for v in (start, axis))
    return (f'<body name="finger{i}" pos="{pos}"><joint name="slide{i}" type="slide" axis="{ax}"/>'
            f'<geom name="tip{i}" type="sphere" size="{radius:.9g}" mass="{mass:.9g}" contype="0" conaffinity="0"/>'
            "</body>")


def _actuator_xml(i: int, controller: str, max_force: float, stiffness: float, damping: float) -> str:
    if controller == "ideal":
        return f'<motor name="push{i}" joint="slide{i}" gear="1"/>'
    return (f'<position name="push{i}" joint="slide{i}" kp="{stiffness:.9g}" kv="{damping:.9g}" forcelimited="true" '
            f'forcerange="{-max_force:.9g} {max_force:.9g}"/>')


def scene_xml(obj: MeshObject, grasp: Grasp, controller: str, timestep: float, finger_radius: float,
              density: float, stiffness: float) -> str:
    """The MJCF text of the grasp's scene (object at the origin, its centre of mass there)."""
    mesh, c = obj.mesh, obj.center
    mass, inertia = _mass_properties(obj, density)
    vertices = " ".join(f"{x:.12g}" for x in (np.asarray(mesh.vertices) - c).ravel())
    faces = " ".join(str(int(i)) for i in np.asarray(mesh.faces).ravel())
    points, normals = grasp.points - c, grasp.normals
    finger_mass = FINGER_MASS * mass
    fingers = "".join(_finger_xml(i, p - finger_radius * n, n, finger_radius, finger_mass)
                      for i, (p, n) in enumerate(zip(points, normals)))
    pairs = ""
    for i in range(grasp.contact_count):
        soft = bool(grasp.soft[i])
        friction = f"{grasp.friction[i]:.9g} {grasp.friction[i]:.9g} {grasp.torsion[i] if soft else 0.0:.9g} 0 0"
        pairs += (f'<pair geom1="tip{i}" geom2="object" condim="{4 if soft else 3}" friction="{friction}" '
                  f'solref="{2 * timestep:.9g} 1" solimp="0.99 0.999 1e-6 0.5 2"/>')
    damping = 2.0 * np.sqrt(stiffness * finger_mass)  # critically damped position fingers
    actuators = "".join(_actuator_xml(i, controller, float(grasp.max_force[i]), stiffness, damping)
                        for i in range(grasp.contact_count))
    noslip = NOSLIP_ITERATIONS if grasp.has_soft_contacts else 0
    inertial = " ".join(f"{inertia[i, j]:.12g}" for i, j in ((0, 0), (1, 1), (2, 2), (0, 1), (0, 2), (1, 2)))
    return f"""<mujoco model="ellipgrasp grasp">
  <option timestep="{timestep:.9g}" gravity="0 0 0" cone="elliptic" impratio="10" noslip_iterations="{noslip}"
          integrator="implicitfast"/>
  <asset><mesh name="object" vertex="{vertices}" face="{faces}"/></asset>
  <worldbody>
    <body name="object"><freejoint/>
      <inertial pos="0 0 0" mass="{mass:.12g}" fullinertia="{inertial}"/>
      <geom name="object" type="mesh" mesh="object" contype="0" conaffinity="0"/>
    </body>
    {fingers}
  </worldbody>
  <contact>{pairs}</contact>
  <actuator>{actuators}</actuator>
</mujoco>"""


def _on_faces(obj: MeshObject, grasp: Grasp, extent: float, tolerance: float) -> tuple[Grasp, float]:
    """The grasp with each contact moved to the nearest point of the mesh's convex hull (at most
    ``hull_tolerance`` away, checked by the caller) and its normal replaced by the inward normal of
    that hull face (MuJoCo collides the hull: what the simulated fingertip touches; on a convex mesh
    these are the mesh's own points and faces), and the largest change of a normal [deg];
    ValueError for a contact farther than ``tolerance`` x the extent from the mesh."""
    _, distance, _ = surface_normals(obj, grasp.points, grasp.normals)
    normals, _, points = surface_normals(obj, grasp.points, grasp.normals, hull=True)
    if np.any(distance > tolerance * extent):
        k = int(np.argmax(distance))
        raise ValueError(f"contact {k + 1} lies {float(distance[k]):.3g} from the surface of {obj.name} "
                         f"(at most {tolerance:g} x its extent); the fingertip would not touch it there.")
    deviation = float(np.degrees(np.max(np.arccos(np.clip(np.einsum("md,md->m", normals, grasp.normals), -1, 1)))))
    simulated = Grasp(points, normals, grasp.friction, grasp.max_force, grasp.min_force, grasp.torque_scale,
                      grasp.center, contact=["soft" if s else "hard" for s in grasp.soft],
                      torsion=grasp.torsion if grasp.has_soft_contacts else None)
    return simulated, deviation


def build_scene(obj: MeshObject, grasp: Grasp, controller: str = "ideal", preload: float = 0.3,
                timestep: float = 5e-4, finger_radius: float | None = None, density: float = 500.0,
                hull_tolerance: float = 1e-3, surface_tolerance: float = 1e-4) -> GraspScene:
    """The MuJoCo scene of one spatial grasp (batch shape ()) of ``obj`` (lengths in metres).

    controller : ``"ideal"`` (each finger a force actuator along its normal, commanded per
        disturbance) or ``"preload"`` (position-controlled fingers squeezing with ``preload`` x
        max force, their force limited to max force).
    finger_radius : the fingertip spheres' radius (default 1 % of the object's largest extent).
    density : of the object [kg/m^3]. hull_tolerance : largest depth of a contact point below the
        object's convex hull, as a share of its extent (MuJoCo collides meshes by their hulls).
    surface_tolerance : largest distance of a contact point from the mesh (share of the extent).

    The fingertips touch the faces of the mesh's convex hull, so the simulated grasp (``scene.grasp``,
    also what the prediction uses) takes the normal of the hull face each contact lies on; a
    planner's smoothed normals differ by degrees on a faceted mesh, and by tens on a noisy one
    where the hull bridges small bumps (``scene.normal_deviation``).
    """
    if not isinstance(grasp, Grasp) or grasp.batch_shape != () or grasp.dim != 3:
        raise ValueError("grasp must be one spatial ellipgrasp.Grasp (batch shape ()); index a batch first.")
    if controller not in CONTROLLERS:
        raise ValueError(f"controller must be one of {', '.join(repr(c) for c in CONTROLLERS)}; got {controller!r}.")
    if not 0.0 < preload <= 1.0:
        raise ValueError(f"preload must be a share of max force in (0, 1]; got {preload!r}.")
    extent = float(np.max(obj.mesh.extents))
    depth = hull_depth(obj, grasp.points) / extent
    if np.any(depth > hull_tolerance):
        raise ValueError(f"contact {int(np.argmax(depth)) + 1} lies {float(np.max(depth)):.2%} of the object's size "
                         "inside its convex hull; MuJoCo collides the mesh by its hull, so the fingertip could not "
                         "touch it there.")
    grasp, deviation = _on_faces(obj, grasp, extent, surface_tolerance)
    if not obj.mesh.is_convex:
        warnings.warn(f"{obj.name} is not convex: MuJoCo collides its convex hull (the contacts lie on it, so the "
                      "fingertips touch them; the object's other concavities are filled).", stacklevel=_outside_level())
    radius = 0.01 * extent if finger_radius is None else float(finger_radius)
    # position fingers: the preload force is reached by a target 1 % of the extent inside the object
    stiffness = preload * float(np.max(grasp.max_force)) / (0.01 * extent)
    model = mujoco.MjModel.from_xml_string(scene_xml(obj, grasp, controller, timestep, radius, density, stiffness))
    data = mujoco.MjData(model)
    return GraspScene(model, data, model.body("object").id, grasp.points - obj.center, grasp.normals.copy(), grasp,
                      obj, controller, extent, timestep, preload, stiffness, deviation)
