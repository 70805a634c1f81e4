"""Point-cloud geometry shared by perception, the model and the gripper cloud.

PCA normals and curvature over k nearest neighbours, farthest-point sampling (compiled
``fpsample``), and small rotation helpers. All functions are pure and deterministic.
"""

from __future__ import annotations

import numpy as np
from scipy.spatial import cKDTree

from seededgrasp.errors import SeededGraspError


def check_points(points: np.ndarray, name: str = "points", min_points: int = 1) -> np.ndarray:
    """Return ``points`` as float64 (N, 3); one-line error on a wrong shape or NaN/inf."""
    arr = np.asarray(points)
    if arr.ndim != 2 or arr.shape[1] != 3:
        raise SeededGraspError(f"{name} must have shape (N, 3), got {arr.shape}")
    if arr.shape[0] < min_points:
        raise SeededGraspError(f"{name} has {arr.shape[0]} points; at least {min_points} needed")
    if not np.isfinite(arr).all():
        bad = int((~np.isfinite(arr)).any(axis=1).sum())
        noun = "point" if bad == 1 else "points"
        raise SeededGraspError(f"{name} has {bad} {noun} with NaN or inf; remove them first")
    return arr.astype(np.float64, copy=False)


def knn_graph(points: np.ndarray, k: int) -> np.ndarray:
    """Indices (..., N, k) int64 of each point's k nearest neighbours, itself included, for
    one cloud (N, 3) or a stack (B, N, 3): the scene encoder's graph, in training (precomputed)
    and at predict time alike."""
    pts = np.asarray(points, np.float64)
    if pts.ndim == 2:
        return np.asarray(cKDTree(pts).query(pts, k=k)[1], np.int64).reshape(len(pts), k)
    return np.stack([knn_graph(p, k) for p in pts])


def _pca(pts: np.ndarray, idx: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Unsigned unit normals (N, 3) and curvature (N,) of ``pts`` from neighbour rows ``idx``
    (N, k): the smallest-eigenvalue axis and its share ``l0 / (l0 + l1 + l2)``."""
    nbrs = pts[idx]  # (N, k, 3)
    centred = nbrs - nbrs.mean(axis=1, keepdims=True)
    cov = np.einsum("nki,nkj->nij", centred, centred) / idx.shape[1]  # (N, 3, 3)
    evals, evecs = np.linalg.eigh(cov)  # ascending eigenvalues
    normals = evecs[:, :, 0] / np.linalg.norm(evecs[:, :, 0], axis=1, keepdims=True)
    total = evals.sum(axis=1)
    curvature = np.where(total > 1e-18, evals[:, 0] / np.maximum(total, 1e-18), 0.0)
    return normals, np.clip(curvature, 0.0, 1.0 / 3.0)


def pca_normals_curvature(
    points: np.ndarray,
    k: int = 16,
    viewpoints: np.ndarray | None = None,
    outward_from: np.ndarray | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """Unit normals (N, 3) and curvature (N,) from a PCA of each point's k neighbours.

    Curvature is the surface variation ``l0 / (l0 + l1 + l2)`` (smallest eigenvalue share,
    0 on a plane, 1/3 at most). PCA gives a normal up to sign; it is oriented towards
    ``viewpoints`` ((N, 3) per point, e.g. the camera that saw it) if given, else away from
    ``outward_from`` ((3,) or (N, 3), e.g. an object centre), else away from the cloud centroid.
    """
    pts = check_points(points, min_points=3)
    k = min(k, len(pts))
    _, idx = cKDTree(pts).query(pts, k=k)
    normals, curvature = _pca(pts, idx.reshape(len(pts), k))
    if viewpoints is not None:
        toward = np.asarray(viewpoints, dtype=np.float64) - pts
    else:
        centre = pts.mean(axis=0) if outward_from is None else np.asarray(outward_from, float)
        toward = pts - centre
    normals[np.einsum("ni,ni->n", normals, toward) < 0] *= -1.0
    return normals, curvature


def outward_normals_curvature(
    points: np.ndarray,
    k: int = 16,
    max_edge: float = 0.015,
    vertical: float = 0.5,
    rounds: int = 2,
) -> tuple[np.ndarray, np.ndarray]:
    """PCA normals (N, 3) and curvature (N,) of objects on a z-up table seen from no known
    viewpoint, signed outward: a near-vertical normal (``|n_z| >= vertical``) up, any other
    away from the vertical axis of its part (the xy centroid of the points joined by k-NN
    edges up to ``max_edge`` m); then, ``rounds`` times, each flipped where most of its k
    neighbours on the same surface (``|n_i . n_j| > 0.7``) disagree. One k-NN query serves
    the PCA, the parts and the vote.

    "Toward a point above" leaves every vertical face a coin flip; on generated scenes this
    agrees with the cameras' own orientation for about 94 % of object points, against 75 %.
    """
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import connected_components

    pts = check_points(points, min_points=3)
    size = len(pts)
    dist, idx = cKDTree(pts).query(pts, k=min(k, size))
    dist, idx = dist.reshape(size, -1), idx.reshape(size, -1)
    n, curvature = _pca(pts, idx)
    n[n[:, 2] < 0] *= -1.0  # up first: a point alone in its part keeps this sign
    near = dist.ravel() <= max_edge
    rows = np.repeat(np.arange(size), idx.shape[1])[near]
    graph = coo_matrix((np.ones(len(rows)), (rows, idx.ravel()[near])), shape=(size, size))
    _, part = connected_components(graph, directed=False)
    count = np.bincount(part)
    centre = np.stack([np.bincount(part, pts[:, a]) / count for a in (0, 1)], axis=1)
    side = np.abs(n[:, 2]) < vertical
    outward = np.einsum("ni,ni->n", n[:, :2], pts[:, :2] - centre[part])
    n[np.where(side, outward < 0, n[:, 2] < 0)] *= -1.0
    for _ in range(rounds):
        dots = np.einsum("ni,nki->nk", n, n[idx[:, 1:]])
        n[(np.sign(dots) * (np.abs(dots) > 0.7)).sum(axis=1) < 0] *= -1.0
    return n, curvature


def farthest_point_sample(
    points: np.ndarray, n: int, weights: np.ndarray | None = None, seed: int = 0
) -> np.ndarray:
    """Indices of ``n`` points chosen by farthest-point sampling (compiled ``fpsample``).

    ``weights`` (N,) >= 0 biases the choice: a point's chance to enter the candidate pool
    is proportional to its weight (a weighted random pre-draw, then FPS over the pool), so
    heavily weighted regions keep more points while coverage stays even. The start point
    and the pre-draw come from ``seed``.
    """
    import fpsample

    pts = check_points(points, min_points=1)
    if n >= len(pts):
        return np.arange(len(pts))
    rng = np.random.default_rng(seed)
    pool = np.arange(len(pts))
    if weights is not None:
        w = np.asarray(weights, dtype=np.float64)
        if w.shape != (len(pts),) or (w < 0).any() or not np.isfinite(w).all():
            raise SeededGraspError("FPS weights must be finite, >= 0, one per point")
        size = min(len(pts), max(n, int(np.count_nonzero(w))), 4 * n)
        pool = np.sort(rng.choice(len(pts), size=size, replace=False, p=w / w.sum()))
        if len(pool) <= n:
            return pool
    start = int(rng.integers(len(pool)))
    sub = np.ascontiguousarray(pts[pool], dtype=np.float32)
    picked = fpsample.fps_sampling(sub, n, start_idx=start)
    return pool[np.asarray(picked, dtype=np.int64)]


def rotate(rot: np.ndarray, vec: np.ndarray) -> np.ndarray:
    """``rot @ vec`` for rotations (..., 3, 3) and vectors (..., 3), broadcast; written out
    over the three columns, which is several times faster than einsum or matmul on many
    small matrices (the gripper's posed surface points)."""
    vec = np.asarray(vec)
    return (
        rot[..., 0] * vec[..., 0, None]
        + rot[..., 1] * vec[..., 1, None]
        + rot[..., 2] * vec[..., 2, None]
    )


def transform_points(T: np.ndarray, points: np.ndarray) -> np.ndarray:
    """Apply a 4x4 (or batched (..., 4, 4)) homogeneous transform to (..., N, 3) points."""
    return points @ np.swapaxes(T[..., :3, :3], -1, -2) + T[..., None, :3, 3]


def make_transform(rotation: np.ndarray, translation: np.ndarray) -> np.ndarray:
    """4x4 transform from a 3x3 rotation and a translation."""
    T = np.eye(4)
    T[:3, :3] = rotation
    T[:3, 3] = translation
    return T


def quat_to_matrix(quat: np.ndarray) -> np.ndarray:
    """(..., 4) quaternions (w, x, y, z; normalised here) -> (..., 3, 3) rotation matrices."""
    q = np.asarray(quat, dtype=np.float64)
    q = q / np.linalg.norm(q, axis=-1, keepdims=True)
    w, x, y, z = np.moveaxis(q, -1, 0)
    return np.stack(
        [
            np.stack([1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)], -1),
            np.stack([2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)], -1),
            np.stack([2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)], -1),
        ],
        -2,
    )


def matrix_to_quat(rotation: np.ndarray) -> np.ndarray:
    """(..., 3, 3) rotation matrices -> (..., 4) unit quaternions (w, x, y, z) with w >= 0."""
    from scipy.spatial.transform import Rotation

    R = np.asarray(rotation, dtype=np.float64)
    flat = R.reshape(-1, 3, 3)
    q = Rotation.from_matrix(flat).as_quat(scalar_first=True) if len(flat) else np.zeros((0, 4))
    q = np.where(q[:, :1] < 0, -q, q)
    return q.reshape(*R.shape[:-2], 4)


def pose_to_matrix(pose: np.ndarray) -> np.ndarray:
    """(..., 7) poses x y z qw qx qy qz -> (..., 4, 4) homogeneous transforms."""
    p = np.asarray(pose, dtype=np.float64)
    T = np.zeros(p.shape[:-1] + (4, 4))
    T[..., :3, :3] = quat_to_matrix(p[..., 3:7])
    T[..., :3, 3] = p[..., :3]
    T[..., 3, 3] = 1.0
    return T
