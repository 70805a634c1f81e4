"""Geometry helpers against analytic truths."""

from __future__ import annotations

import numpy as np
import pytest

from seededgrasp import geometry
from seededgrasp.errors import SeededGraspError


def _sphere(n: int, r: float, seed: int = 0) -> np.ndarray:
    v = np.random.default_rng(seed).normal(size=(n, 3))
    return r * v / np.linalg.norm(v, axis=1, keepdims=True)


def test_pca_normals_on_sphere_point_outward_and_curvature_small_on_plane():
    pts = _sphere(4000, 0.05) + np.array([0.1, -0.2, 0.3])
    normals, curv = geometry.pca_normals_curvature(pts, k=16)
    radial = (pts - pts.mean(0)) / np.linalg.norm(pts - pts.mean(0), axis=1, keepdims=True)
    assert np.allclose(np.linalg.norm(normals, axis=1), 1.0)
    assert np.einsum("ni,ni->n", normals, radial).min() > 0.95
    xy = np.random.default_rng(1).uniform(-1, 1, size=(2000, 2))
    plane = np.c_[xy, np.zeros(len(xy))]
    n_plane, c_plane = geometry.pca_normals_curvature(
        plane, k=16, outward_from=np.array([0, 0, -1])
    )
    assert np.allclose(n_plane, [0, 0, 1], atol=1e-6)
    assert c_plane.max() < 1e-9
    assert curv.mean() > c_plane.mean()


def test_fps_covers_evenly_and_weights_bias_selection():
    rng = np.random.default_rng(0)
    pts = rng.uniform(0, 1, size=(5000, 3))
    idx = geometry.farthest_point_sample(pts, 256, seed=3)
    assert len(idx) == len(set(idx.tolist())) == 256
    assert np.array_equal(idx, geometry.farthest_point_sample(pts, 256, seed=3))
    # FPS spreads points: the minimum pairwise distance beats a random subset's by far
    sub = pts[idx]
    d = np.linalg.norm(sub[:, None] - sub[None], axis=-1) + np.eye(256) * 9
    rnd = pts[rng.choice(5000, 256, replace=False)]
    d_rnd = np.linalg.norm(rnd[:, None] - rnd[None], axis=-1) + np.eye(256) * 9
    assert d.min() > 3 * d_rnd.min()
    # weight the upper half 9x: most samples land there
    w = np.where(pts[:, 2] > 0.5, 9.0, 1.0)
    biased = geometry.farthest_point_sample(pts, 256, weights=w, seed=3)
    assert (pts[biased, 2] > 0.5).mean() > 0.6


def test_check_points_rejects_bad_input():
    with pytest.raises(SeededGraspError, match=r"shape \(N, 3\)"):
        geometry.check_points(np.zeros((5, 2)))
    bad = np.zeros((5, 3))
    bad[2, 1] = np.nan
    with pytest.raises(SeededGraspError, match="1 point with NaN"):
        geometry.check_points(bad)
    with pytest.raises(SeededGraspError, match="at least 100"):
        geometry.check_points(np.zeros((5, 3)), min_points=100)


def test_transform_points_matches_matrix_product():
    from scipy.spatial.transform import Rotation

    R = Rotation.from_euler("xyz", [0.3, -0.2, 1.1]).as_matrix()
    T = geometry.make_transform(R, [1.0, 2.0, 3.0])
    p = np.random.default_rng(0).normal(size=(10, 3))
    expect = (T @ np.c_[p, np.ones(10)].T).T[:, :3]
    assert np.allclose(geometry.transform_points(T, p), expect)


def test_quaternion_matrix_round_trip_matches_mujoco():
    import mujoco

    q = np.random.default_rng(0).normal(size=(50, 4))
    R = geometry.quat_to_matrix(q)
    assert R.shape == (50, 3, 3)
    for qi, Ri in zip(q, R, strict=True):
        ref = np.zeros(9)
        mujoco.mju_quat2Mat(ref, qi / np.linalg.norm(qi))
        np.testing.assert_allclose(Ri, ref.reshape(3, 3), atol=1e-12)
    back = geometry.matrix_to_quat(R)
    assert (back[:, 0] >= 0).all()
    np.testing.assert_allclose(geometry.quat_to_matrix(back), R, atol=1e-12)
    assert geometry.matrix_to_quat(R[0]).shape == (4,)


def test_pose_to_matrix_batches_and_matches_make_transform():
    pose = np.array([[0.1, -0.2, 0.3, 0.9, 0.1, -0.3, 0.2], [1.0, 2.0, 3.0, 1.0, 0.0, 0.0, 0.0]])
    T = geometry.pose_to_matrix(pose)
    assert T.shape == (2, 4, 4)
    for p, Ti in zip(pose, T, strict=True):
        np.testing.assert_allclose(
            Ti, geometry.make_transform(geometry.quat_to_matrix(p[3:]), p[:3])
        )
    np.testing.assert_allclose(T[1], np.c_[np.eye(4)[:, :3], [1.0, 2.0, 3.0, 1.0]])


def test_rotate_matches_a_matrix_product_with_broadcasting():
    from scipy.spatial.transform import Rotation

    rng = np.random.default_rng(0)
    R = Rotation.random(12, random_state=1).as_matrix().reshape(3, 4, 3, 3)
    v = rng.normal(size=(4, 3))  # one vector per rotation of the last axis, shared over the first
    expect = np.stack([[R[a, b] @ v[b] for b in range(4)] for a in range(3)])
    np.testing.assert_allclose(geometry.rotate(R, v), expect, rtol=0, atol=1e-15)
    many = rng.normal(size=(4, 50, 3))  # (K, n, 3) points under (K, 1, 3, 3) rotations
    np.testing.assert_allclose(
        geometry.rotate(R[0][:, None], many), np.einsum("kij,knj->kni", R[0], many), atol=1e-15
    )


def test_knn_graph_is_the_brute_force_neighbour_set_for_one_cloud_or_a_stack():
    pts = np.random.default_rng(3).uniform(size=(2, 300, 3))
    graph = geometry.knn_graph(pts, 16)
    assert graph.shape == (2, 300, 16) and graph.dtype == np.int64
    for b in range(2):
        d = np.linalg.norm(pts[b][:, None] - pts[b][None], axis=-1)
        brute = np.argsort(d, axis=1)[:, :16]
        assert all(set(g) == set(r) for g, r in zip(graph[b], brute, strict=True))
        assert (graph[b][:, 0] == np.arange(300)).all()  # itself first
        np.testing.assert_array_equal(geometry.knn_graph(pts[b], 16), graph[b])


def test_outward_normals_of_a_box_and_a_can_seen_from_nowhere():
    """Without a viewpoint, PCA normals signed toward a point above leave vertical faces a
    coin flip; outward_normals_curvature turns every face of a box (five faces, no bottom)
    and the wall of a can outward, and keeps the tops up (a known truth: the faces' normals),
    with the same axes and curvature as the plain PCA."""
    rng = np.random.default_rng(0)
    half = np.array([0.03, 0.02, 0.05])
    faces, truth = [], []
    for axis, sign in ((2, 1), (0, 1), (0, -1), (1, 1), (1, -1)):
        p = rng.uniform(-1, 1, (400, 3)) * half
        p[:, axis] = sign * half[axis]
        faces.append(p + [0.1, 0.0, half[2]])
        truth.append(np.tile(np.eye(3)[axis] * sign, (400, 1)))
    angle, z = rng.uniform(0, 2 * np.pi, 1500), rng.uniform(0, 0.08, 1500)
    wall = np.c_[0.03 * np.cos(angle) - 0.1, 0.03 * np.sin(angle), z]
    r = 0.03 * np.sqrt(rng.uniform(0, 1, 400))
    top = np.c_[r * np.cos(angle[:400]) - 0.1, r * np.sin(angle[:400]), np.full(400, 0.08)]
    faces += [wall, top]
    truth += [
        np.c_[np.cos(angle), np.sin(angle), np.zeros(1500)],
        np.tile([0.0, 0.0, 1.0], (400, 1)),
    ]
    pts, truth = np.concatenate(faces), np.concatenate(truth)
    upward, curv = geometry.pca_normals_curvature(pts, k=16, viewpoints=pts + [0.0, 0.0, 1.0])
    agree = np.einsum("ni,ni->n", upward, truth) > 0
    assert agree.mean() < 0.9  # the coin flips on the vertical faces
    out, out_curv = geometry.outward_normals_curvature(pts, k=16, max_edge=0.015)
    agree = np.einsum("ni,ni->n", out, truth) > 0
    assert agree.mean() > 0.97
    np.testing.assert_allclose(np.abs(out), np.abs(upward))  # signs only
    np.testing.assert_array_equal(out_curv, curv)
    with pytest.raises(SeededGraspError, match="at least 3 needed"):
        geometry.outward_normals_curvature(pts[:2])


def test_outward_normals_do_not_depend_on_the_sign_pca_gives(monkeypatch):
    """An eigenvector's sign is LAPACK's choice: flipping any of them before the orientation
    changes no output bit, also for specks alone in their part (no neighbour within
    max_edge), whose outward direction is undefined."""
    rng = np.random.default_rng(2)
    half = np.array([0.03, 0.02, 0.05])
    faces = []
    for axis, sign in ((2, 1), (0, 1), (0, -1), (1, 1), (1, -1)):
        p = rng.uniform(-1, 1, (200, 3)) * half
        p[:, axis] = sign * half[axis]
        faces.append(p + [0.0, 0.0, half[2]])
    specks = np.c_[rng.uniform(0.2, 0.3, (6, 2)) * [1, -1], rng.uniform(0.0, 0.1, 6)]
    pts = np.concatenate([*faces, specks])
    ref, ref_curv = geometry.outward_normals_curvature(pts)
    real = geometry._pca

    def flipped(p, idx):
        n, c = real(p, idx)
        return n * rng.choice([-1.0, 1.0], size=(len(n), 1)), c

    monkeypatch.setattr(geometry, "_pca", flipped)
    for _ in range(3):
        out, curv = geometry.outward_normals_curvature(pts)
        np.testing.assert_array_equal(out, ref)
        np.testing.assert_array_equal(curv, ref_curv)
