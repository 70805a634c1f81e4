"""Refinement against the cloud and the table: analytic cases with a flat box top."""

import numpy as np
import pytest

import seededgrasp.grippers as grippers
from seededgrasp.predict.rank import cloud_penetration, world_surface
from seededgrasp.predict.refine import RefineConfig, refine_grasps
from seededgrasp.predict.view import Poses, SceneView
from seededgrasp.representation.vector import align_rotation


def _top_down(hand):
    """World-from-hand rotation with the approach axis pointing down (-z)."""
    frame = np.diag([1.0, -1.0, -1.0])  # approach frame: z down
    return frame @ align_rotation(hand.approach_axis).T


@pytest.fixture(scope="module")
def panda():
    return grippers.load("franka_panda")


def _box_top(h: float, n: int = 40):
    """A dense square of cloud points at height h (normals up) plus the table."""
    u = np.linspace(-0.15, 0.15, n)
    xx, yy = np.meshgrid(u, u)
    top = np.c_[xx.ravel(), yy.ravel(), np.full(xx.size, h)]
    return top, np.tile([0.0, 0.0, 1.0], (len(top), 1))


def test_a_hand_inside_the_cloud_is_backed_off_to_just_free(panda):
    cloud, normals = _box_top(0.10)
    rot = _top_down(panda)[None]
    q = panda.open_joints[None]
    # the lowest hand point sits `sink` below the box top
    low = world_surface(panda, np.zeros((1, 3)), rot, q, 128, 0)[0, :, 2].min()
    sink = 0.012
    palm = np.array([[0.0, 0.0, 0.10 - low - sink]])
    cfg = RefineConfig(open_fraction=0.0, step=0.001, max_backoff=0.04)
    r = refine_grasps(panda, Poses(palm, rot, q), SceneView(cloud, normals), cfg)
    assert r.refined[0]
    # free needs the lowest point within max_penetration (4 mm) of the top: >= 8 mm back
    assert 0.008 - 1e-9 <= r.backoff[0] <= 0.008 + cfg.step + 1e-9
    np.testing.assert_allclose(r.poses.palm[0, :2], 0.0, atol=1e-9)  # straight up the approach
    pts = world_surface(panda, r.poses.palm, r.poses.rot, r.poses.joints, 128, 0)
    assert cloud_penetration(pts, cloud, normals, 0.01)[0] <= cfg.max_penetration + 1e-9


def test_a_free_grasp_is_kept_and_a_hopeless_one_is_flagged(panda):
    cloud, normals = _box_top(0.10)
    rot = np.repeat(_top_down(panda)[None], 2, axis=0)
    q = np.repeat(panda.open_joints[None], 2, axis=0)
    low = world_surface(panda, np.zeros((1, 3)), rot[:1], q[:1], 128, 0)[0, :, 2].min()
    palm = np.array([[0.0, 0.0, 0.11 - low], [0.0, 0.0, 0.10 - low - 0.2]])  # free; 20 cm deep
    r = refine_grasps(
        panda, Poses(palm, rot, q), SceneView(cloud, normals), RefineConfig(open_fraction=0.0)
    )
    assert r.refined.tolist() == [True, False]
    assert r.backoff[0] == 0.0
    np.testing.assert_allclose(r.poses.palm, palm)  # both unchanged


def test_the_pre_shape_opens_toward_the_open_joints(panda):
    cloud, normals = _box_top(0.0, 4)  # far below: every pose is free
    q = np.asarray(panda.joint_limits)[:, 0][None]  # fully closed
    rot = _top_down(panda)[None]
    palm = np.array([[0.0, 0.0, 0.5]])
    r = refine_grasps(
        panda, Poses(palm, rot, q), SceneView(cloud, normals), RefineConfig(open_fraction=0.5)
    )
    np.testing.assert_allclose(r.poses.joints[0], q[0] + 0.5 * (panda.open_joints - q[0]))


def test_sliding_the_posed_surface_equals_posing_it_at_every_offset():
    """The fast path (surface posed once, translated along the approach) against the slow
    reference (forward kinematics at every candidate pose) on random hands and clouds."""
    from scipy.spatial.transform import Rotation

    hand = grippers.load("allegro")
    rng = np.random.default_rng(4)
    K, cfg = 24, RefineConfig(points=64, max_backoff=0.02, step=0.005)
    tilt = Rotation.from_rotvec(rng.normal(0, 0.3, (K, 3)))  # within ~30 degrees
    rot = tilt.as_matrix() @ _top_down(hand)
    lo, hi = hand.joint_limits.T
    q = lo + rng.random((K, hand.num_joints)) * (hi - lo)
    cloud, normals = _box_top(0.10)
    low = world_surface(hand, np.zeros((K, 3)), rot, q, cfg.points, 0)[:, :, 2].min(axis=1)
    sink = rng.uniform(-0.01, 0.03, K)  # lowest hand point this far below the box top
    sink[:3] = 0.2  # hopeless: 20 cm deep
    palm = np.c_[rng.normal(0, 0.02, (K, 2)), 0.10 - low - sink]
    plane = np.array([0.0, 0.0, 1.0, 0.0])
    got = refine_grasps(hand, Poses(palm, rot, q), SceneView(cloud, normals, plane), cfg)
    qq = np.clip(q + cfg.open_fraction * (hand.open_joints - q), lo, hi)
    offsets = np.arange(0.0, cfg.max_backoff + 1e-9, cfg.step)
    approach = rot @ hand.approach_axis
    outcomes = set()
    for k in range(K):
        free = []
        for d in offsets:
            p = palm[k] - d * approach[k]
            pts = world_surface(hand, p[None], rot[k][None], qq[k][None], cfg.points, 0)
            pen = cloud_penetration(pts, cloud, normals, 0.01)[0]
            free.append(pen <= cfg.max_penetration and pts[0, :, 2].min() >= cfg.table_clearance)
        if any(free):
            d = offsets[int(np.argmax(free))]
            outcomes.add("at 0" if d == 0 else "backed off")
            assert got.refined[k] and got.backoff[k] == pytest.approx(d)
            np.testing.assert_allclose(got.poses.palm[k], palm[k] - d * approach[k], atol=1e-12)
        else:
            outcomes.add("nowhere free")
            assert not got.refined[k]
    # every branch of the search (free at once, after backing off, never) was exercised
    assert outcomes == {"at 0", "backed off", "nowhere free"}, outcomes
