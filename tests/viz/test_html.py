"""The 3D view: figure contents against the scene, and the written HTML in a real headless
browser (loads offline without errors, the screenshot is not blank)."""

from __future__ import annotations

import numpy as np
import trimesh
from scipy.spatial import cKDTree
from viz_browser import load_page

from seededgrasp import grippers
from seededgrasp.viz import scene_figure, write_scene_html
from seededgrasp.viz.html import GRASP_COLOURS, PLOT_DIV_ID


def test_figure_traces_follow_the_scene(viz_scene, viz_seed, viz_grasp):
    fig = scene_figure(viz_scene, [viz_grasp, viz_grasp], "allegro", viz_seed)
    names = [t.name for t in fig.data]
    assert names[0] == "cloud" and len(fig.data[0].x) == len(viz_scene.points)
    objs = [t for t in fig.data if t.legendgroup == "objects"]
    assert [t.name for t in objs] == [f"{o.label}: {o.name}" for o in viz_scene.objects]
    seed = next(t for t in fig.data if t.name.startswith("seed"))
    np.testing.assert_allclose([seed.x[0], seed.y[0], seed.z[0]], viz_seed.point)
    hands = [t for t in fig.data if t.name.startswith("allegro")]
    assert len(hands) == 2 and hands[0].opacity == 1.0 and hands[1].opacity < 1.0


def test_object_meshes_sit_on_their_cloud_points(viz_scene):
    """Each object's mesh (catalog surface at the scene pose) passes through its own points."""
    fig = scene_figure(viz_scene)
    for o, t in zip(
        viz_scene.objects, [t for t in fig.data if t.legendgroup == "objects"], strict=True
    ):
        mesh = trimesh.Trimesh(np.c_[t.x, t.y, t.z], np.c_[t.i, t.j, t.k], process=False)
        pts = viz_scene.points[viz_scene.labels == o.label]
        surface, _ = trimesh.sample.sample_surface(mesh, 20000, seed=0)
        dist, _ = cKDTree(surface).query(pts)
        assert np.median(dist) < 0.004, (o.name, np.median(dist))


def test_html_is_self_contained(viz_scene, viz_seed, viz_grasp, tmp_path):
    path = write_scene_html(tmp_path / "v.html", viz_scene, [viz_grasp], "allegro", viz_seed)
    text = path.read_text()
    assert f'id="{PLOT_DIV_ID}"' in text and "Plotly.newPlot" in text
    assert not [s for s in text.split("<script")[1:] if s.lstrip().startswith("src=")]
    assert 1e6 < path.stat().st_size < 12e6  # plotly.js inlined (~4.7 MB) + decimated meshes


def _orange(img: np.ndarray) -> int:
    """Pixels of the first grasp's colour (any shade of it)."""
    r, g, b = (img[..., i].astype(int) for i in range(3))
    hexc = GRASP_COLOURS[0].lstrip("#")
    want = np.array([int(hexc[i : i + 2], 16) for i in (0, 2, 4)], float)
    hue = want / want.max()
    rgb = np.stack([r, g, b], -1).astype(float)
    scale = rgb.max(-1, keepdims=True)
    ok = (scale[..., 0] > 80) & (np.abs(rgb / np.maximum(scale, 1) - hue).max(-1) < 0.12)
    return int(ok.sum())


def test_html_loads_in_headless_chromium(viz_scene, viz_seed, viz_grasp, tmp_path):
    hand = grippers.load("allegro")
    path = write_scene_html(
        tmp_path / "v.html", viz_scene, [viz_grasp], hand, viz_seed, title="browser test"
    )
    page = load_page(path, tmp_path)
    assert page.returncode == 0
    assert not page.errors, page.errors
    assert f'id="{PLOT_DIV_ID}"' in page.dom and "js-plotly-plot" in page.dom  # plotly drew it
    assert 'class="no-webgl"' not in page.dom  # plotly's "WebGL is not supported" overlay
    img = page.screenshot
    assert img.shape == (600, 800, 3)
    assert img.std() > 15 and len(np.unique(img.reshape(-1, 3), axis=0)) > 200
    assert _orange(img) > 300  # the WebGL scene rendered: the gripper is on screen


def test_browser_check_catches_a_broken_page(tmp_path):
    """The same checks fail for a page that throws and draws nothing (they can fail)."""
    bad = tmp_path / "bad.html"
    bad.write_text(
        "<html><body style='background:#fff'><script>undefinedThing();</script></body></html>"
    )
    page = load_page(bad, tmp_path)
    assert page.errors and "undefinedThing" in " ".join(page.errors)
    assert page.screenshot.std() < 1 and PLOT_DIV_ID not in page.dom
