"""Closing contacts against a known truth: the Panda closed on a box between its fingers
stops where the box's faces are, with two opposed contacts; with nothing between them it
closes all the way and touches nothing."""

from __future__ import annotations

import numpy as np
import pytest
import trimesh

from seededgrasp.grippers import load
from seededgrasp.model.verifier import CONTACT_FEATURES, CONTACT_SUMMARY
from seededgrasp.predict.contacts import closing_contacts, finger_of_body, pose_hand
from seededgrasp.predict.rank import nearest_surface, world_surface
from seededgrasp.predict.view import Poses, SceneView

FAR_TABLE = np.array([0.0, 0.0, 1.0, 1.0])  # z = -1: never touched


def _box_cloud(half_width: float, centre=(0.0, 0.0, 0.03), n: int = 4000):
    """A dense cloud (points, outward normals) on a box 3 x 2*half_width x 3 cm."""
    box = trimesh.creation.box(extents=(0.03, 2 * half_width, 0.03))
    pts, faces = trimesh.sample.sample_surface(box, n, seed=0)
    return np.asarray(pts) + centre, box.face_normals[faces]


def _panda_at_origin():
    """The Panda open, its palm point at the origin, the world axes its palm frame's."""
    hand = load("franka_panda")
    return hand, np.zeros((1, 3)), np.eye(3)[None], hand.open_joints[None]


def test_every_link_belongs_to_one_finger_and_the_palm_to_none():
    assert finger_of_body(load("franka_panda")).tolist() == [-1, 0, 1]
    assert finger_of_body(load("robotiq_3finger")).tolist() == [-1, *[0] * 3, *[1] * 4, *[2] * 4]
    allegro = finger_of_body(load("allegro"))
    assert allegro[0] == -1 and sorted(set(allegro[1:])) == [0, 1, 2, 3]
    assert all((allegro == f).sum() == 4 for f in range(4))  # four links per finger


@pytest.mark.parametrize(("half_width", "stop"), [(0.02, 0.5), (0.01, 0.75)])
def test_the_fingers_stop_at_the_faces_of_a_box_between_them(half_width, stop):
    """Open, the Panda's inner faces are 4 cm from its centre; closing moves them in
    linearly, so they are within 3 mm of a face at ``half_width`` from the first eighth
    at or past 1 - (half_width + 3 mm) / 4 cm."""
    hand, palm, rot, joints = _panda_at_origin()
    cloud, normals = _box_cloud(half_width)
    points, summary = closing_contacts(
        hand, Poses(palm, rot, joints), SceneView(cloud, normals, FAR_TABLE), 256, seed=0, steps=8
    )
    assert points.shape == (1, 256, CONTACT_FEATURES) and summary.shape == (1, CONTACT_SUMMARY)
    finger = finger_of_body(hand)[hand.surface_bodies(256, 0)]
    np.testing.assert_allclose(points[0, finger >= 0, 7], stop)  # both fingers stop there
    touching = points[0, :, 6] > 0
    for f in (0, 1):
        assert touching[finger == f].sum() >= 3  # each finger touches its face
    assert not touching[finger < 0].any()  # the palm stays off the box
    # the contacts are on the box's two y faces (a few at its edges): normals along +-y
    assert np.mean(np.abs(points[0, touching, 4]) > 0.99) >= 0.8
    shares, frac, imbalance, opposed, on_table = summary[0]
    assert shares == 1.0 and 0 < frac < 0.5
    assert opposed == pytest.approx(-1.0) and imbalance < 0.5 and on_table == 0.0


def test_nothing_between_the_fingers_closes_them_all_the_way_and_touches_nothing():
    hand, palm, rot, joints = _panda_at_origin()
    cloud, normals = _box_cloud(0.02, centre=(0.0, 0.3, 0.02))  # 30 cm to the side
    points, summary = closing_contacts(
        hand, Poses(palm, rot, joints), SceneView(cloud, normals, FAR_TABLE), 128, seed=0
    )
    finger = finger_of_body(hand)[hand.surface_bodies(128, 0)]
    np.testing.assert_allclose(points[0, finger >= 0, 7], 1.0)
    assert not (points[0, :, 6] > 0).any()
    np.testing.assert_allclose(summary[0], [0.0, 0.0, 1.0, 1.0, 0.0])


def test_a_table_just_under_the_fingers_stops_them_and_counts_as_table_contact():
    """The fingers' lowest points are 7 mm below the palm point; a table 2 mm under them
    is touched at once, so the fingers stop at the first step."""
    hand, palm, rot, joints = _panda_at_origin()
    cloud, normals = _box_cloud(0.02, centre=(0.0, 0.3, 0.02))
    table = np.array([0.0, 0.0, 1.0, 0.009])  # z = -9 mm
    points, summary = closing_contacts(
        hand, Poses(palm, rot, joints), SceneView(cloud, normals, table), 256, 0
    )
    finger = finger_of_body(hand)[hand.surface_bodies(256, 0)]
    np.testing.assert_allclose(points[0, finger >= 0, 7], 1 / 8)
    assert summary[0, 0] == 1.0 and summary[0, 4] == 1.0  # every contact is on the table


@pytest.mark.parametrize("name", ["franka_panda", "robotiq_3finger", "allegro"])
def test_posing_looks_up_unmoved_points_once_and_gives_what_looking_up_every_point_does(name):
    """pose_hand against the slow reference: every posed point's nearest cloud point looked
    up; equal to the bit, over grasps whose closing moves some fingers and not the palm."""
    hand = load(name)
    rng = np.random.default_rng(3)
    cloud, normals = _box_cloud(0.02)
    view = SceneView(cloud, normals, FAR_TABLE)
    K = 4
    palm = rng.normal(0, 0.02, (K, 3)) + [0, 0, 0.03]
    rot = np.linalg.qr(rng.normal(size=(K, 3, 3)))[0]
    q = hand.closing_path(np.repeat(hand.open_joints[None], K, 0), [0.0, 0.5, 1.0])  # (K, 3, J)
    posed = pose_hand(hand, palm, rot, q, view, 64, seed=7)
    pts = world_surface(
        hand, np.repeat(palm, 3, 0), np.repeat(rot, 3, 0), q.reshape(3 * K, -1), 64, 7
    )
    near, off, depth, lateral = nearest_surface(pts.reshape(-1, 3), cloud, normals, view.tree)
    np.testing.assert_array_equal(posed.pts.reshape(-1, 3), pts.reshape(-1, 3))
    np.testing.assert_array_equal(posed.near.ravel(), near)
    np.testing.assert_array_equal(posed.off.reshape(-1, 3), off)
    np.testing.assert_array_equal(posed.depth.ravel(), depth)
    np.testing.assert_array_equal(posed.lateral.ravel(), lateral)
    moved = ~np.all(posed.pts == posed.pts[:, :1], axis=-1)[:, 1:]
    assert 0 < moved.mean() < 1  # some points are looked up once, some at every set
