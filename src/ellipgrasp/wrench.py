"""Grasp maps G_i: contact force f_i -> its wrench (paper Eq. 1, the columns of G in Eq. 7).

Three spaces (docs/conventions.md#wrench-space-and-force-space):

- ``"wrench"``, spatial: w = [f, gamma p x f] in R^6, G_i of shape (6, 3);
- ``"wrench"``, planar: w = [fx, fy, gamma (p x f)_z] in R^3, G_i of shape (3, 2);
- ``"force"``: the resultant force only (the paper's 2-D study), G_i = I of shape (d, d).
"""

from __future__ import annotations

import numpy as np

from ellipgrasp._validate import require_choice
from ellipgrasp.choices import SPACES, Space
from ellipgrasp.grasp import Grasp


def skew(vectors: np.ndarray) -> np.ndarray:
    """(..., 3) -> (..., 3, 3) cross-product matrices, ``skew(p) @ f == p x f``."""
    x, y, z = vectors[..., 0], vectors[..., 1], vectors[..., 2]
    zero = np.zeros_like(x)
    return np.stack(
        [np.stack([zero, -z, y], -1), np.stack([z, zero, -x], -1), np.stack([-y, x, zero], -1)],
        axis=-2,
    )


def wrench_dimension(dim: int, space: Space) -> int:
    """D, the dimension of the wrench space for contacts in R^dim."""
    require_choice(space, "space", SPACES)
    if space == "force":
        return dim
    return 6 if dim == 3 else 3


def grasp_maps(grasp: Grasp, space: Space = "wrench") -> np.ndarray:
    """Per-contact grasp maps.

    Parameters
    ----------
    grasp : Grasp with batch shape (...) and m contacts in R^d.
    space : ``"wrench"`` or ``"force"``.

    Returns
    -------
    (..., m, D, d) float array G with ``w_i = G[..., i, :, :] @ f_i``.
    """
    require_choice(space, "space", SPACES)
    d = grasp.dim
    batch_m = grasp.points.shape[:-1]
    eye = np.broadcast_to(np.eye(d), batch_m + (d, d))
    if space == "force":
        return np.array(eye)
    gamma = grasp.torque_scale[..., None, None, None]  # (..., 1, 1, 1)
    p = grasp.relative_points  # (..., m, d)
    if d == 3:
        torque = gamma * skew(p)  # (..., m, 3, 3)
    else:
        torque = gamma * np.stack([-p[..., 1], p[..., 0]], axis=-1)[..., None, :]  # (..., m, 1, 2)
    return np.concatenate([eye, torque], axis=-2)


def torsion_wrenches(grasp: Grasp, space: Space = "wrench") -> np.ndarray:
    """(..., m, D) wrench of a unit torsional moment about each contact's normal, ``[0, gamma n]``
    (spatial wrench space; zero in force space). A soft contact's torsion tau_n adds ``tau_n`` times
    it to the contact's wrench (docs/conventions.md#soft-contacts)."""
    require_choice(space, "space", SPACES)
    D = wrench_dimension(grasp.dim, space)
    out = np.zeros(grasp.points.shape[:-1] + (D,))
    if space == "wrench" and grasp.dim == 3:
        out[..., 3:] = grasp.torque_scale[..., None, None] * grasp.normals
    return out


def circular_maps(grasp: Grasp, space: Space = "wrench") -> np.ndarray:
    """Grasp maps in each contact's circular-cone coordinates: :func:`grasp_maps` (..., m, D, d) when
    every contact is hard; with a soft contact (spatial wrench space) (..., m, D, 4), the fourth
    column ``(torsion / friction) [0, gamma n]`` taking ``tau' = tau_n friction / torsion``, so that
    the soft contact's elliptic cone becomes the circular ``|(f_t, tau')| <= friction f_n`` (a hard
    contact's fourth column is 0). See :func:`circular_frames` for the matching normals and tangents."""
    G = grasp_maps(grasp, space)
    if not (grasp.has_soft_contacts and space == "wrench" and grasp.dim == 3):
        return G
    twist = torsion_wrenches(grasp, space) * (grasp.torsion / grasp.friction)[..., None]
    return np.concatenate([G, twist[..., :, None]], axis=-1)


def circular_frames(grasp: Grasp, space: Space = "wrench") -> tuple[np.ndarray, np.ndarray]:
    """Normals (..., m, d') and tangent rows (..., m, d' - 1, d') in the coordinates of
    :func:`circular_maps` (d' = d, or 4 with soft contacts: ``[n, 0]`` and the rows t1, t2, e_tau)."""
    normals, tangents = grasp.normals, np.swapaxes(grasp.frames, -1, -2)[..., :-1, :]
    if not (grasp.has_soft_contacts and space == "wrench" and grasp.dim == 3):
        return normals, tangents
    pad = np.zeros(normals.shape[:-1] + (1,))
    normals = np.concatenate([normals, pad], axis=-1)
    tangents = np.concatenate([tangents, np.zeros(tangents.shape[:-1] + (1,))], axis=-1)
    e_tau = np.zeros(normals.shape[:-1] + (1, 4))
    e_tau[..., 0, 3] = 1.0
    return normals, np.concatenate([tangents, e_tau], axis=-2)


#: A grasp wrench space is flat (rank-deficient) when the smallest singular value of the D x (m d)
#: matrix [G_1 ... G_m] is below this share of its largest (two hard contacts, collinear contacts).
RANK_TOLERANCE = 1e-9


def rank_deficient(grasp: Grasp, space: Space = "wrench") -> np.ndarray:
    """(...) bool: whether each grasp's wrench space is flat (:data:`RANK_TOLERANCE`); such a grasp
    is never force closure, whatever its forces."""
    G = grasp_maps(grasp, space)  # (..., m, D, d)
    stacked = np.swapaxes(G, -3, -2).reshape(G.shape[:-3] + (G.shape[-2], -1))  # (..., D, m d)
    if grasp.has_soft_contacts:  # a soft contact's torsion adds the column torsion * [0, gamma n]
        twist = torsion_wrenches(grasp, space) * grasp.torsion[..., None]  # (..., m, D)
        stacked = np.concatenate([stacked, np.swapaxes(twist, -1, -2)], axis=-1)
    singular: np.ndarray = np.linalg.svd(stacked, compute_uv=False)
    if np.shape(singular)[-1] < np.shape(stacked)[-2]:  # fewer columns than rows: rank < D
        return np.ones(grasp.batch_shape, dtype=bool)
    return singular[..., -1] <= RANK_TOLERANCE * singular[..., 0]


def min_force_wrench(maps: np.ndarray, normals: np.ndarray, min_force: np.ndarray) -> np.ndarray:
    """(..., D) w0 = sum_i min_force_i G_i n_i, the wrench of every contact pushing at its least
    normal force: a point of the exact GWS (so -|w0| is a lower bound of its signed epsilon).

    maps (..., m, D, d) from :func:`grasp_maps`, normals (..., m, d), min_force (..., m).
    """
    return np.einsum("...mDd,...md,...m->...D", maps, normals, min_force)


def contact_wrenches(grasp: Grasp, forces: np.ndarray, space: Space = "wrench") -> np.ndarray:
    """Wrenches of given contact forces.

    Parameters
    ----------
    forces : (..., m, k, d) float, k forces per contact in world coordinates.

    Returns
    -------
    (..., m, k, D) float array.
    """
    G = grasp_maps(grasp, space)  # (..., m, D, d)
    return np.einsum("...mDd,...mkd->...mkD", G, forces)
