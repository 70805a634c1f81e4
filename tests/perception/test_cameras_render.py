"""Cameras and rendering against known geometry: a box and a sphere at known places."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from seededgrasp.labels import IGNORE, TABLE
from seededgrasp.perception.cameras import CameraLayout, add_cameras, cameras_from_model
from seededgrasp.perception.fusion import SceneCloudConfig, fuse, scene_cloud
from seededgrasp.perception.render import SceneRenderer
from seededgrasp.sim import new_world

BOX_HALF = (0.04, 0.03, 0.05)  # a 8 x 6 x 10 cm box resting on the table
BOX_POS = (0.05, -0.03)
SPHERE_R = 0.04
SPHERE_C = (-0.08, 0.06, 0.04)


def _world():
    spec = new_world()
    spec.worldbody.add_geom(
        name="box",
        type=mujoco.mjtGeom.mjGEOM_BOX,
        size=list(BOX_HALF),
        pos=[*BOX_POS, BOX_HALF[2]],
        rgba=[1, 0, 0, 1],
        group=1,
    )
    spec.worldbody.add_geom(
        name="ball",
        type=mujoco.mjtGeom.mjGEOM_SPHERE,
        size=[SPHERE_R, 0, 0],
        pos=list(SPHERE_C),
        rgba=[0, 1, 0, 1],
        group=1,
    )
    add_cameras(spec, CameraLayout())
    model = spec.compile()
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    labels = np.full(model.ngeom, IGNORE, np.int16)
    for name, lab in (("table", TABLE), ("box", 0), ("ball", 1)):
        labels[mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, name)] = lab
    return model, data, labels


@pytest.fixture(scope="module")
def rendered():
    model, data, labels = _world()
    cams = cameras_from_model(model, data)
    with SceneRenderer(model) as r:
        frames = [r.render(data, f"cam_{c.name}") for c in cams]
    return model, cams, frames, labels


def test_project_unproject_round_trip(rendered):
    _, cams, _, _ = rendered
    rng = np.random.default_rng(0)
    pts = rng.uniform([-0.2, -0.2, 0.0], [0.2, 0.2, 0.2], size=(50, 3))
    for cam in cams:
        rc, z = cam.project(pts)
        back = cam.unproject(rc[:, 0], rc[:, 1], z)
        np.testing.assert_allclose(back, pts, atol=1e-9)


def test_images_shapes_and_background_masked(rendered):
    _, cams, frames, _ = rendered
    for cam, f in zip(cams, frames, strict=True):
        assert f.rgb.shape == (cam.height, cam.width, 3) and f.rgb.dtype == np.uint8
        assert f.depth.shape == (cam.height, cam.width) and f.depth.dtype == np.float32
        assert np.isfinite(f.depth).all()
        # background pixels (no geom) carry no depth; hit pixels are within the scene
        assert (f.depth[f.geom < 0] == 0).all()
        assert 0.3 < f.depth[f.geom >= 0].max() < 2.0
    # the side views see sky above the table, the BEV sees only table and objects
    assert all((f.geom < 0).any() for f in frames[:4])


def test_depth_matches_projection_of_known_point(rendered):
    """The BEV depth over the box top is the camera height minus the box height."""
    _, cams, frames, labels = rendered
    bev, frame = cams[4], frames[4]
    top = np.array([[BOX_POS[0], BOX_POS[1], 2 * BOX_HALF[2]]])
    rc, z = bev.project(top)
    row, col = np.round(rc[0]).astype(int)
    assert labels[frame.geom[row, col]] == 0
    assert frame.depth[row, col] == pytest.approx(z[0], abs=1e-3)


def test_box_top_face_at_known_height(rendered):
    _, cams, frames, labels = rendered
    pts, labs, _ = fuse(frames[:4], cams[:4], labels)
    box = pts[labs == 0]
    assert len(box) > 500
    assert box[:, 2].max() == pytest.approx(2 * BOX_HALF[2], abs=1.5e-3)
    # every box point lies on/in the box (rendered depth is exact to ~1 mm)
    lo = np.array([BOX_POS[0] - BOX_HALF[0], BOX_POS[1] - BOX_HALF[1], 0.0]) - 1.5e-3
    hi = np.array([BOX_POS[0] + BOX_HALF[0], BOX_POS[1] + BOX_HALF[1], 2 * BOX_HALF[2]]) + 1.5e-3
    assert ((box >= lo) & (box <= hi)).all()
    table = pts[labs == TABLE]
    assert np.abs(table[:, 2]).max() < 2.5e-3


def test_sampled_cloud_normals_sphere_and_box(rendered):
    _, cams, frames, labels = rendered
    cfg = SceneCloudConfig(num_points=1024)
    cloud = scene_cloud(frames[:4], cams[:4], labels, cfg, seed=0)
    assert cloud.points.shape == (1024, 3) and cloud.normals.shape == (1024, 3)
    np.testing.assert_allclose(np.linalg.norm(cloud.normals, axis=1), 1.0, atol=1e-5)
    ball = cloud.labels == 1
    radial = cloud.points[ball] - np.array(SPHERE_C)
    assert np.linalg.norm(radial, axis=1) == pytest.approx(SPHERE_R, abs=2e-3)
    cosines = np.einsum(
        "ij,ij->i", cloud.normals[ball], radial / np.linalg.norm(radial, axis=1)[:, None]
    )
    assert (cosines > 0).all()  # outward, away from the interior
    assert np.median(cosines) > 0.98
    # box top-face points away from the edges (the PCA neighbourhood spans ~1 cm) have
    # normals straight up; so do table points
    inner = np.all(np.abs(cloud.points[:, :2] - BOX_POS) < np.array(BOX_HALF[:2]) - 0.012, axis=1)
    top = (cloud.labels == 0) & (cloud.points[:, 2] > 2 * BOX_HALF[2] - 1e-3) & inner
    assert top.sum() > 10
    assert (cloud.normals[top, 2] > 0.98).all()
    table = cloud.labels == TABLE
    assert (cloud.normals[table, 2] > 0.99).mean() > 0.95
    # curvature: the sphere is curved, the flat table is not
    assert np.median(cloud.curvature[ball]) > 5 * np.median(cloud.curvature[table]) + 1e-6
