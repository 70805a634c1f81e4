"""A self-contained interactive 3D view of a scene: the cloud coloured by object, the object
meshes at their poses, the seed point and the gripper at the top grasps.

Built with plotly; ``write_scene_html`` inlines plotly.js (``include_plotlyjs=True``), so the
file needs no network (no CDN) and opens offline in any browser. Meshes are decimated
(quadric decimation, ``fast_simplification`` through trimesh) to keep the file small.
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np

from seededgrasp.errors import check
from seededgrasp.io import write_text
from seededgrasp.viz.grasps import as_pose, decimate, gripper_mesh

PLOT_DIV_ID = "seededgrasp-scene"
"""The id of the plot's <div> in the written HTML (the browser test looks for it)."""
GRASP_COLOURS = ("#ff8c00", "#1f77b4", "#2ca02c", "#9467bd", "#8c564b", "#17becf")
SEED_COLOUR = "#ff00ff"


def _rgb(c) -> str:
    r, g, b = (int(round(255 * float(v))) for v in c[:3])
    return f"rgb({r},{g},{b})"


def _mesh_trace(mesh, name: str, colour: str, opacity: float, group: str, visible=True):
    import plotly.graph_objects as go

    v, f = np.asarray(mesh.vertices), np.asarray(mesh.faces)
    return go.Mesh3d(
        x=v[:, 0],
        y=v[:, 1],
        z=v[:, 2],
        i=f[:, 0],
        j=f[:, 1],
        k=f[:, 2],
        color=colour,
        opacity=opacity,
        name=name,
        legendgroup=group,
        showlegend=True,
        flatshading=True,
        hoverinfo="name",
        visible=visible,
        lighting={"ambient": 0.55, "diffuse": 0.8, "specular": 0.1},
    )


def object_traces(scene, objects=None, max_faces: int = 1500) -> list:
    """One mesh per scene object (its catalog surface, decimated, at its settled pose)."""
    objects = objects if objects is not None else scene.object_set()
    out = []
    for o in scene.objects:
        mesh = decimate(objects.get(o.id).surface, max_faces).copy()
        mesh.apply_transform(np.asarray(o.pose, np.float64))
        out.append(_mesh_trace(mesh, f"{o.label}: {o.name}", _rgb(o.rgb), 0.55, "objects"))
    return out


def _label_colours(scene) -> list[str]:
    """A user cloud's points: the table grey, each found segment its own colour."""
    import matplotlib

    cmap = matplotlib.colormaps["tab10"]
    return [
        "rgb(150,150,150)" if lab < 0 else _rgb(cmap(int(lab) % 10))
        for lab in np.asarray(scene.labels)
    ]


def cloud_trace(scene, size: float = 2.0):
    """The scene cloud, each point in its object's colour (table grey), hover = object; a
    user cloud is coloured by its segments."""
    import plotly.graph_objects as go

    from seededgrasp.scenes.show import point_colours

    p = np.asarray(scene.points)
    generated = hasattr(scene, "object_set")  # a generated scene knows its objects' colours
    cols = [_rgb(c) for c in point_colours(scene)] if generated else _label_colours(scene)
    names = {o.label: o.name for o in getattr(scene, "objects", [])}
    text = [
        "table" if lab < 0 else names.get(int(lab), f"segment {int(lab)}")
        for lab in np.asarray(scene.labels)
    ]
    return go.Scatter3d(
        x=p[:, 0],
        y=p[:, 1],
        z=p[:, 2],
        mode="markers",
        name="cloud",
        marker={"size": size, "color": cols},
        text=text,
        hoverinfo="text",
    )


def scene_figure(
    scene,
    grasps=(),
    gripper=None,
    seed=None,
    title: str | None = None,
    objects=None,
    show_objects: bool = True,
    max_object_faces: int = 1500,
    max_gripper_faces: int = 3000,
    labels=None,
):
    """The plotly Figure: cloud, object meshes, seed, and ``gripper`` at each of ``grasps``
    (best first; the first is opaque, the others translucent). ``labels`` names each grasp."""
    import plotly.graph_objects as go

    traces = [cloud_trace(scene)]
    if show_objects and hasattr(scene, "object_set"):  # a user cloud has no meshes
        traces += object_traces(scene, objects, max_object_faces)
    if seed is not None:
        p = np.asarray(getattr(seed, "point", seed), np.float64).reshape(3)
        name = f"seed ({getattr(seed, 'seeder', 'point')})"
        traces.append(
            go.Scatter3d(
                x=[p[0]],
                y=[p[1]],
                z=[p[2]],
                mode="markers",
                name=name,
                marker={
                    "size": 8,
                    "color": SEED_COLOUR,
                    "symbol": "diamond",
                    "line": {"color": "black", "width": 1},
                },
            )
        )
    grasps = list(grasps)
    if grasps:
        check(gripper is not None, "grasps need the gripper they are for (gripper=...)")
        if isinstance(gripper, str):
            import seededgrasp.grippers as grippers

            gripper = grippers.load(gripper)
        for r, g in enumerate(grasps):
            mesh = gripper_mesh(gripper, g, max_gripper_faces)
            label = labels[r] if labels is not None else f"grasp {r}"
            traces.append(
                _mesh_trace(
                    mesh,
                    f"{gripper.name} {label}",
                    GRASP_COLOURS[r % len(GRASP_COLOURS)],
                    1.0 if r == 0 else 0.45,
                    f"grasp{r}",
                )
            )
            palm = as_pose(g, gripper).palm
            traces.append(
                go.Scatter3d(
                    x=[palm[0]],
                    y=[palm[1]],
                    z=[palm[2]],
                    mode="markers",
                    name=f"palm {r}",
                    legendgroup=f"grasp{r}",
                    showlegend=False,
                    marker={"size": 3, "color": "black"},
                )
            )
    fig = go.Figure(traces)
    fig.update_layout(
        title={"text": title, "font": {"size": 14}},
        margin={"l": 0, "r": 0, "t": 40 if title else 0, "b": 0},
        scene={
            "aspectmode": "data",
            "xaxis_title": "x (m)",
            "yaxis_title": "y (m)",
            "zaxis_title": "z (m)",
            "camera": {"eye": {"x": 1.1, "y": -1.1, "z": 0.9}},
        },
        legend={"itemsizing": "constant"},
    )
    return fig


def write_scene_html(
    path: str | os.PathLike[str],
    scene,
    grasps=(),
    gripper=None,
    seed=None,
    title: str | None = None,
    **options,
) -> Path:
    """Write the interactive 3D view as one self-contained HTML file (plotly.js inlined, no
    CDN; opens offline); atomic. ``options`` go to :func:`scene_figure`."""
    fig = scene_figure(scene, grasps, gripper, seed, title, **options)
    html = fig.to_html(
        include_plotlyjs=True,
        full_html=True,
        div_id=PLOT_DIV_ID,
        default_height="96vh",
        config={"displaylogo": False, "responsive": True},
    )
    return write_text(Path(path), html)
