"""Where the closing fingers first touch the cloud: the contacts a grasp will squeeze with.

The lift test closes the hand from its pre-shape, and a finger stops where it first meets
the object or the table. Closing each grasp in ``steps`` increments along the lift test's
path (:meth:`~seededgrasp.grippers.gripper.Gripper.closing_path`) against the observed
cloud gives, per finger, the fraction of the way at which it
stops, and per hand point, where it is then and whether it touches. The cloud normals at
those contacts say whether they oppose each other (a squeeze that holds) or all push one
way (a slip). Only the cloud, its normals and the table plane are used.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from seededgrasp.predict.rank import (
    RankConfig,
    nearest_surface,
    plane_height,
    signed_depth,
    world_surface,
)
from seededgrasp.predict.view import Poses, SceneView

CM = 0.01


def finger_of_body(gripper) -> np.ndarray:
    """Per body of ``gripper.body_names``, the finger it belongs to (the root's child it
    hangs from, numbered from 0); -1 for the root, which does not move when closing."""
    chain = gripper.body_chain  # (B, B): [b, a] a is b or an ancestor of b
    tops = [b for b in range(1, len(chain)) if chain[b].sum() == 2]  # children of the root
    finger = np.full(len(chain), -1)
    for i, a in enumerate(tops):
        finger[chain[:, a]] = i
    return finger


@dataclass
class PosedHand:
    """A hand's surface points at S joint sets of K grasps, each with its nearest cloud
    point: one posing and one nearest-point query that the verifier's hand views and the
    closing contacts share."""

    pts: np.ndarray
    """(K, S, n, 3) world positions."""
    near: np.ndarray
    """(K, S, n) index of each point's nearest cloud point."""
    off: np.ndarray
    """(K, S, n, 3) offset from each point to that cloud point."""
    depth: np.ndarray
    """(K, S, n) depth behind that cloud point along its normal (> 0: inside)."""
    lateral: np.ndarray
    """(K, S, n) distance across that normal."""
    height: np.ndarray
    """(K, S, n) height above the table plane."""

    def take(self, sets) -> PosedHand:
        """The joint sets ``sets`` (a list of indices) -> (K, len(sets), n, ...)."""
        return PosedHand(*(getattr(self, k)[:, sets] for k in self.__dataclass_fields__))


def pose_hand(
    gripper,
    palm: np.ndarray,
    rot: np.ndarray,
    joints: np.ndarray,
    view: SceneView,
    n: int,
    seed: int,
) -> PosedHand:
    """Pose ``n`` surface points (fixed ``seed``) at joint sets (K, S, J) of K grasps (palm
    (K, 3), world-from-hand rotations (K, 3, 3)) and find their nearest cloud points.

    A point where it was at the first set (on the palm, or a finger that does not move) is
    looked up once: the same answer, for a third to five sixths fewer lookups."""
    K, S = joints.shape[:2]
    rep = lambda a: np.repeat(a, S, axis=0)  # noqa: E731
    pts = world_surface(gripper, rep(palm), rep(rot), joints.reshape(K * S, -1), n, seed)
    pts = pts.reshape(K, S, n, 3)  # (K, S, n, 3)
    same = np.all(pts == pts[:, :1], axis=-1)  # (K, S, n) unmoved since the first set
    same[:, 0] = False
    near, off, depth, lateral = nearest_surface(pts[~same], view.cloud, view.normals, view.tree)
    out = []
    for part in (near, off, depth, lateral):  # (M, ...) -> (K, S, n, ...), unmoved copied
        full = np.empty((K, S, n, *part.shape[1:]), part.dtype)
        full[~same] = part
        full[same] = np.broadcast_to(full[:, :1], full.shape)[same]
        out.append(full)
    return PosedHand(pts, *out, plane_height(pts, view.plane))


def closing_fractions(steps: int) -> np.ndarray:
    """The fractions of the way closed (S,) at which :func:`closing_contacts` looks."""
    return np.arange(1, steps + 1) / steps


def closing_contacts(
    gripper,
    poses: Poses,
    view: SceneView,
    n: int,
    seed: int,
    steps: int = 8,
    margin: float = 0.003,
    band: float | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """Close K grasps in ``steps`` increments along the lift test's path and find where
    each finger stops (:func:`contacts_of`, which has the outputs)."""
    q = gripper.closing_path(poses.joints, closing_fractions(steps))  # (K, S, J)
    posed = pose_hand(gripper, poses.palm, poses.rot, q, view, n, seed)
    return contacts_of(gripper, poses.palm, poses.rot, view.normals, posed, seed, margin, band)


def contacts_of(
    gripper,
    palm: np.ndarray,
    rot: np.ndarray,
    normals: np.ndarray,
    posed: PosedHand,
    seed: int,
    margin: float = 0.003,
    band: float | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """Where the fingers stop, from the hand posed at the closing steps (K, S, n, ...) of
    :func:`closing_fractions`; a point touches when it is within ``margin`` of the cloud
    surface (and ``band`` across it, default the ranking's lateral band) or of the table.

    Returns per-point features (K, n, 9): palm-frame position (3) and cloud normal (3)
    where its finger stops, whether it touches, the fraction of the way its finger closed,
    its signed depth (cm); and per grasp (K, 5): the share of fingers that touch, the share
    of points that touch, the imbalance of the contact normals (|mean|: 0 when they cancel),
    the most opposed pair of them (min dot: -1 antipodal) and the share on the table."""
    band = RankConfig().lateral_band if band is None else band
    pts, depth, lateral, height = posed.pts, posed.depth, posed.lateral, posed.height
    K, S, n = depth.shape
    frac = closing_fractions(S)  # (S,)
    touch = ((depth > -margin) & (lateral <= band)) | (height < margin)  # (K, S, n)

    finger = finger_of_body(gripper)[gripper.surface_bodies(n, seed)]  # (n,) -1: palm
    F = int(finger.max()) + 1
    stop = np.zeros((K, n), int)  # the step at which each point's finger stops
    stopped = np.zeros((K, F), bool)
    for f in range(F):
        on = finger == f
        hit = touch[:, :, on].any(axis=2)  # (K, S)
        stopped[:, f] = hit.any(axis=1)
        stop[:, on] = np.where(stopped[:, f], hit.argmax(axis=1), S - 1)[:, None]
    k_idx, p_idx = np.arange(K)[:, None], np.arange(n)[None, :]
    at = pts[k_idx, stop, p_idx]  # (K, n, 3) each point where its finger stops
    touching = touch[k_idx, stop, p_idx]  # (K, n)
    signed = signed_depth(depth, lateral, band)[k_idx, stop, p_idx]
    nrm = normals[posed.near[k_idx, stop, p_idx]]  # (K, n, 3) outward normals at the contacts
    f_stop = np.where(finger >= 0, frac[stop], 0.0)  # (K, n)
    local = (at - palm[:, None]) @ rot  # (K, n, 3) palm frame
    points = np.concatenate(
        [
            local / (10 * CM),
            nrm @ rot,
            touching[..., None].astype(np.float64),
            f_stop[..., None],
            np.clip(signed / CM, -3, 3)[..., None],
        ],
        axis=-1,
    )

    count = touching.sum(axis=1)  # (K,)
    w = touching[..., None] * nrm  # (K, n, 3) the contacts' normals, zero elsewhere
    imbalance = np.where(count > 0, np.linalg.norm(w.sum(1), axis=1) / np.maximum(count, 1), 1)
    dots = w @ np.swapaxes(w, 1, 2)  # (K, n, n); pairs with a non-contact give 0
    pair = touching[:, :, None] & touching[:, None, :]
    opposed = np.where(pair, dots, np.inf).min(axis=(1, 2))
    opposed = np.where(count >= 2, opposed, 1.0)
    on_table = (touching & (height[k_idx, stop, p_idx] < margin)).sum(1) / np.maximum(count, 1)
    summary = np.stack(
        [stopped.mean(axis=1), count / n, imbalance, opposed, on_table], axis=1
    )  # (K, 5)
    return points, summary
