"""Pictures of a scene with its seed and grasps: the marked BEV image (PNG) and a
self-contained interactive 3D view (HTML, plotly with its JS inlined: opens offline)."""

from __future__ import annotations

from seededgrasp.viz.bev import mark_bev, write_bev_png
from seededgrasp.viz.grasps import GraspPose, as_pose, gripper_mesh
from seededgrasp.viz.html import scene_figure, write_scene_html

__all__ = [
    "GraspPose",
    "as_pose",
    "gripper_mesh",
    "mark_bev",
    "scene_figure",
    "write_bev_png",
    "write_scene_html",
]
