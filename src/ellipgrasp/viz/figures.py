"""Matplotlib figures of grasp wrench spaces (never ``plt.show``: each function returns a Figure).

Figures are built on ``matplotlib.figure.Figure`` directly, so no display or pyplot state is used.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from scipy.spatial import ConvexHull

from ellipgrasp.grasp import Grasp
from ellipgrasp.methods.ellipsoid import gws_ellipsoids
from ellipgrasp.methods.polyhedral import gws_points, wrench_vertices
from ellipgrasp.viz.ellipsoid_sets import boundary_points, interior_point, ray_exit


def _figure(width: float, height: float):
    try:
        from matplotlib.figure import Figure
    except ImportError:
        raise ValueError("pictures need matplotlib: pip install 'ellipgrasp[plot]'") from None
    return Figure(figsize=(width, height), layout="constrained")


def ellipse_outline(center: np.ndarray, inverse_shape: np.ndarray, level: float, count: int = 200) -> np.ndarray:
    """(count, 2) points of the ellipse ``(w - c)^T A (w - c) = level`` (A^-1 given)."""
    L = np.linalg.cholesky(level * inverse_shape)
    t = np.linspace(0.0, 2.0 * np.pi, count)
    return center + np.stack([np.cos(t), np.sin(t)], -1) @ L.T


def planar_common_set(grasp: Grasp, cone="paper", count: int = 400) -> np.ndarray:
    """(count, 2) boundary of the ellipse common set of a planar grasp's force-only GWS."""
    centers, inverse_shapes, _ = gws_ellipsoids(grasp, cone, space="force")
    level = float(grasp.contact_count)
    start = interior_point(centers, inverse_shapes, level)
    t = np.linspace(0.0, 2.0 * np.pi, count)
    u = np.stack([np.cos(t), np.sin(t)], -1)
    return start + ray_exit(centers, inverse_shapes, level, start, u)[:, None] * u


def planar_polygon(grasp: Grasp) -> np.ndarray:
    """(V, 2) vertices, counter-clockwise, of a planar grasp's polyhedral force-only L-inf GWS."""
    points = gws_points(wrench_vertices(grasp, space="force"), "linf")
    hull = ConvexHull(points)
    return points[hull.vertices]


def _mark_origin(ax) -> None:
    ax.plot([0.0], [0.0], marker="+", color="black", markersize=12, mew=2, zorder=5)


def planar_gws_figure(alphas: Sequence[float], ellipsoid_grasps: Sequence[Grasp], polyhedral_grasps: Sequence[Grasp]):
    """Fig. 8 style: for each alpha the polyhedral GWS polygon and the ellipse common set."""
    columns = min(3, len(alphas))
    rows = int(np.ceil(len(alphas) / columns))
    fig = _figure(4.0 * columns, 3.8 * rows)
    axes = fig.subplots(rows, columns, squeeze=False).ravel()
    for ax, alpha, eg, pg in zip(axes, alphas, ellipsoid_grasps, polyhedral_grasps):
        poly = planar_polygon(pg)
        ax.fill(poly[:, 0], poly[:, 1], color="tab:blue", alpha=0.25, label="polyhedral (exact 2-D cone)")
        ax.plot(np.r_[poly[:, 0], poly[:1, 0]], np.r_[poly[:, 1], poly[:1, 1]], color="tab:blue", lw=1)
        common = planar_common_set(eg)
        ax.fill(common[:, 0], common[:, 1], color="tab:red", alpha=0.55, label="ellipse common set")
        _mark_origin(ax)
        ax.set_title(f"alpha = {alpha:g} deg")
        ax.set_aspect("equal")
        ax.set_xlabel("f_x [N]")
        ax.set_ylabel("f_y [N]")
        ax.grid(alpha=0.3)
    for ax in axes[len(alphas):]:
        ax.set_visible(False)
    axes[0].legend(loc="lower left", fontsize=8)
    return fig


def planar_combinations_figure(grasp: Grasp, title: str = ""):
    """Fig. 4 style: the k^m GWS ellipses of a planar force-only grasp and their common set."""
    centers, inverse_shapes, combos = gws_ellipsoids(grasp, space="force")
    level = float(grasp.contact_count)
    fig = _figure(5.5, 5.0)
    ax = fig.subplots()
    for j, (c, A_inv) in enumerate(zip(centers, inverse_shapes)):
        outline = ellipse_outline(c, A_inv, level)
        label = "T: " + ", ".join(f"S{k + 1}" for k in combos[j])
        ax.plot(outline[:, 0], outline[:, 1], lw=1.5, label=label)
    common = planar_common_set(grasp)
    ax.fill(common[:, 0], common[:, 1], color="gray", alpha=0.4, label="common set (Eq. 22)")
    _mark_origin(ax)
    ax.set_aspect("equal")
    ax.set_xlabel("f_x [N]")
    ax.set_ylabel("f_y [N]")
    ax.set_title(title or "GWS ellipses of every combination")
    ax.legend(fontsize=8)
    ax.grid(alpha=0.3)
    return fig


def planar_quality_figure(alphas: np.ndarray, ellipsoid_quality: np.ndarray, polyhedral_quality: np.ndarray,
                          switching: dict[str, float]):
    """Quality against alpha for both methods, with the switching angles."""
    fig = _figure(6.5, 4.0)
    ax = fig.subplots()
    ax.plot(alphas, polyhedral_quality, label="polyhedral epsilon", color="tab:blue")
    ax.plot(alphas, ellipsoid_quality, label="ellipsoid d_min", color="tab:red")
    for name, angle in switching.items():
        ax.axvline(angle, ls="--", color="tab:red" if name == "ellipsoid" else "tab:blue", lw=1,
                   label=f"{name} switches at {angle:.2f} deg")
    ax.axhline(0.0, color="black", lw=0.8)
    ax.set_xlabel("alpha [deg]")
    ax.set_ylabel("quality [N]")
    ax.legend(fontsize=8)
    ax.grid(alpha=0.3)
    return fig


def _hull_surface(ax, points: np.ndarray, color: str, alpha: float, label: str) -> None:
    from mpl_toolkits.mplot3d.art3d import Poly3DCollection

    hull = ConvexHull(points)
    faces = Poly3DCollection(points[hull.simplices], alpha=alpha, facecolor=color,
                             edgecolor=color if alpha < 0.5 else "none", linewidths=0.2, label=label)
    ax.add_collection3d(faces)


def spatial_gws_figure(grasp: Grasp, sides: int = 6, samples: int = 40000):
    """Fig. 10 style: one spatial grasp's GWS projected into force space and into torque space.

    The polyhedral GWS (translucent) is projected exactly (hull of the projected vertex sums); the
    ellipsoid common set (opaque) by the hull of projected boundary points cast along ``samples``
    random rays from an interior point.
    """
    vertices = gws_points(wrench_vertices(grasp, sides), "linf")
    centers, inverse_shapes, _ = gws_ellipsoids(grasp)
    boundary = boundary_points(centers, inverse_shapes, float(grasp.contact_count), samples)
    fig = _figure(11.0, 5.2)
    for k, (rows, name, unit) in enumerate(((slice(0, 3), "force", "N"), (slice(3, 6), "torque", "N (scaled)"))):
        ax = fig.add_subplot(1, 2, k + 1, projection="3d")
        poly = vertices[:, rows]
        ell = boundary[:, rows]
        _hull_surface(ax, ell, "tab:red", 0.9, "ellipsoid")
        _hull_surface(ax, poly, "tab:blue", 0.12, "polyhedral")
        ax.scatter([0], [0], [0], color="black", s=30)
        span = np.abs(np.concatenate([poly, ell])).max()
        for setter in (ax.set_xlim, ax.set_ylim, ax.set_zlim):
            setter(-span, span)
        labels = ("f_x", "f_y", "f_z") if name == "force" else ("t_x", "t_y", "t_z")
        ax.set_xlabel(labels[0])
        ax.set_ylabel(labels[1])
        ax.set_zlabel(labels[2])
        ax.set_title(f"{name} space [{unit}]: polyhedral translucent, ellipsoid opaque")
    return fig


def quality_scatter_figure(ellipsoid_quality: np.ndarray, polyhedral_quality: np.ndarray,
                           ellipsoid_fc: np.ndarray, polyhedral_fc: np.ndarray, correlation: float):
    """Fig. 11 style: ellipsoid d_min against polyhedral epsilon, coloured by verdicts."""
    fig = _figure(6.0, 5.0)
    ax = fig.subplots()
    groups = (
        (ellipsoid_fc & polyhedral_fc, "both force closure", "tab:green"),
        (~ellipsoid_fc & ~polyhedral_fc, "neither", "tab:gray"),
        (ellipsoid_fc & ~polyhedral_fc, "ellipsoid only", "tab:orange"),
        (~ellipsoid_fc & polyhedral_fc, "polyhedral only", "tab:purple"),
    )
    for mask, label, color in groups:
        ax.scatter(polyhedral_quality[mask], ellipsoid_quality[mask], s=10, color=color, label=f"{label} ({mask.sum()})")
    ax.axhline(0.0, color="black", lw=0.8)
    ax.axvline(0.0, color="black", lw=0.8)
    ax.set_xlabel("polyhedral epsilon (6 sides, L-inf) [wrench units]")
    ax.set_ylabel("ellipsoid d_min [wrench units]")
    ax.set_title(f"grasp quality, correlation {correlation:.3f} (both force closure)")
    ax.legend(fontsize=8)
    ax.grid(alpha=0.3)
    return fig


def _surface(ax, surface, color: str, alpha: float, edge: bool = False) -> None:
    from mpl_toolkits.mplot3d.art3d import Poly3DCollection

    if surface is None:
        return
    vertices, faces = surface
    ax.add_collection3d(Poly3DCollection(vertices[faces], facecolor=color, alpha=alpha,
                                         edgecolor=color if edge else "none", linewidths=0.1))


def _equal_limits(ax, points: np.ndarray) -> None:
    lo, hi = points.min(axis=0), points.max(axis=0)
    mid, half = 0.5 * (lo + hi), 0.5 * float(np.max(hi - lo)) or 1.0
    ax.set_xlim(mid[0] - half, mid[0] + half)
    ax.set_ylim(mid[1] - half, mid[1] + half)
    ax.set_zlim(mid[2] - half, mid[2] + half)


def grasp_figure(scene):
    """Static picture of a :class:`~ellipgrasp.viz.scene.GraspScene` (from :func:`ellipgrasp.viz.scene.grasp_scene`):
    the object with contacts, friction cones (blue) and cone-model ellipsoids (red), and the GWS
    projections into force and torque space (polyhedral translucent blue, ellipsoid red)."""
    fig = _figure(15.0, 5.4)
    ax = fig.add_subplot(1, 3, 1, projection="3d")
    _surface(ax, scene.mesh, "lightgray", 0.55)
    for cone in scene.cones:
        _surface(ax, cone, "tab:blue", 0.5, edge=True)
    for items in scene.ellipsoids:
        for ell in items:
            _surface(ax, ell, "tab:red", 0.25)
    for jaw in scene.jaws or []:
        _surface(ax, jaw, "dimgray", 0.6, edge=True)
    ax.scatter(*scene.points.T, color="black", s=25, depthshade=False)
    every = np.vstack([scene.mesh[0]] + [c[0] for c in scene.cones])
    _equal_limits(ax, every)
    ax.set_title("object, contacts, friction cones, ellipsoids", fontsize=9)
    for col, (space, name, labels) in enumerate(((scene.force_space, "force space [N]", ("f_x", "f_y", "f_z")),
                                                 (scene.torque_space, "torque space [N, scaled]", ("t_x", "t_y", "t_z")))):
        ax = fig.add_subplot(1, 3, col + 2, projection="3d")
        _surface(ax, space["polyhedral"], "tab:blue", 0.15, edge=True)
        _surface(ax, space["ellipsoid"], "tab:red", 0.8)
        ax.scatter([0], [0], [0], color="black", s=30, depthshade=False)
        shown = [s[0] for s in (space["polyhedral"], space["ellipsoid"]) if s is not None] + [np.zeros((1, 3))]
        _equal_limits(ax, np.vstack(shown))
        ax.set_xlabel(labels[0])
        ax.set_ylabel(labels[1])
        ax.set_zlabel(labels[2])
        ax.set_title(f"GWS in {name}: polyhedral blue, ellipsoid red", fontsize=9)
    fig.suptitle(scene.title, fontsize=10)
    return fig
