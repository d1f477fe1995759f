"""The validated description of one grasp or a batch of grasps.

Conventions (docs/conventions.md): normals point *into* the object, the direction in which a finger
pushes; points are taken relative to ``center`` (the wrench reference point); the wrench of a
contact force f at p is ``[f, torque_scale * (p x f)]``.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass
from typing import Any

import numpy as np

from ellipgrasp._validate import as_float_array, broadcast_or_raise, require_finite

#: Normals whose length differs from 1 by more than this are rejected rather than renormalised.
NORMAL_LENGTH_TOLERANCE = 1e-6
#: Largest friction coefficient accepted (larger ones only overflow the cone models).
MAX_FRICTION = 1e6


def _unit_rows(vectors: np.ndarray, name: str) -> np.ndarray:
    """Renormalise near-unit vectors on the last axis; reject zero or far-from-unit ones."""
    with np.errstate(over="ignore"):
        length = np.linalg.norm(vectors, axis=-1, keepdims=True)
    if np.any(length == 0.0):
        raise ValueError(f"{name} must be non-zero vectors; got a zero vector.")
    if np.any(np.abs(length - 1.0) > NORMAL_LENGTH_TOLERANCE):
        worst = float(np.max(np.abs(length - 1.0)))
        raise ValueError(f"{name} must be unit vectors (within {NORMAL_LENGTH_TOLERANCE:g}); got a length off by {worst:.3g}.")
    return vectors / length


def default_tangents(normals: np.ndarray) -> np.ndarray:
    """First tangent t1 for each unit normal, by a fixed rule.

    The coordinate axis least aligned with n (the first one on ties) is projected onto the tangent
    plane and normalised: ``t1 = normalise(e - (e . n) n)``. Deterministic and continuous away from
    the ties.

    Parameters
    ----------
    normals : (..., 3) float array of unit vectors.

    Returns
    -------
    (..., 3) float array of unit vectors orthogonal to ``normals``.
    """
    axis = np.argmin(np.abs(normals), axis=-1)
    e = np.zeros_like(normals)
    np.put_along_axis(e, axis[..., None], 1.0, axis=-1)
    t1 = e - np.sum(e * normals, axis=-1, keepdims=True) * normals
    return t1 / np.linalg.norm(t1, axis=-1, keepdims=True)


@dataclass(frozen=True, init=False, eq=False)
class Grasp:
    """m contacts with friction (hard point contacts or soft fingers), for one grasp or a batch.

    Parameters
    ----------
    points : (..., m, 3) or (..., m, 2) float
        Contact positions (length units). Planar grasps use 2-D arrays.
    normals : same shape as ``points``
        Inward unit normals (into the object). Lengths within 1e-6 of 1 are renormalised.
    friction : float or (..., m)
        Coulomb friction coefficient, > 0.
    max_force, min_force : float or (..., m)
        Bounds of the normal force (force units), ``0 <= min_force < max_force``.
    torque_scale : float or (...)
        The paper's gamma (1 / length) multiplying the torque rows of the wrench.
    center : (..., d) float, optional
        Wrench reference point, subtracted from ``points``; the origin by default.
    tangents : (..., m, 3) float, optional
        Each contact's first tangent t1 (spatial grasps only); it is projected onto the tangent
        plane and normalised, and ``t2 = n x t1``. Without it :func:`default_tangents` picks t1.
    contact : ``"hard"`` (default), ``"soft"``, or a list of m of them
        A soft contact (spatial grasps only) also transmits a torsional moment tau_n about its
        normal, within the elliptic cone ``|f_t|^2 / mu^2 + tau_n^2 / torsion^2 <= f_n^2``
        (MuJoCo's condim 4); its wrench is ``[f, torque_scale (p x f + tau_n n)]``.
    torsion : float or (..., m), length units
        Each soft contact's torsional friction coefficient mu_tau (torque per unit normal force),
        >= 0; required for soft contacts, 0 for hard ones. A soft contact with torsion 0 is a hard
        contact; the stored ``torsion`` (0 for every hard contact) is all that differs.

    All arrays broadcast against each other; the batch shape is the broadcast of their leading
    dimensions. Everything is stored as read-only float64 arrays of the full batch shape.
    """

    points: np.ndarray
    normals: np.ndarray
    friction: np.ndarray
    max_force: np.ndarray
    min_force: np.ndarray
    torque_scale: np.ndarray
    center: np.ndarray
    tangents: np.ndarray
    torsion: np.ndarray

    def __init__(
        self,
        points: Any,
        normals: Any,
        friction: Any,
        max_force: Any = 1.0,
        min_force: Any = 0.0,
        torque_scale: Any = 1.0,
        center: Any = None,
        tangents: Any = None,
        contact: Any = "hard",
        torsion: Any = None,
    ) -> None:
        points, normals = _contact_arrays(points, normals)
        dim, m = points.shape[-1], points.shape[-2]
        extras = {}
        for name, value in (("friction", friction), ("max_force", max_force), ("min_force", min_force)):
            extras[name] = require_finite(as_float_array(value, name), name)
        gamma = require_finite(as_float_array(torque_scale, "torque_scale"), "torque_scale")
        ref = np.zeros(dim) if center is None else as_float_array(center, "center")
        if ref.ndim < 1 or ref.shape[-1] != dim:
            raise ValueError(f"center must have shape (..., {dim}); got {ref.shape}.")
        require_finite(ref, "center")
        t1 = None if tangents is None else _tangent_array(tangents, dim, m)
        extras["torsion"] = _torsion_array(contact, torsion, dim, m)

        leading = [("points", points.shape[:-2]), ("normals", normals.shape[:-2])]
        leading += [(name, a.shape[:-1] if a.ndim else ()) for name, a in extras.items()]
        leading += [("torque_scale", gamma.shape), ("center", ref.shape[:-1])]
        leading += [] if t1 is None else [("tangents", t1.shape[:-2])]
        batch = _batch_shape(leading, m)

        points = broadcast_or_raise(points, batch + (m, dim), "points", "shape")
        normals = _unit_rows(broadcast_or_raise(normals, batch + (m, dim), "normals", "shape"), "normals")
        per_contact = {
            name: broadcast_or_raise(array, batch + (m,), name, "shape (..., m) =") for name, array in extras.items()
        }
        _check_forces(per_contact)
        gamma = broadcast_or_raise(gamma, batch, "torque_scale", "the batch shape")
        if np.any(gamma <= 0.0):
            raise ValueError("torque_scale must be > 0; got a value <= 0.")
        with np.errstate(over="ignore", invalid="ignore"):
            twist = per_contact["torsion"] * gamma[..., None] if dim == 3 else np.zeros(1)
        if not np.all(np.isfinite(twist)):
            raise ValueError("torsion and torque_scale must keep torque_scale * torsion within float64's range; "
                             "got an overflow.")
        ref = broadcast_or_raise(ref, batch + (dim,), "center", "shape")
        with np.errstate(over="ignore", invalid="ignore"):
            arm = (points - ref[..., None, :]) * gamma[..., None, None]
        if not np.all(np.isfinite(arm)):
            raise ValueError("points, center and torque_scale must keep torque_scale * (points - center) within "
                             "float64's range (|x| < 1.8e308); got an overflow.")
        t1 = _frame_tangents(normals, None if t1 is None else broadcast_or_raise(t1, batch + (m, 3), "tangents", "shape"))
        for name, value in (("points", points), ("normals", normals), *per_contact.items(), ("torque_scale", gamma),
                            ("center", ref), ("tangents", t1)):
            array = np.array(value, dtype=np.float64, order="C")  # own, C-contiguous copy
            array.setflags(write=False)
            object.__setattr__(self, name, array)

    # ------------------------------------------------------------------ shape facts
    @property
    def dim(self) -> int:
        """Space of the contacts: 3 (spatial) or 2 (planar)."""
        return self.points.shape[-1]

    @property
    def contact_count(self) -> int:
        """m, the number of contacts per grasp."""
        return self.points.shape[-2]

    @property
    def batch_shape(self) -> tuple[int, ...]:
        """Leading batch dimensions (``()`` for one grasp)."""
        return self.points.shape[:-2]

    @property
    def size(self) -> int:
        """Number of grasps in the batch."""
        return int(np.prod(self.batch_shape, dtype=np.int64))

    # ------------------------------------------------------------------ derived geometry
    @property
    def relative_points(self) -> np.ndarray:
        """(..., m, d) contact positions relative to ``center``."""
        return self.points - self.center[..., None, :]

    @property
    def frames(self) -> np.ndarray:
        """(..., m, d, d) contact frames U_i with columns [t1, t2, n] (spatial) or [t, n] (planar)."""
        if self.dim == 3:
            t2 = np.cross(self.normals, self.tangents)
            return np.stack([self.tangents, t2, self.normals], axis=-1)
        return np.stack([self.tangents, self.normals], axis=-1)

    @property
    def soft(self) -> np.ndarray:
        """(..., m) bool: the contacts that transmit a torsional moment (``torsion > 0``)."""
        return self.torsion > 0.0

    @functools.cached_property
    def has_soft_contacts(self) -> bool:
        """Whether any contact of the batch is soft (``torsion > 0``); computed once per Grasp (the
        methods ask several times per evaluation)."""
        return bool(np.any(self.torsion > 0.0))

    def with_forces(self, max_force: Any = None, min_force: Any = None) -> Grasp:
        """The same contacts with other normal-force bounds (validated like the constructor's)."""
        planar = self.dim == 2
        soft = self.has_soft_contacts
        return Grasp(self.points, self.normals, self.friction,
                     self.max_force if max_force is None else max_force,
                     self.min_force if min_force is None else min_force,
                     self.torque_scale, self.center, None if planar else self.tangents,
                     "soft" if soft else "hard", self.torsion if soft else None)

    def _replace(self, **arrays: np.ndarray | None) -> Grasp:
        """The same grasp with some stored arrays replaced by already valid ones of the same shapes
        (no re-validation: for internal changes of units)."""
        new = object.__new__(Grasp)
        for name in self.__dataclass_fields__:
            value = arrays.get(name)
            if value is None:
                value = getattr(self, name)
            else:
                value = np.asarray(value, dtype=np.float64, order="C")  # fresh arrays of the caller
                value.setflags(write=False)
            object.__setattr__(new, name, value)
        return new

    def reshape(self, *shape: int) -> Grasp:
        """The same grasps with another batch shape: ``reshape(2, 3)``, ``reshape((2, 3))`` or a list, as numpy
        takes it (-1 for the rest; no arguments for one grasp)."""
        if len(shape) == 1 and isinstance(shape[0], (tuple, list)):
            shape = shape[0]
        if tuple(shape) == self.batch_shape:
            return self
        return self._map(lambda a, tail: a.reshape(tuple(shape) + a.shape[a.ndim - tail :]))

    def __getitem__(self, index: Any) -> Grasp:
        """Index the batch dimensions: ``grasp[3]``, ``grasp[mask]``, ``grasp[:10]``."""
        if not self.batch_shape:
            raise IndexError("a single grasp has no batch dimension to index.")
        return self._map(lambda a, tail: a[index])

    def _map(self, fn) -> Grasp:
        """Apply ``fn(array, trailing_ndim)`` to every stored array; no re-validation needed."""
        tails = {"points": 2, "normals": 2, "friction": 1, "max_force": 1, "min_force": 1,
                 "torque_scale": 0, "center": 1, "tangents": 2, "torsion": 1}
        new = object.__new__(Grasp)
        for name, tail in tails.items():
            array = np.asarray(fn(getattr(self, name), tail))  # a view where possible
            if not array.flags.c_contiguous:
                array = array.copy()
            if array.flags.writeable:
                array.setflags(write=False)
            object.__setattr__(new, name, array)
        return new

    def __repr__(self) -> str:
        kind = "spatial" if self.dim == 3 else "planar"
        soft = f", soft contacts={int(np.count_nonzero(self.soft))}" if self.has_soft_contacts else ""
        return f"Grasp({kind}, contacts={self.contact_count}, batch_shape={self.batch_shape}{soft})"


def _contact_arrays(points: Any, normals: Any) -> tuple[np.ndarray, np.ndarray]:
    """Checked (..., m, d) points and normals (d = 2 or 3, m >= 1, finite), not yet broadcast."""
    points = as_float_array(points, "points")
    normals = as_float_array(normals, "normals")
    if points.ndim < 2 or points.shape[-1] not in (2, 3):
        raise ValueError(f"points must have shape (..., m, 3) or (..., m, 2); got {points.shape}.")
    dim = points.shape[-1]
    if normals.ndim < 2 or normals.shape[-1] != dim:
        raise ValueError(f"normals must have shape (..., m, {dim}) like points; got {normals.shape}.")
    if normals.shape[-2] != points.shape[-2]:
        raise ValueError(
            f"normals must have the same number of contacts m as points ({points.shape[-2]}); got {normals.shape}."
        )
    if points.shape[-2] < 1:
        raise ValueError(f"points must hold at least one contact; got shape {points.shape}.")
    return require_finite(points, "points"), require_finite(normals, "normals")


def _tangent_array(tangents: Any, dim: int, m: int) -> np.ndarray:
    """Checked (..., m, 3) first tangents (spatial grasps only)."""
    if dim != 3:
        raise ValueError("tangents must be None for planar grasps; a planar contact has one tangent.")
    t1 = as_float_array(tangents, "tangents")
    if t1.ndim < 2 or t1.shape[-1] != 3 or t1.shape[-2] != m:
        raise ValueError(f"tangents must have shape (..., {m}, 3); got {t1.shape}.")
    return require_finite(t1, "tangents")


def _batch_shape(leading: list[tuple[str, tuple[int, ...]]], m: int) -> tuple[int, ...]:
    """The broadcast of the arguments' batch shapes; the first argument that does not fit is named."""
    batch: tuple[int, ...] = ()
    for name, shape in leading:
        try:
            batch = np.broadcast_shapes(batch, shape)
        except ValueError:
            raise ValueError(f"{name} must have a batch shape broadcastable with the others' {batch}; got "
                             f"{shape} (its full shape: per-contact values end in m = {m}).") from None
    return batch


def _check_forces(per_contact: dict[str, np.ndarray]) -> None:
    """0 < friction <= MAX_FRICTION and 0 <= min_force < max_force, contact by contact."""
    if np.any(per_contact["friction"] <= 0.0):
        raise ValueError("friction must be > 0; got a value <= 0.")
    if np.any(per_contact["friction"] > MAX_FRICTION):
        raise ValueError(f"friction must be <= {MAX_FRICTION:g} (a cone of half-angle 90 degrees to within 1e-6 rad); "
                         f"got {float(np.max(per_contact['friction'])):.3g}.")
    if np.any(per_contact["min_force"] < 0.0):
        raise ValueError("min_force must be >= 0; got a negative value.")
    if np.any(per_contact["max_force"] <= per_contact["min_force"]):
        raise ValueError("max_force must be > min_force; got max_force <= min_force.")


def _frame_tangents(normals: np.ndarray, t1: np.ndarray | None) -> np.ndarray:
    """Each contact's first unit tangent: the given one projected onto the tangent plane (spatial),
    :func:`default_tangents` without one, or the normal turned by +90 degrees (planar)."""
    if normals.shape[-1] == 2:
        return np.stack([-normals[..., 1], normals[..., 0]], axis=-1)
    if t1 is None:
        return default_tangents(normals)
    t1 = t1 - np.sum(t1 * normals, axis=-1, keepdims=True) * normals
    length = np.linalg.norm(t1, axis=-1, keepdims=True)
    if np.any(length < 1e-9):
        raise ValueError("tangents must not be parallel to normals; got a tangent along its normal.")
    return t1 / length


CONTACT_KINDS = ("hard", "soft")


def _torsion_array(contact: Any, torsion: Any, dim: int, m: int) -> np.ndarray:
    """Checked (..., m) torsional friction, 0 for hard contacts, from ``contact`` and ``torsion``."""
    kinds = [contact] if isinstance(contact, str) else list(contact) if isinstance(contact, (list, tuple)) else None
    if kinds is None or not all(isinstance(k, str) and k in CONTACT_KINDS for k in kinds) or len(kinds) not in (1, m):
        raise ValueError(f"contact must be 'hard', 'soft' or a list of {m} of them (one per contact); got {contact!r}.")
    soft = np.array([k == "soft" for k in kinds])
    if torsion is None:
        if np.any(soft):
            raise ValueError("torsion must be given for soft contacts (mu_tau, torque per unit normal force, in "
                             "length units); got contact='soft' without torsion.")
        return np.zeros(())
    if dim != 3 and np.any(soft):
        raise ValueError("contact must be 'hard' for planar grasps; a planar contact has no torsion about its normal.")
    value = require_finite(as_float_array(torsion, "torsion"), "torsion")
    if np.any(value < 0.0):
        raise ValueError("torsion must be >= 0 (length units); got a negative value.")
    if not np.any(soft) and np.any(value > 0.0):
        raise ValueError("torsion applies to soft contacts only; got torsion > 0 with contact='hard' "
                         "(use contact='soft').")
    if len(kinds) == m and not np.all(soft):  # mixed: hard contacts get 0
        value = np.where(soft, value, 0.0) if value.ndim == 0 or value.shape[-1] in (1, m) else value
    return value
