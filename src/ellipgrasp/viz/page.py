"""Interactive 3-D page of a grasp (plotly): one self-contained HTML file, no network needed to open it.

Three scenes side by side: the object with its contacts, friction cones and cone-model ellipsoids;
the GWS projected into force space; and into torque space (polyhedral GWS translucent blue, the
ellipsoid common set red, the origin black). See :mod:`ellipgrasp.viz.scene` for the geometry.
"""

from __future__ import annotations

import os

from ellipgrasp.grasp import Grasp
from ellipgrasp.mesh import MeshObject
from ellipgrasp.viz.scene import GraspScene, grasp_scene


def _plotly():
    try:
        import plotly.graph_objects as go
        from plotly.subplots import make_subplots
    except ImportError:
        raise ValueError("the interactive page needs plotly: pip install 'ellipgrasp[view]'") from None
    return go, make_subplots


def _mesh_trace(go, surface, color: str, opacity: float, name: str, legend: bool = True):
    vertices, faces = surface
    return go.Mesh3d(x=vertices[:, 0], y=vertices[:, 1], z=vertices[:, 2], i=faces[:, 0], j=faces[:, 1], k=faces[:, 2],
                     color=color, opacity=opacity, name=name, showlegend=legend, flatshading=True, hoverinfo="name")


def scene_figure(scene: GraspScene):
    """A plotly Figure of a :class:`~ellipgrasp.viz.scene.GraspScene`."""
    go, make_subplots = _plotly()
    fig = make_subplots(rows=1, cols=3, specs=[[{"type": "scene"}] * 3],
                        subplot_titles=("object, contacts, friction cones, ellipsoids", "GWS in force space [N]",
                                        "GWS in torque space [N, scaled]"),
                        horizontal_spacing=0.02)
    fig.add_trace(_mesh_trace(go, scene.mesh, "lightgray", 1.0, "object"), row=1, col=1)
    fig.add_trace(go.Scatter3d(x=scene.points[:, 0], y=scene.points[:, 1], z=scene.points[:, 2], mode="markers+text",
                               text=[str(i + 1) for i in range(len(scene.points))], marker={"size": 5, "color": "black"},
                               name="contacts"), row=1, col=1)
    for i, cone in enumerate(scene.cones):
        fig.add_trace(_mesh_trace(go, cone, "royalblue", 0.5, "friction cones", legend=i == 0), row=1, col=1)
    for i, jaw in enumerate(scene.jaws or []):
        fig.add_trace(_mesh_trace(go, jaw, "dimgray", 0.7, "jaws", legend=i == 0), row=1, col=1)
    for i, items in enumerate(scene.ellipsoids):
        for k, ell in enumerate(items):
            fig.add_trace(_mesh_trace(go, ell, "crimson", 0.2, "cone-model ellipsoids", legend=i == 0 and k == 0),
                          row=1, col=1)
    for col, space in ((2, scene.force_space), (3, scene.torque_space)):
        if space["polyhedral"] is not None:
            fig.add_trace(_mesh_trace(go, space["polyhedral"], "royalblue", 0.2, "polyhedral GWS", legend=col == 2),
                          row=1, col=col)
        if space["ellipsoid"] is not None:
            fig.add_trace(_mesh_trace(go, space["ellipsoid"], "crimson", 0.8, "ellipsoid GWS", legend=col == 2),
                          row=1, col=col)
        fig.add_trace(go.Scatter3d(x=[0.0], y=[0.0], z=[0.0], mode="markers", marker={"size": 4, "color": "black"},
                                   name="origin", showlegend=col == 2), row=1, col=col)
    labels = {"scene2": ("f_x", "f_y", "f_z"), "scene3": ("t_x", "t_y", "t_z")}
    layout = {"scene": {"aspectmode": "data"}}
    for key, (x, y, z) in labels.items():
        layout[key] = {"aspectmode": "cube", "xaxis_title": x, "yaxis_title": y, "zaxis_title": z}
    fig.update_layout(title=scene.title, height=620, margin={"l": 0, "r": 0, "t": 70, "b": 0}, **layout)
    return fig


def write_scene_page(path: str | os.PathLike, scene: GraspScene) -> str:
    """Write the self-contained interactive page of a scene (plotly.js inlined); returns the path."""
    path = os.fspath(path)
    scene_figure(scene).write_html(path, include_plotlyjs=True, full_html=True, config={"responsive": True})
    return path


def write_grasp_page(path: str | os.PathLike, obj: MeshObject, grasp: Grasp, cone="paper", sides: int = 6) -> str:
    """Write the self-contained interactive page of one grasp on ``obj``; returns the path."""
    return write_scene_page(path, grasp_scene(obj, grasp, cone, sides))


__all__ = ["scene_figure", "write_grasp_page", "write_scene_page"]
