"""Convex pieces: exact depths against analytic truths, hull planes, ray exits."""

from __future__ import annotations

import numpy as np
import pytest
from grasp_helpers import obj

from seededgrasp.grasps.convex import ConvexSet, hull_planes
from seededgrasp.objects import Part

QX90 = (np.cos(np.pi / 4), np.sin(np.pi / 4), 0.0, 0.0)  # 90 deg about x: part z -> object -y


def test_primitive_depths_are_analytic():
    rng = np.random.default_rng(0)
    pts = rng.uniform(-0.08, 0.08, (2000, 3))
    cases = {
        "sphere": (
            Part("sphere", (0.05,), (0.01, 0, 0)),
            lambda p: 0.05 - np.linalg.norm(p - [0.01, 0, 0], axis=1),
        ),
        "box": (
            Part("box", (0.02, 0.03, 0.04)),
            lambda p: np.min([0.02, 0.03, 0.04] - np.abs(p), axis=1),
        ),
        "cylinder": (
            Part("cylinder", (0.03, 0.05), quat=QX90),  # axis along object y
            lambda p: np.minimum(0.03 - np.hypot(p[:, 0], p[:, 2]), 0.05 - np.abs(p[:, 1])),
        ),
        "capsule": (
            Part("capsule", (0.02, 0.04)),
            lambda p: (
                0.02
                - np.linalg.norm(
                    p - np.stack([0 * p[:, 0], 0 * p[:, 0], np.clip(p[:, 2], -0.04, 0.04)], 1),
                    axis=1,
                )
            ),
        ),
    }
    for name, (part, truth) in cases.items():
        cs = ConvexSet(obj(name, part))
        np.testing.assert_allclose(
            cs.depth(pts), np.maximum(truth(pts), 0), atol=1e-12, err_msg=name
        )


def test_mesh_hull_depth_matches_the_box_it_came_from():
    box = Part("box", (0.02, 0.03, 0.04), (0.01, -0.02, 0.0), (0.9, 0.1, 0.3, 0.2))
    m = box.to_trimesh()
    mesh = Part("mesh", vertices=np.asarray(m.vertices), faces=np.asarray(m.faces))
    pts = np.random.default_rng(1).uniform(-0.07, 0.07, (3000, 3))
    np.testing.assert_allclose(
        ConvexSet(obj("m", mesh)).depth(pts), ConvexSet(obj("b", box)).depth(pts), atol=1e-9
    )
    assert len(hull_planes(m.vertices)) == 6  # the 12 triangles collapse to 6 planes


def test_union_depth_is_the_deepest_piece():
    two = obj("two", Part("box", (0.02, 0.02, 0.02)), Part("box", (0.02, 0.02, 0.02), (0.03, 0, 0)))
    d = ConvexSet(two).depth(np.array([[0.0, 0, 0], [0.03, 0, 0], [0.015, 0, 0], [0.2, 0, 0]]))
    # at x = 0.015 each piece says 5 mm (the union's true depth is 20 mm: a documented
    # lower bound where pieces overlap)
    np.testing.assert_allclose(d, [0.02, 0.02, 0.005, 0.0], atol=1e-12)


def test_ray_exit_through_boxes():
    single = ConvexSet(obj("b", Part("box", (0.02, 0.03, 0.04))))
    t, n = single.ray_exit(np.array([-0.02, 0.01, 0.0]), np.array([1.0, 0, 0]))
    assert t == pytest.approx(0.04) and np.allclose(n, [1, 0, 0])
    # two overlapping boxes: the exit is at the far end of the union
    two = ConvexSet(
        obj("two", Part("box", (0.02, 0.02, 0.02)), Part("box", (0.02, 0.02, 0.02), (0.03, 0, 0)))
    )
    t, n = two.ray_exit(np.array([-0.02, 0.0, 0.0]), np.array([1.0, 0, 0]))
    assert t == pytest.approx(0.07) and np.allclose(n, [1, 0, 0])
    # a gap between pieces ends the run at the first piece
    gap = ConvexSet(
        obj("gap", Part("box", (0.01, 0.02, 0.02)), Part("box", (0.01, 0.02, 0.02), (0.05, 0, 0)))
    )
    t, _ = gap.ray_exit(np.array([-0.01, 0.0, 0.0]), np.array([1.0, 0, 0]))
    assert t == pytest.approx(0.02)
    # a ray that starts away from the object finds no exit
    assert single.ray_exit(np.array([-0.1, 0, 0]), np.array([1.0, 0, 0])) is None
