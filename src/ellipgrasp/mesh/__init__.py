"""Meshes and what is done on them: loading, built-in objects, contact sampling and grasp planning.

The only part of ellipgrasp that imports trimesh. ``from ellipgrasp.mesh import load_mesh`` is the
usual start; the planner is :func:`ellipgrasp.mesh.planning.plan_grasps` (also here).
"""

from ellipgrasp.mesh.builtin import SHAPES, bunny_object, bunny_path, demo_object, load_object, resolve_object
from ellipgrasp.mesh.jaws import JawGrasps, parallel_jaw_grasps
from ellipgrasp.mesh.loading import MESH_FORMATS, load_mesh
from ellipgrasp.mesh.objects import MeshObject, check_geometry, guess_units, mesh_object
from ellipgrasp.mesh.planning import PlannedGrasp, PlanOptions, PlanResult, plan_grasps
from ellipgrasp.mesh.sampling import antipodal_grasps, distinct_choices, facet_grasps, surface_grasps
from ellipgrasp.mesh.urdf import load_urdf

__all__ = [
    "JawGrasps", "MESH_FORMATS", "SHAPES", "MeshObject", "PlanOptions", "PlanResult", "PlannedGrasp",
    "antipodal_grasps", "bunny_object", "bunny_path", "check_geometry", "demo_object", "distinct_choices",
    "facet_grasps", "guess_units", "load_mesh", "load_object", "load_urdf",
    "mesh_object", "parallel_jaw_grasps", "plan_grasps", "resolve_object", "surface_grasps",
]
