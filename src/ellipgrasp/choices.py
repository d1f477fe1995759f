"""The values each option may take, as ``Literal`` types (for type checkers and the API reference)
and as tuples (for validation and the command line's choices): one source for both.

``Space`` is used by every method; the rest by the methods named in their comments.
"""

from __future__ import annotations

from typing import Literal, get_args

Method = Literal["ellipsoid", "polyhedral", "exact", "sound"]
Space = Literal["wrench", "force"]
#: Named ellipsoid cone models (``cones.EllipsoidCone``); a custom model is a list of triples.
ConeName = Literal["paper", "single", "tight"]
#: Built-in mesh shapes (``ellipgrasp.mesh.SHAPES``, from trimesh.creation).
ShapeName = Literal["box", "capsule", "cylinder", "icosphere", "cone", "torus"]
#: ellipsoid: how d2's confocal root is found; which implementation runs; the combination weights.
Confocal = Literal["exact", "paper"]
Kernel = Literal["auto", "numba", "numpy"]
Weights = Literal["uniform", "optimal"]
#: ellipsoid: named option sets (``methods.ellipsoid.PRESETS``).
Preset = Literal["paper", "accurate"]
#: polyhedral, exact: Minkowski sum (L-infinity) or convex hull of the union (L1) of the contact sets.
Norm = Literal["linf", "l1"]
#: polyhedral: the force-closure test.
Test = Literal["hull", "lp"]
#: exact: the certified lower bound.
Bound = Literal["axes", "pyramid"]
#: sound: the inner ellipsoid family.
Inner = Literal["all", "threshold", "sqrt", "certificate"]

METHOD_NAMES: tuple[str, ...] = get_args(Method)
SPACES: tuple[str, ...] = get_args(Space)
CONE_NAMES: tuple[str, ...] = get_args(ConeName)
SHAPE_NAMES: tuple[str, ...] = get_args(ShapeName)
CONFOCAL_ROOTS: tuple[str, ...] = get_args(Confocal)
KERNELS: tuple[str, ...] = get_args(Kernel)
WEIGHTS: tuple[str, ...] = get_args(Weights)
PRESETS: tuple[str, ...] = get_args(Preset)
NORMS: tuple[str, ...] = get_args(Norm)
TESTS: tuple[str, ...] = get_args(Test)
BOUNDS: tuple[str, ...] = get_args(Bound)
INNER: tuple[str, ...] = get_args(Inner)
