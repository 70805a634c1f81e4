"""One picture of a scene: the BEV image, the four side views and the cloud coloured by object."""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np

from seededgrasp.io import atomic_path, png_path
from seededgrasp.scenes.scene import Scene

TABLE_RGB = (0.6, 0.6, 0.6)


def point_colours(scene: Scene) -> np.ndarray:
    """(N, 3) colours: each point in its object's catalog colour, table points grey."""
    lut = np.array([o.rgb for o in scene.objects] + [TABLE_RGB], np.float64)
    return lut[np.where(scene.labels >= 0, scene.labels, len(scene.objects))]


def render_figure(scene: Scene, out: str | os.PathLike[str], dpi: int = 110) -> Path:
    """Write the overview PNG of ``scene`` to ``out`` (atomically) and return its path."""
    out = png_path(out)
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig = plt.figure(figsize=(16, 8.5))
    grid = fig.add_gridspec(2, 4, height_ratios=[1.4, 1.0])
    ax = fig.add_subplot(grid[0, 0:2])
    ax.imshow(scene.bev_rgb, extent=(0, 1000, 1000, 0))
    for o in scene.objects:  # label each visible object at its BEV position
        mask = scene.bev_labels == o.label
        if mask.any():
            rows, cols = np.nonzero(mask)
            y = (rows.mean() + 0.5) / mask.shape[0] * 1000
            x = (cols.mean() + 0.5) / mask.shape[1] * 1000
            ax.text(
                x,
                y,
                f"{o.label}: {o.name}",
                fontsize=7,
                ha="center",
                bbox={"facecolor": "white", "alpha": 0.7, "pad": 1, "lw": 0},
            )
    ax.set_title(f"bird's-eye view (y, x in 0..1000) - scene {scene.index}, seed {scene.seed}")
    ax3 = fig.add_subplot(grid[0, 2:4], projection="3d")
    p = scene.points
    ax3.scatter(p[:, 0], p[:, 1], p[:, 2], c=point_colours(scene), s=3, depthshade=False)
    span = float(np.ptp(p, axis=0).max()) / 2
    mid = (p.max(axis=0) + p.min(axis=0)) / 2
    ax3.set(
        xlim=(mid[0] - span, mid[0] + span),
        ylim=(mid[1] - span, mid[1] + span),
        zlim=(0, 2 * span),
        xlabel="x",
        ylabel="y",
        zlabel="z",
    )
    ax3.view_init(elev=35, azim=-60)
    on_table = float((scene.labels < 0).mean())
    ax3.set_title(f"cloud: {len(p)} points, {on_table:.0%} on the table")
    for j, cam in enumerate(scene.side_cameras):
        axv = fig.add_subplot(grid[1, j])
        axv.imshow(scene.view_rgb[j])
        axv.set_title(cam.name)
        axv.axis("off")
    fig.tight_layout()
    out = Path(out)
    with atomic_path(out) as tmp:
        fig.savefig(tmp, dpi=dpi, format="png")
    plt.close(fig)
    return out
