"""Ranking against the cloud and the table: analytic depths and hand-built grasps."""

from __future__ import annotations

import numpy as np
import pytest
from predict_helpers import BOX_HALF, box_on_table, top_down

import seededgrasp.grippers as grippers
from seededgrasp.errors import SeededGraspError
from seededgrasp.geometry import pca_normals_curvature
from seededgrasp.predict.rank import (
    THREADED_QUERY,
    RankConfig,
    cloud_penetration,
    nearest_surface,
    rank_grasps,
    world_surface,
)
from seededgrasp.predict.view import Poses, SceneView

TABLE_PLANE = np.array([0.0, 0.0, 1.0, 0.0])


@pytest.fixture(scope="module")
def box_cloud():
    pts = box_on_table(seed=1)
    normals, _ = pca_normals_curvature(pts, viewpoints=pts + np.array([0, 0, 1.0]))
    # side faces: orient outward from the box axis (PCA alone cannot tell in from out)
    side = np.abs(normals[:, 2]) < 0.5
    out = pts[side, :2] * normals[side, :2]
    normals[side] *= np.where(out.sum(axis=1) < 0, -1.0, 1.0)[:, None]
    return pts, normals


def test_penetration_depth_below_a_plane_is_exact():
    g = np.stack(np.meshgrid(np.linspace(-0.1, 0.1, 41), np.linspace(-0.1, 0.1, 41)), -1)
    cloud = np.c_[g.reshape(-1, 2), np.zeros(41 * 41)]
    normals = np.tile([0.0, 0.0, 1.0], (len(cloud), 1))
    pts = np.array(
        [
            [[0.0, 0.0, -0.013], [0.001, 0.0, 0.02]],  # 13 mm under, 2 cm above
            [[0.0, 0.0, 0.004], [0.05, 0.05, 0.01]],
        ]
    )  # both above
    pen = cloud_penetration(pts, cloud, normals, lateral_band=0.01)
    np.testing.assert_allclose(pen, [0.013, 0.0], atol=1e-12)
    # beyond the lateral band (off the plane's edge) a low point does not count
    far = np.array([[[0.3, 0.0, -0.05]]])
    assert cloud_penetration(far, cloud, normals, lateral_band=0.01)[0] == 0.0


def test_world_surface_moves_points_with_the_palm():
    g = grippers.load("franka_panda")
    palm, R, q = top_down(g, [0.1, -0.2, 0.3])
    pts = world_surface(g, palm, R, q, 64, 0)
    local = g.surface_points(q, 64, 0)[0]
    expected = (local - g.palm_point) @ R[0].T + palm[0]
    np.testing.assert_allclose(pts[0], expected, atol=1e-12)


@pytest.mark.parametrize("name", ["franka_panda", "allegro"])
def test_buried_grasp_ranks_below_a_clear_one(box_cloud, name):
    pts, normals = box_cloud
    g = grippers.load(name)
    top = np.array([0.0, 0.0, 2 * BOX_HALF[2]])  # seed: centre of the box top
    buried = top_down(g, [0.0, 0.0, BOX_HALF[2]])  # palm in the middle of the box
    clear = top_down(g, top + [0.0, 0.0, 0.15])  # 15 cm above the top, nothing near
    palm, R, q = (np.concatenate([a, b]) for a, b in zip(buried, clear, strict=True))
    r = rank_grasps(g, Poses(palm, R, q), SceneView(pts, normals, TABLE_PLANE), top)
    assert r.penetration[0] > 0.02  # deep inside the box
    assert r.penetration[1] == 0.0
    assert r.table_height[1] > 0.1
    assert not r.collision_free[0] and r.collision_free[1]
    assert r.score[1] > r.score[0]
    assert list(r.order) == [1, 0]
    # the buried palm is under the seed (heading away), the clear one heads straight at it
    np.testing.assert_allclose(r.approach_cos, [-1.0, 1.0], atol=1e-9)


def test_table_violation_and_seed_agreement_lower_the_score(box_cloud):
    pts, normals = box_cloud
    g = grippers.load("franka_panda")
    seed = np.array([0.1, 0.1, 0.0])
    ok = top_down(g, [0.1, 0.1, 0.12])
    under = top_down(g, [0.1, 0.1, -0.03])  # fingers through the table top
    away = top_down(g, [0.15, 0.15, 0.12])  # clear but 7 cm off the seed sideways
    palm, R, q = (np.concatenate(x) for x in zip(ok, under, away, strict=True))
    r = rank_grasps(g, Poses(palm, R, q), SceneView(pts, normals, TABLE_PLANE), seed)
    assert r.table_height[1] < 0 < RankConfig().table_clearance < r.table_height[0]
    assert not r.collision_free[1]
    assert r.seed_distance[2] > r.seed_distance[0]
    assert r.approach_cos[2] < r.approach_cos[0]
    assert list(r.order) == [0, 2, 1]
    # the score is the documented sum: recompute grasp 1 from its checks
    c = RankConfig()
    cost = (
        c.w_pen * max(0.0, r.penetration[1] - c.pen_tolerance)
        + c.w_table * max(0.0, c.table_clearance - r.table_height[1])
        + c.w_seed * r.seed_distance[1]
        + c.w_approach * (1 - r.approach_cos[1])
    )
    assert r.score[1] == pytest.approx(-cost)


def test_rank_config_is_checked():
    with pytest.raises(SeededGraspError, match="w_pen"):
        RankConfig(w_pen=-1.0)


def test_a_large_nearest_point_query_on_threads_matches_a_brute_force_search(monkeypatch):
    """Over THREADED_QUERY points the query is split over the math threads; the nearest
    cloud point, offset, depth and lateral distance are those of a brute-force search."""
    rng = np.random.default_rng(3)
    cloud = rng.normal(0, 0.05, (500, 3))
    normals = rng.normal(size=(500, 3))
    normals /= np.linalg.norm(normals, axis=1, keepdims=True)
    pts = rng.normal(0, 0.06, (THREADED_QUERY + 7, 3))
    monkeypatch.setenv("OMP_NUM_THREADS", "2")
    idx, off, depth, lateral = nearest_surface(pts, cloud, normals)
    truth = np.argmin(((pts[:, None] - cloud[None]) ** 2).sum(-1), axis=1)  # (M,)
    np.testing.assert_array_equal(idx, truth)
    np.testing.assert_allclose(off, cloud[truth] - pts)
    np.testing.assert_allclose(depth, np.einsum("ij,ij->i", cloud[truth] - pts, normals[truth]))
    across = off - depth[:, None] * normals[truth]
    np.testing.assert_allclose(lateral, np.linalg.norm(across, axis=1))
