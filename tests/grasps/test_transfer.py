"""In-scene transfer: the three checks on analytic cases, re-checking stored rows, seeds."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest
from grasp_helpers import BALL, BOX, CAN, down_rotation, obj, surface_cloud

import seededgrasp.grippers as grippers
from seededgrasp.geometry import matrix_to_quat
from seededgrasp.grasps.candidates import approach_rotation
from seededgrasp.grasps.config import SynthesisConfig, TransferConfig
from seededgrasp.grasps.filter import GraspSim
from seededgrasp.grasps.synthesize import synthesize_object
from seededgrasp.grasps.transfer import (
    SceneGeometry,
    check_grasp,
    transfer_grasps,
    transfer_scene,
)
from seededgrasp.objects import ObjectSet, Part
from seededgrasp.scenes.drop import build_world
from seededgrasp.sim import SimSettings

CFG = TransferConfig()
BIG = obj("big", Part("box", (0.05, 0.05, 0.05)))
FAST = SynthesisConfig(axis_test_duration=0.3)


def _pose(pos, R=None):
    T = np.eye(4)
    T[:3, :3], T[:3, 3] = np.eye(3) if R is None else R, pos
    return T


def _palm_for(g, R, origin):
    return origin + R @ g.palm_point


def _lowest(g, R, n=1024):
    return (g.surface_points(g.closed_joints, n, 0) @ R.T)[:, 2].min()


@pytest.fixture(scope="module")
def panda():
    return grippers.load("franka_panda")


@pytest.mark.parametrize(
    "angle,ok", [(np.pi / 2, True), (0.6, True), (0.4, False), (0.0, False), (-0.8, False)]
)
def test_approach_angle_analytic(panda, angle, ok):
    a = np.array([np.cos(angle), 0.0, -np.sin(angle)])  # `angle` below horizontal
    R = approach_rotation(panda.approach_axis, a, 0.3)
    origin = np.array([0, 0, 0.5])
    c = check_grasp(
        panda,
        _palm_for(panda, R, origin),
        matrix_to_quat(R),
        panda.closed_joints,
        [],
        np.zeros((0, 4, 4)),
        cfg=CFG,
    )
    assert c.approach_angle == pytest.approx(angle, abs=1e-9)
    assert c.approach_ok is ok and c.clearance_ok and c.penetration_ok


@pytest.mark.parametrize("name", ["franka_panda", "robotiq_3finger", "allegro"])
@pytest.mark.parametrize("height,ok", [(0.003, False), (0.02, True)])
def test_table_clearance_analytic(name, height, ok):
    g = grippers.load(name)
    R = down_rotation(g)
    origin = np.array([0.0, 0.0, height - _lowest(g, R)])  # lowest surface point at `height`
    c = check_grasp(
        g,
        _palm_for(g, R, origin),
        matrix_to_quat(R),
        g.closed_joints,
        [],
        np.zeros((0, 4, 4)),
        cfg=CFG,
    )
    assert c.min_link_height == pytest.approx(height, abs=1e-9)
    assert c.clearance_ok is ok
    # the batched path finds the same height
    geo = SceneGeometry([], np.zeros((0, 4, 4)))
    pts = g.surface_points(g.closed_joints[None], 1024, 0) @ R.T + origin
    assert geo.heights(pts).min() == pytest.approx(height, abs=1e-9)


def test_penetration_hand_inside_a_box(panda):
    R = down_rotation(panda)
    box_pose = _pose([0, 0, 0.05])  # 10 cm cube on the table, top at z = 0.1
    geo = SceneGeometry([BIG], box_pose[None])
    for lowest, expect in [(0.11, 0.0), (0.095, 0.005), (0.07, 0.03)]:
        origin = np.array([0.0, 0.0, lowest - _lowest(panda, R)])
        c = check_grasp(
            panda,
            _palm_for(panda, R, origin),
            matrix_to_quat(R),
            panda.closed_joints,
            [BIG],
            box_pose[None],
            cfg=CFG,
        )
        assert c.max_penetration == pytest.approx(expect, abs=2e-3)  # sampled points
        assert c.penetration_ok is (expect <= CFG.max_penetration)
        pts = panda.surface_points(panda.closed_joints[None], 1024, 0) @ R.T + origin
        assert geo.penetration(pts)[0] == pytest.approx(c.max_penetration, abs=1e-9)


def _set(*specs):
    by_id = {s.id: s for s in specs}
    entries = {
        s.id: {"name": s.name, "description": s.description, "rgb": list(s.rgb)} for s in specs
    }
    return ObjectSet("test", list(by_id), by_id.__getitem__, entries)


def _with_top_grasp(g, spec, arrays, roll=0.4):
    """Mid-air arrays plus one closed grasp straight from above the object (its +z side)."""
    sim = GraspSim(g, spec, FAST)
    R = approach_rotation(g.approach_axis, [0, 0, -1.0], roll)
    top = spec.collision_mesh.bounds[1, 2]
    pos = np.array([0, 0, top]) - R @ g.palm_point
    t = sim.trial(pos, matrix_to_quat(R))
    assert t.passed
    row = {
        "pose": t.pose,
        "joints": t.joints,
        "axis_pass": t.axis_pass,
        "passed": True,
        "started": True,
        "closed": True,
    }
    return {k: np.concatenate([arrays[k], np.asarray(row[k])[None]]) for k in arrays}


@pytest.fixture(scope="module")
def midair():
    objs = _set(BOX, BALL, CAN)
    riq = grippers.load("robotiq_3finger")
    return objs, {
        ("franka_panda", "box"): synthesize_object("franka_panda", objs, "box", 10, 0, FAST),
        ("robotiq_3finger", "can"): _with_top_grasp(
            riq, CAN, synthesize_object("robotiq_3finger", objs, "can", 6, 0, FAST)
        ),
    }


def _scene(objs, ids, poses):
    """What transfer_scene needs from a scene, with its MuJoCo world (no settling)."""
    specs = [objs.get(i) for i in ids]
    points, labels = surface_cloud(specs, poses)
    objects = [SimpleNamespace(label=k, id=i, pose=poses[k]) for k, i in enumerate(ids)]
    quats = np.stack([matrix_to_quat(T[:3, :3]) for T in poses])

    def world(objects=None):
        return build_world(objects or objs, list(ids), poses[:, :3, 3], quats, SimSettings())

    return SimpleNamespace(
        objects=objects,
        points=points,
        labels=labels,
        table_plane=np.array([0, 0, 1.0, 0]),
        object_set=lambda: objs,
        build_world=world,
    )


@pytest.mark.parametrize("gripper,oid", [("franka_panda", "box"), ("robotiq_3finger", "can")])
def test_every_stored_grasp_passes_an_independent_recheck(midair, gripper, oid):
    objs, grasps = midair
    g = grippers.load(gripper)
    Rz = approach_rotation([0, 0, 1.0], [0, 0, 1.0], 0.7)
    poses = np.stack(
        [
            _pose([0.0, 0.0, 0.0201 if oid == "box" else 0.0501], Rz),
            _pose([0.2, 0.0, 0.0201]),
            _pose([-0.2, 0.1, 0.0351]),
        ]
    )
    ids = [oid, "box", "ball"]
    scene = _scene(objs, ids, poses)
    by_obj = {oid: grasps[(gripper, oid)]}
    out = transfer_scene(scene, gripper, by_obj, CFG)
    n = len(out["object_index"])
    passed = int(grasps[(gripper, oid)]["passed"].sum())
    instances = [k for k, i in enumerate(ids) if i == oid]  # the box may appear twice
    assert 1 <= n <= passed * len(instances)
    assert set(out["object_index"].tolist()) <= set(instances)
    specs = [objs.get(i) for i in ids]
    for r in range(n):
        c = check_grasp(
            g,
            out["palm_pos"][r],
            out["quat"][r],
            out["joints"][r],
            specs,
            poses,
            scene.table_plane,
            CFG,
            scene=scene,
            objects=objs,
        )
        assert c.ok, (r, c)
        assert c.contact_depth <= out["max_penetration"][r] + 1e-6
        assert c.approach_angle == pytest.approx(out["approach_angle"][r], abs=1e-5)
        assert c.min_link_height == pytest.approx(out["min_link_height"][r], abs=1e-5)
        assert c.max_penetration == pytest.approx(out["max_penetration"][r], abs=1e-3)
        # seeds: the 8 target-object cloud points nearest the palm centre
        seeds, k = out["seeds"][r], out["object_index"][r]
        assert seeds.shape == (CFG.seeds_per_grasp,) and (scene.labels[seeds] == k).all()
        on = np.flatnonzero(scene.labels == k)
        d = np.linalg.norm(scene.points[on] - out["palm_pos"][r], axis=1)
        np.testing.assert_allclose(
            np.sort(d)[:8],
            np.linalg.norm(scene.points[seeds] - out["palm_pos"][r], axis=1),
            atol=1e-12,
        )
    np.testing.assert_allclose(np.linalg.norm(out["quat"], axis=1), 1, atol=1e-9)


def test_grasps_from_below_and_blocked_grasps_are_dropped(midair):
    objs, grasps = midair
    arrays = grasps[("franka_panda", "box")]
    g = grippers.load("franka_panda")
    rest = _pose([0, 0, 0.0201])
    flipped = _pose([0, 0, 0.0201], np.diag([1.0, -1.0, -1.0]))  # upside down
    free = transfer_grasps(
        g, SceneGeometry([BOX], rest[None]), *surface_cloud([BOX], [rest]), {0: arrays}, CFG
    )
    # a grasp that points down on the upright box points up on the flipped one
    flip = transfer_grasps(
        g, SceneGeometry([BOX], flipped[None]), *surface_cloud([BOX], [flipped]), {0: arrays}, CFG
    )
    kept_up = set(free["midair_index"].tolist())
    kept_flipped = set(flip["midair_index"].tolist())
    assert kept_up and not (kept_up & kept_flipped)  # angle a on one is -a on the other
    assert (free["approach_angle"] >= CFG.approach_min_angle).all()
    # a big box lowered over the target blocks every grasp
    lid = _pose([0, 0, 0.09])
    geo = SceneGeometry([BOX, BIG], np.stack([rest, lid]))
    pts, labels = surface_cloud([BOX, BIG], [rest, lid])
    blocked = transfer_grasps(g, geo, pts, labels, {0: arrays}, CFG)
    assert len(blocked["object_index"]) < len(free["object_index"])


def test_empty_inputs_give_empty_arrays(panda):
    geo = SceneGeometry([BOX], _pose([0, 0, 0.02])[None])
    out = transfer_grasps(panda, geo, np.zeros((1, 3)), np.array([-1]), {}, CFG)
    assert out["seeds"].shape == (0, 8) and out["joints"].shape == (0, 2)


def test_a_neighbour_piercing_the_hand_between_check_points_is_dropped(midair):
    """The point check samples the hand surface; a neighbour's edge can pass between the
    points. The MuJoCo contact check (the lift test's own) catches it."""
    objs, grasps = midair
    g = grippers.load("franka_panda")
    arrays = grasps[("franka_panda", "box")]
    rest = _pose([0.0, 0.0, 0.0201])
    alone = _scene(objs, ["box"], rest[None])
    free = transfer_scene(alone, "franka_panda", {"box": arrays}, CFG)
    assert len(free["object_index"]) >= 1
    # a ball centred on the first kept grasp's palm point: deep inside the hand's volume
    palm = free["palm_pos"][0]
    poses = np.stack([rest, _pose(palm + np.array([0.0, 0.0, 0.03]))])
    scene = _scene(objs, ["box", "ball"], poses)
    few = 4  # so few surface points that the point check alone misses the ball
    points_only = transfer_grasps(
        g,
        SceneGeometry([objs.get("box"), objs.get("ball")], poses),
        scene.points,
        scene.labels,
        {0: arrays},
        CFG,
        n_points=few,
    )
    both = transfer_scene(scene, "franka_panda", {"box": arrays}, CFG, n_points=few)
    missed = set(points_only["midair_index"].tolist()) - set(both["midair_index"].tolist())
    assert free["midair_index"][0] in missed
    for r in range(len(both["object_index"])):
        c = check_grasp(
            g,
            both["palm_pos"][r],
            both["quat"][r],
            both["joints"][r],
            [objs.get("box"), objs.get("ball")],
            poses,
            cfg=CFG,
            scene=scene,
            objects=objs,
        )
        assert c.contact_depth <= CFG.max_penetration
