"""An object's collision geometry as convex pieces: penetration depth of points, ray exits.

MuJoCo collides an object through its convex parts (primitives, mesh hulls), so that is
the geometry the grasp checks use. Depth of a point inside a piece is exact: analytic for
box, sphere, cylinder and capsule; for a mesh hull, minus the largest plane distance. A
point's penetration into the object is the largest over its pieces (exact for one piece, a
lower bound of the union's depth where pieces overlap). Everything is vectorised numpy.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import numpy as np

from seededgrasp.geometry import quat_to_matrix
from seededgrasp.objects.spec import ObjectSpec, Part


def hull_planes(vertices: np.ndarray) -> np.ndarray:
    """Outward planes (P, 4) ``n . x + d <= 0`` inside, of the convex hull of ``vertices``."""
    from scipy.spatial import ConvexHull

    eq = ConvexHull(np.asarray(vertices, dtype=np.float64)).equations  # n . x + d <= 0 inside
    keys = np.round(eq, 7)
    _, idx = np.unique(keys, axis=0, return_index=True)
    return eq[np.sort(idx)]


@dataclass(frozen=True)
class Piece:
    """One convex piece in the object frame."""

    kind: str
    R: np.ndarray  # (3, 3) part rotation in the object frame
    t: np.ndarray  # (3,) part origin in the object frame
    size: np.ndarray
    planes: np.ndarray  # (P, 4) outward planes in the object frame (tessellated for curves)
    centre: np.ndarray  # (3,) bounding-sphere centre, object frame
    radius: float

    def depth(self, pts: np.ndarray) -> np.ndarray:
        """Signed depth (N,) of object-frame points: > 0 inside, < 0 outside (a bound)."""
        if self.kind == "mesh":
            return -(pts @ self.planes[:, :3].T + self.planes[:, 3]).max(axis=1)
        p = (pts - self.t) @ self.R  # into the part frame
        s = self.size
        if self.kind == "box":
            return (s[:3] - np.abs(p)).min(axis=1)
        if self.kind == "sphere":
            return s[0] - np.linalg.norm(p, axis=1)
        if self.kind == "cylinder":
            return np.minimum(s[0] - np.linalg.norm(p[:, :2], axis=1), s[1] - np.abs(p[:, 2]))
        # capsule along the part's z axis
        z = np.clip(p[:, 2], -s[1], s[1])
        return s[0] - np.linalg.norm(p - np.stack([0 * z, 0 * z, z], axis=1), axis=1)


def _piece(part: Part) -> Piece:
    mesh = part.to_trimesh()  # object frame (tessellated for curved primitives)
    verts = np.asarray(mesh.vertices, dtype=np.float64)
    planes = hull_planes(verts)
    lo, hi = verts.min(axis=0), verts.max(axis=0)
    centre = (lo + hi) / 2
    radius = float(np.linalg.norm(verts - centre, axis=1).max())
    return Piece(
        part.kind,
        quat_to_matrix(part.quat),
        np.asarray(part.pos, np.float64),
        np.asarray(part.size, np.float64),
        planes,
        centre,
        radius,
    )


class ConvexSet:
    """The convex collision pieces of one object, in its frame."""

    def __init__(self, obj: ObjectSpec) -> None:
        self.pieces = [_piece(p) for p in obj.collision]
        self.centre = np.mean([p.centre for p in self.pieces], axis=0)
        self.radius = max(
            float(np.linalg.norm(p.centre - self.centre)) + p.radius for p in self.pieces
        )

    def depth(self, pts: np.ndarray) -> np.ndarray:
        """Penetration (N,) of object-frame points: max over pieces of the depth, >= 0."""
        pts = np.asarray(pts, dtype=np.float64).reshape(-1, 3)
        out = np.zeros(len(pts))
        near = np.linalg.norm(pts - self.centre, axis=1) < self.radius
        if not near.any():
            return out
        sub = pts[near]
        best = np.zeros(len(sub))
        for piece in self.pieces:
            close = np.linalg.norm(sub - piece.centre, axis=1) < piece.radius
            if close.any():
                best[close] = np.maximum(best[close], piece.depth(sub[close]))
        out[near] = best
        return out

    def ray_exit(
        self, origin: np.ndarray, direction: np.ndarray, start_tol: float = 0.003
    ) -> tuple[float, np.ndarray] | None:
        """Where a ray from a surface point ``origin`` along unit ``direction`` (into the
        object) leaves the union of pieces: distance and outward normal there, or None.

        The pieces the ray is inside near ``origin`` (within ``start_tol``) start the run;
        overlapping pieces further on extend it; the run's end is the exit.
        """
        spans = []
        for piece in self.pieces:
            n, d = piece.planes[:, :3], piece.planes[:, 3]
            denom = n @ direction
            num = -(n @ origin + d)  # t where the ray meets each plane: denom * t = num
            t_in, t_out, k_out = -np.inf, np.inf, -1
            parallel = np.abs(denom) < 1e-12
            if np.any(parallel & (num < 0)):
                continue
            t = num[~parallel] / denom[~parallel]
            idx = np.flatnonzero(~parallel)
            enter, leave = denom[~parallel] < 0, denom[~parallel] > 0
            if enter.any():
                t_in = t[enter].max()
            if leave.any():
                j = int(np.argmin(np.where(leave, t, np.inf)))
                t_out, k_out = t[j], idx[j]
            if t_in < t_out and t_out > 0:
                spans.append((t_in, t_out, n[k_out]))
        start = [s for s in spans if s[0] <= start_tol]
        if not start:
            return None
        end, normal = max(((s[1], s[2]) for s in start), key=lambda e: e[0])
        for t_in, t_out, nrm in sorted(spans, key=lambda s: s[0]):
            if t_in <= end + 1e-9 and t_out > end:
                end, normal = t_out, nrm
        return float(end), np.asarray(normal)


@lru_cache(maxsize=512)
def convex_set(obj: ObjectSpec) -> ConvexSet:
    """The (cached) :class:`ConvexSet` of ``obj`` (specs hash by identity)."""
    return ConvexSet(obj)
