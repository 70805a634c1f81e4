"""Draw docs/img/frames.png: the frames of predict's output on one Panda grasp.

The base (world) frame on the table, a camera looking down at it (OpenCV axes), the
gripper's URDF root frame (T_root), the palm point (T_palm, 'position'), the approach
vector and the pre-grasp root frame (T_pregrasp, pregrasp_m back along the approach).

    python scripts/draw_frames.py [--out docs/img/frames.png]
"""

from __future__ import annotations

import argparse
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from scipy.spatial.transform import Rotation  # noqa: E402

import seededgrasp.grippers as grippers  # noqa: E402
from seededgrasp.predict.output import PREGRASP_M, root_pose  # noqa: E402
from seededgrasp.viz.grasps import GraspPose, gripper_mesh  # noqa: E402


def triad(ax, T, name, length=0.05, style="-"):
    o = T[:3, 3]
    for i, c in enumerate("rgb"):
        d = T[:3, i] * length
        ax.plot(*zip(o, o + d, strict=True), color=c, lw=2, ls=style)
    ax.text(*(o + 0.012), name, fontsize=8)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, default=Path("docs/img/frames.png"))
    a = ap.parse_args()
    hand = grippers.load("franka_panda")
    # a top-down grasp of an object whose top is 8 cm above the table, tilted a little
    rot = Rotation.from_euler("xyz", [np.pi + 0.25, 0.15, 0.6]).as_matrix()
    rot = rot @ np.linalg.inv(  # hand frame whose approach axis is the frame's z
        Rotation.align_vectors([hand.approach_axis], [[0, 0, 1.0]])[0].as_matrix()
    )
    palm = np.array([0.02, -0.01, 0.09])
    T_root = root_pose(palm, rot, hand.palm_point)
    approach = rot @ hand.approach_axis
    T_palm = T_root.copy()
    T_palm[:3, 3] = palm
    T_pre = T_root.copy()
    T_pre[:3, 3] -= PREGRASP_M * approach
    cam = np.eye(4)
    cam[:3, :3] = Rotation.from_euler("xyz", [np.pi, 0, -np.pi / 2]).as_matrix()
    cam[:3, 3] = [-0.18, 0.12, 0.45]

    fig = plt.figure(figsize=(7, 6.5))
    ax = fig.add_subplot(projection="3d")
    xs = np.linspace(-0.2, 0.2, 2)
    X, Y = np.meshgrid(xs, xs)
    ax.plot_surface(X, Y, np.zeros_like(X), color="0.85", alpha=0.4)
    m = gripper_mesh(hand, GraspPose(palm, rot, hand.open_joints), 800)
    ax.plot_trisurf(*m.vertices.T, triangles=m.faces, color="orange", alpha=0.35, lw=0)
    triad(ax, np.eye(4), "base (world / table frame)", 0.08)
    triad(ax, cam, "camera (OpenCV: x right, y down, z forward)", 0.06)
    triad(ax, T_root, "T_root (URDF root link)")
    triad(ax, T_palm, "T_palm = position", 0.03)
    triad(ax, T_pre, f"T_pregrasp ({PREGRASP_M:.2f} m back)", 0.04, "--")
    ax.quiver(*palm, *(0.06 * approach), color="k", lw=1.5)
    ax.text(*(palm + 0.06 * approach), "approach", fontsize=8)
    ax.scatter(*palm, color="k", s=12)
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_zlabel("z (m)")
    ax.set_box_aspect((1, 1, 1.2))
    ax.set_xlim(-0.2, 0.2)
    ax.set_ylim(-0.2, 0.2)
    ax.set_zlim(0, 0.48)
    ax.view_init(elev=18, azim=-60)
    ax.set_title("predict's output frames (red x, green y, blue z)", fontsize=10)
    a.out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(a.out, dpi=110, bbox_inches="tight")
    print(f"wrote {a.out}")


if __name__ == "__main__":
    main()
