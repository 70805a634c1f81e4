"""The scene view and the poses every grasp check takes: shapes, defaults and errors."""

import numpy as np
import pytest

from seededgrasp.errors import SeededGraspError
from seededgrasp.predict.view import Poses, SceneView, scene_table_plane


def test_a_view_builds_its_tree_once_and_defaults_to_the_z0_table():
    cloud = np.random.default_rng(0).random((50, 3)).astype(np.float32)
    view = SceneView(cloud, np.tile([0, 0, 1], (50, 1)))
    assert view.cloud.dtype == np.float64 and view.normals.dtype == np.float64
    assert view.plane.tolist() == [0.0, 0.0, 1.0, 0.0]
    _, i = view.tree.query(cloud[7])
    assert i == 7  # the tree is of this cloud
    again = SceneView(view.cloud, view.normals, view.plane, view.tree)
    assert again.tree is view.tree  # a given tree is kept, not rebuilt


def test_a_scene_without_a_table_plane_gets_the_z0_one():
    class Bare:
        points = np.zeros((3, 3))
        normals = np.tile([0.0, 0.0, 1.0], (3, 1))

    assert scene_table_plane(Bare()).tolist() == [0.0, 0.0, 1.0, 0.0]
    Bare.table_plane = [0.0, 0.0, 2.0, -0.2]  # z = 0.1, any scale
    assert SceneView.of(Bare()).plane.tolist() == [0.0, 0.0, 2.0, -0.2]


@pytest.mark.parametrize(
    ("cloud", "normals", "plane", "match"),
    [
        (np.zeros((4, 2)), np.zeros((4, 2)), None, r"cloud must be \(N, 3\)"),
        (np.zeros((0, 3)), np.zeros((0, 3)), None, r"N >= 1"),
        (np.zeros((4, 3)), np.zeros((3, 3)), None, r"normals must be \(4, 3\)"),
        (np.zeros((4, 3)), np.zeros((4, 3)), [0, 0, 0, 1], r"\(a, b, c\) != 0"),
        (np.zeros((4, 3)), np.zeros((4, 3)), [0, 0, 1], r"table plane must be \[a, b, c, d\]"),
    ],
)
def test_a_malformed_view_is_refused_in_one_line(cloud, normals, plane, match):
    kw = {} if plane is None else {"plane": plane}
    with pytest.raises(SeededGraspError, match=match):
        SceneView(cloud, normals, **kw)


def test_poses_batch_one_pose_and_take_keeps_the_order():
    one = Poses([0.1, 0.2, 0.3], np.eye(3), [0.01, 0.02])
    assert one.palm.shape == (1, 3) and one.rot.shape == (1, 3, 3) and one.joints.shape == (1, 2)
    rng = np.random.default_rng(1)
    p = Poses(rng.random((5, 3)), np.repeat(np.eye(3)[None], 5, 0), rng.random((5, 4)))
    sub = p.take(np.array([3, 0]))
    assert len(p) == 5 and len(sub) == 2
    np.testing.assert_array_equal(sub.palm, p.palm[[3, 0]])
    np.testing.assert_array_equal(sub.joints, p.joints[[3, 0]])
    none = p.take(np.zeros(5, bool))
    assert len(none) == 0 and none.joints.shape == (0, 4)


def test_poses_that_do_not_line_up_are_refused():
    with pytest.raises(SeededGraspError, match=r"K = 2 palms, got rotations \(3, 3\)"):
        Poses(np.zeros((2, 3)), np.eye(3), np.zeros((2, 2)))
    with pytest.raises(SeededGraspError, match=r"joints \(3,\)"):
        Poses(np.zeros((2, 3)), np.zeros((2, 3, 3)), np.zeros(3))
