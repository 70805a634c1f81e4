"""The in-memory split and its batches: against the source, the numpy path and geometry."""

import dataclasses

import numpy as np
import pytest
import torch
from scipy.spatial.transform import Rotation
from train_tiny_setup import TINY_DATA, tiny_config

from seededgrasp.model.run_config import AugmentConfig
from seededgrasp.representation.vector import (
    canonical_grasp,
    pose_to_vector,
    vector_to_pose,
)
from seededgrasp.train.loop import build, train
from seededgrasp.train.loss import batch_loss
from seededgrasp.train.synthetic import SyntheticSource
from seededgrasp.train.tensor_batch import BatchMaker, canonical_frame, euler_xyz, seed_targets
from seededgrasp.train.tensors import load_split


@pytest.fixture(scope="module")
def setup():
    cfg = tiny_config()
    net, specs, norm = build(cfg)
    source = SyntheticSource("train", seed=0, cfg=TINY_DATA)
    data = load_split(source, specs, cfg.model.grippers, cfg.model.knn)
    return cfg, net, specs, norm, source, data


def test_split_leaves_out_the_grippers_the_model_does_not_serve_and_says_so(setup):
    cfg, _, specs, _, source, _ = setup
    with pytest.warns(UserWarning, match="robotiq_3finger, which the model does not serve"):
        data = load_split(source, specs, ("allegro", "franka_panda"), cfg.model.knn)
    assert set(data.grippers) == {"allegro", "franka_panda"}


def _decode(batch, norm, data, specs, b, m, M):
    """Raw (palm, rotation, joints) of target m of condition b, in the batch's frame."""
    g = data.grippers[int(batch["gripper_id"][b])]
    x1 = batch["x1"][b * M + m].double().numpy()
    raw = norm.denormalize(x1, g)
    seed = batch["scene_xyz"][b, batch["seed_index"][b]].double().numpy()
    return vector_to_pose(raw, seed, specs[g])


def test_split_holds_every_grasp_of_the_source(setup):
    cfg, _, specs, _, source, data = setup
    total = sum(
        len(source.grasps(g, s, o))
        for g in source.grippers()
        for s in source.scenes(g)
        for o in source.objects(g, s)
    )
    assert data.rows == total
    assert sum(data.counts().values()) == total
    assert data.knn.shape == (len(data.scene_ids), TINY_DATA.points, cfg.model.knn)
    # the k-NN graph: each point is its own nearest neighbour, and the k-th is no closer
    # than any point left out
    xyz = data.xyz[0]
    d = torch.cdist(xyz, xyz)
    nbr = data.knn[0].long()
    assert (d.gather(1, nbr).amax(1) <= d.sort(1).values[:, cfg.model.knn - 1] + 1e-6).all()
    # a group's rows are that (gripper, scene, object)'s grasps, in order
    q = 5
    g = data.grippers[int(data.group_gripper[q])]
    scene = data.scene_ids[int(data.group_scene[q])]
    groups = [
        k
        for k in range(len(data.group_start))
        if int(data.group_gripper[k]) == int(data.group_gripper[q])
        and int(data.group_scene[k]) == int(data.group_scene[q])
    ]
    obj = source.objects(g, scene)[groups.index(q)]
    block = source.grasps(g, scene, obj)
    a, n = int(data.group_start[q]), int(data.group_len[q])
    np.testing.assert_allclose(data.palm[a : a + n].numpy(), block.palm_positions, atol=1e-6)
    np.testing.assert_array_equal(data.seeds[a : a + n].numpy(), block.seed_indices)
    palm, rot, joints = vector_to_pose(
        np.c_[data.palm[a : a + n], data.euler[a : a + n], data.joints[a : a + n]].astype(float),
        np.zeros(3),
        specs[g],
    )
    np.testing.assert_allclose(rot, block.hand_rotations, atol=1e-5)
    np.testing.assert_allclose(joints, block.joints, atol=1e-6)


def test_torch_canonical_start_equals_the_numpy_one(setup):
    spec = setup[2]["allegro"]
    rng = np.random.default_rng(1)
    n = rng.normal(size=(200, 3))
    n[:4] = [[1, 0, 0.01], [-1, 0.05, 0], [0, 0, 1], [0.95, 0.3, 0.1]]  # near world x: y ref
    n /= np.linalg.norm(n, axis=1, keepdims=True)
    ref = np.stack(
        [pose_to_vector(*canonical_grasp(np.zeros(3), v, spec, 0.06), np.zeros(3), spec) for v in n]
    )
    got = euler_xyz(canonical_frame(torch.tensor(n))).numpy()
    np.testing.assert_allclose(got, ref[:, 3:6], atol=1e-9)
    mats = Rotation.random(50, random_state=2).as_matrix()
    np.testing.assert_allclose(
        euler_xyz(torch.tensor(mats)).numpy(), Rotation.from_matrix(mats).as_euler("xyz"), atol=1e-9
    )


def test_targets_are_ground_truth_grasps_near_the_seed(setup):
    cfg, _, specs, norm, _, data = setup
    B, M, radius = 6, 5, 0.004
    maker = BatchMaker(data, specs, norm, cfg.flow, None, radius)
    batch = maker.draw(B, M, np.random.default_rng(3))
    rows = batch["target_rows"].reshape(B, M)
    for b in range(B):
        seed = batch["scene_xyz"][b, batch["seed_index"][b]]
        for m in range(M):
            r = int(rows[b, m])
            # unaugmented: the decoded target is exactly that stored grasp ...
            palm, rot, joints = _decode(batch, norm, data, specs, b, m, M)
            np.testing.assert_allclose(palm, data.palm[r].numpy(), atol=1e-5)
            g = data.grippers[int(batch["gripper_id"][b])]
            assert int(batch["target_gripper_id"][b * M + m]) == int(batch["gripper_id"][b])
            ref = vector_to_pose(
                np.r_[data.palm[r], data.euler[r], data.joints[r]].astype(float),
                np.zeros(3),
                specs[g],
            )
            np.testing.assert_allclose(rot, ref[1], atol=1e-5)
            np.testing.assert_allclose(joints, ref[2], atol=1e-6)
            # ... of the same scene, with a ground-truth seed within the radius
            seeds = batch["scene_xyz"][b, data.seeds[r]]  # (8, 3)
            assert (seeds - seed).norm(dim=-1).min() <= radius + 1e-6
    # the start is the canonical grasp at the seed (no noise)
    nz = BatchMaker(data, specs, norm, dataclasses.replace(cfg.flow, x0_noise=0.0), None, radius)
    batch = nz.draw(2, 3, np.random.default_rng(3))
    g = data.grippers[int(batch["gripper_id"][0])]
    seed_i = int(batch["seed_index"][0])
    p = batch["scene_xyz"][0, seed_i].double().numpy()
    n = batch["scene_normals"][0, seed_i].double().numpy()
    want = norm.normalize(
        pose_to_vector(*canonical_grasp(p, n, specs[g], cfg.flow.standoff), p, specs[g]), g
    )
    for m in range(3):
        np.testing.assert_allclose(batch["x0"][m].numpy(), want, atol=1e-5)


def test_seed_targets_is_the_radius_rule_on_any_of_the_eight_seeds():
    # two conditions x three grasps x 8 seed points; a grasp is a target when ANY of its
    # seed points is within the radius (5 mm) of the condition's seed point
    seed = torch.tensor([[0.0, 0.0, 0.0], [1.0, 0.0, 0.0]])  # (2, 3)
    pts = torch.full((2, 3, 8, 3), 9.0)  # every seed point far away
    pts[0, 0, 5] = torch.tensor([0.004, 0.0, 0.0])  # 4 mm: in
    pts[0, 1, 0] = torch.tensor([0.0, 0.006, 0.0])  # 6 mm: out
    pts[0, 2, 7] = torch.tensor([0.0, 0.0, 0.005])  # on the radius: in
    pts[1, 1, 3] = torch.tensor([1.003, 0.0, 0.0])  # 3 mm from the second seed: in
    want = torch.tensor([[True, False, True], [False, True, False]])
    assert torch.equal(seed_targets(pts, seed, 0.005), want)
    assert not seed_targets(pts, seed, 0.0).any()  # radius 0: only an exact seed
    assert torch.equal(seed_targets(pts[0], seed[0], 0.005), want[0])  # no batch dim


def test_augmentation_moves_grasps_with_the_cloud(setup):
    cfg, _, specs, norm, _, data = setup
    aug = AugmentConfig(point_noise=0.0)
    B, M = 5, 4
    plain = BatchMaker(data, specs, norm, cfg.flow, None, 0.005)
    moved = BatchMaker(data, specs, norm, cfg.flow, aug, 0.005)
    a = plain.draw(B, M, np.random.default_rng(7))
    b = moved.draw(B, M, np.random.default_rng(7))  # same conditions and targets
    torch.testing.assert_close(a["target_rows"], b["target_rows"])
    for i in range(B):
        # one rigid motion of the plane: find it from the clouds, apply it to the grasps
        p, q = a["scene_xyz"][i].double().numpy(), b["scene_xyz"][i].double().numpy()
        rot, _ = Rotation.align_vectors(q - q.mean(0), p - p.mean(0))
        r = rot.as_matrix()
        assert abs(r[2, 2] - 1) < 1e-6  # a yaw
        for m in range(M):
            pa, ra, ja = _decode(a, norm, data, specs, i, m, M)
            pb, rb, jb = _decode(b, norm, data, specs, i, m, M)
            np.testing.assert_allclose(pb - q.mean(0), r @ (pa - p.mean(0)), atol=1e-4)
            np.testing.assert_allclose(rb, r @ ra, atol=1e-4)
            np.testing.assert_allclose(jb, ja, atol=1e-6)


def test_batches_are_a_function_of_the_rng(setup):
    cfg, _, specs, norm, _, data = setup
    maker = BatchMaker(data, specs, norm, cfg.flow, cfg.augment, 0.005)
    a = maker.draw(4, 3, np.random.default_rng(11))
    b = maker.draw(4, 3, np.random.default_rng(11))
    c = maker.draw(4, 3, np.random.default_rng(12))
    for k in a:
        torch.testing.assert_close(a[k], b[k], rtol=0, atol=0)
    assert not torch.equal(a["scene_xyz"], c["scene_xyz"])


def test_many_grasps_per_encoding_equal_repeated_conditions(setup):
    """B conditions x M targets give the same velocities as B*M copies of the conditions."""
    cfg, net, specs, norm, _, data = setup
    torch.manual_seed(0)
    for head in net.heads:
        torch.nn.init.normal_(head.weight, std=0.1)
    maker = BatchMaker(data, specs, norm, cfg.flow, cfg.augment, 0.005)
    B, M = 3, 4
    batch = maker.draw(B, M, np.random.default_rng(5), cond_drop=False)
    grouped = batch_loss(net, batch, cfg.flow, 3)
    rep = {
        k: batch[k].repeat_interleave(M, dim=0)
        for k in ("gripper_id", "scene_xyz", "scene_normals", "scene_curvature", "scene_knn")
    }
    rep["seed_index"] = batch["seed_index"].repeat_interleave(M)
    rep["drop"] = batch["drop"].repeat_interleave(M)
    flat = batch_loss(net, {**batch, **rep}, cfg.flow, 3)
    for k in ("total", "trans", "rot", "joints"):
        torch.testing.assert_close(grouped[k], flat[k], rtol=1e-5, atol=1e-6)


def test_cosine_schedule_and_grouped_training(tmp_path, setup):
    from seededgrasp.train.loop import lr_at

    cfg = tiny_config(steps=100, warmup_steps=10, lr=1e-3, min_lr_ratio=0.01)
    assert lr_at(cfg, 0) == pytest.approx(1e-4)
    assert lr_at(cfg, 9) == pytest.approx(1e-3)
    assert lr_at(cfg, 55) == pytest.approx(0.505e-3, rel=1e-3)  # half way down
    assert lr_at(cfg, 100) == pytest.approx(1e-5)
    assert lr_at(dataclasses.replace(cfg, lr_schedule="constant"), 90) == 1e-3
    run = train(
        tiny_config(steps=3, batch_size=2, grasps_per_scene=4),
        setup[4],
        tmp_path,
        progress=False,
    )
    assert len(run.losses) == 3 and np.isfinite(run.losses).all()


def test_packed_split_round_trip_trains_without_assets(tmp_path, setup, monkeypatch):
    from seededgrasp.representation import spec as spec_module
    from seededgrasp.train.tensors import load_packed

    cfg, _, specs, _, _, data = setup
    path = data.save(tmp_path / "train.npz", specs)
    back, back_specs = load_packed(path)
    for name in ("xyz", "palm", "euler", "joints", "seeds", "knn", "group_start", "cell_len"):
        torch.testing.assert_close(getattr(back, name), getattr(data, name), rtol=0, atol=0)
    torch.testing.assert_close(back.normals, data.normals, rtol=0, atol=1e-3)  # float16
    assert back.grippers == data.grippers and back.scene_ids == data.scene_ids
    for g, s in specs.items():
        np.testing.assert_array_equal(back_specs[g].cloud, s.cloud)
        np.testing.assert_array_equal(back_specs[g].joint_limits, s.joint_limits)

    def no_assets(*a, **k):
        raise AssertionError("training from a pack must not load gripper assets")

    monkeypatch.setattr(spec_module, "gripper_spec", no_assets)
    monkeypatch.setattr("seededgrasp.train.loop.gripper_spec", no_assets)
    run = train(tiny_config(steps=2, batch_size=2, grasps_per_scene=3), str(path), tmp_path / "r")
    assert len(run.losses) == 2
    (tmp_path / "bad.npz").write_bytes(b"not a zip")
    with pytest.raises(Exception, match="not a packed training split"):
        load_packed(tmp_path / "bad.npz")


def test_euler_matrix_inverts_euler_xyz():
    rot = Rotation.random(64, random_state=3)
    e = torch.as_tensor(rot.as_euler("xyz"), dtype=torch.float64)
    from seededgrasp.train.tensor_batch import euler_matrix

    np.testing.assert_allclose(euler_matrix(e).numpy(), rot.as_matrix(), atol=1e-12)
    np.testing.assert_allclose(euler_xyz(euler_matrix(e)).numpy(), e.numpy(), atol=1e-9)


def test_nearer_half_turn_keeps_the_approach_and_faces_the_start():
    """The chosen form is the frame itself or its half turn about z (same approach axis),
    whichever has x and y nearer the start's: never more than 90 degrees of roll away."""
    from seededgrasp.train.tensor_batch import euler_matrix, nearer_half_turn

    rot = Rotation.random(200, random_state=4)
    start = torch.as_tensor(Rotation.random(200, random_state=5).as_matrix())
    e = torch.as_tensor(rot.as_euler("xyz"))
    out = euler_matrix(nearer_half_turn(e, start)).numpy()
    R = rot.as_matrix()
    np.testing.assert_allclose(out[:, :, 2], R[:, :, 2], atol=1e-9)  # approach unchanged
    same = np.all(np.abs(out - R) < 1e-9, axis=(1, 2))
    turned = np.all(np.abs(out - R * [-1, -1, 1]) < 1e-9, axis=(1, 2))
    assert np.all(same | turned) and same.any() and turned.any()
    s = start.numpy()
    align = np.einsum("kix,kix->k", s[:, :, :2], out[:, :, :2])
    assert np.all(align >= -1e-9)


def test_half_turn_targets_are_nearer_the_start_for_that_gripper_only(setup):
    from seededgrasp.representation.vector import align_rotation

    cfg, _, specs, norm, _, data = setup
    g = data.grippers[0]
    plain = BatchMaker(data, specs, norm, cfg.flow, cfg.augment, 0.005)
    sym = BatchMaker(data, specs, norm, cfg.flow, cfg.augment, 0.005, (g,))
    a = plain.draw(16, 4, np.random.default_rng(7), cond_drop=False)
    b = sym.draw(16, 4, np.random.default_rng(7), cond_drop=False)
    turned = 0
    for i in range(16):
        gi = data.grippers[int(a["gripper_id"][i])]
        ax = specs[gi].approach_axis
        n = a["scene_normals"][i, a["seed_index"][i]].double()
        R0 = canonical_frame(n).numpy() @ align_rotation(ax).T  # the start's hand rotation
        for m in range(4):
            pa, ra, ja = _decode(a, norm, data, specs, i, m, 4)
            pb, rb, jb = _decode(b, norm, data, specs, i, m, 4)
            np.testing.assert_allclose(pb, pa, atol=1e-5)  # same palm and joints
            np.testing.assert_allclose(jb, ja, atol=1e-6)
            np.testing.assert_allclose(rb @ ax, ra @ ax, atol=1e-4)  # same approach
            if gi != g:
                np.testing.assert_allclose(rb, ra, atol=1e-4)
            else:  # the form nearer the start
                assert np.trace(R0.T @ rb) >= np.trace(R0.T @ ra) - 1e-4
                turned += not np.allclose(rb, ra, atol=1e-4)
    assert turned > 0


def test_half_turn_grippers_must_be_the_models():
    from seededgrasp.errors import SeededGraspError

    with pytest.raises(SeededGraspError, match="--half-turn-grippers: hand9 not among"):
        tiny_config(half_turn_grippers=("hand9",))


def test_pre_grasp_targets_open_the_fingers_and_back_off_along_the_approach(setup):
    cfg, _, specs, norm, _, data = setup
    exact = BatchMaker(data, specs, norm, cfg.flow, cfg.augment, 0.005)
    pre = BatchMaker(data, specs, norm, cfg.flow, cfg.augment, 0.005, (), 0.25, 0.008)
    a = exact.draw(8, 3, np.random.default_rng(9), cond_drop=False)
    b = pre.draw(8, 3, np.random.default_rng(9), cond_drop=False)
    for i in range(8):
        spec = specs[data.grippers[int(a["gripper_id"][i])]]
        for m in range(3):
            pa, ra, ja = _decode(a, norm, data, specs, i, m, 3)
            pb, rb, jb = _decode(b, norm, data, specs, i, m, 3)
            np.testing.assert_allclose(rb, ra, atol=1e-5)
            np.testing.assert_allclose(pb, pa - 0.008 * (ra @ spec.approach_axis), atol=1e-5)
            np.testing.assert_allclose(jb, ja + 0.25 * (spec.open_joints - ja), atol=1e-5)


def test_target_grippers_move_only_their_targets(setup):
    cfg, _, specs, norm, _, data = setup
    g = data.grippers[-1]
    exact = BatchMaker(data, specs, norm, cfg.flow, cfg.augment, 0.005)
    only = BatchMaker(data, specs, norm, cfg.flow, cfg.augment, 0.005, (), 0.25, 0.01, (g,))
    a = exact.draw(16, 2, np.random.default_rng(3), cond_drop=False)
    b = only.draw(16, 2, np.random.default_rng(3), cond_drop=False)
    seen = set()
    for i in range(16):
        gi = data.grippers[int(a["gripper_id"][i])]
        spec = specs[gi]
        seen.add(gi)
        for m in range(2):
            pa, ra, ja = _decode(a, norm, data, specs, i, m, 2)
            pb, rb, jb = _decode(b, norm, data, specs, i, m, 2)
            np.testing.assert_allclose(rb, ra, atol=1e-5)
            if gi == g:  # 1 cm back along the approach, a quarter of the way open
                np.testing.assert_allclose(pb, pa - 0.01 * (ra @ spec.approach_axis), atol=1e-5)
                np.testing.assert_allclose(jb, ja + 0.25 * (spec.open_joints - ja), atol=1e-5)
            else:  # every other gripper's targets as they are
                np.testing.assert_allclose(pb, pa, atol=1e-6)
                np.testing.assert_allclose(jb, ja, atol=1e-6)
    assert g in seen and len(seen) > 1


def test_target_grippers_must_be_the_models():
    from seededgrasp.errors import SeededGraspError

    with pytest.raises(SeededGraspError, match="--target-grippers: hand9 not among"):
        tiny_config(target_grippers=("hand9",))


def test_a_damaged_pack_is_one_line_naming_the_file(tmp_path, setup):
    """Truncated, missing a gripper's spec, NaN clouds: each a SeededGraspError, no traceback."""
    from seededgrasp.errors import SeededGraspError
    from seededgrasp.train.tensors import load_packed

    _, _, specs, _, _, data = setup
    good = data.save(tmp_path / "good.npz", specs)
    raw = good.read_bytes()
    (tmp_path / "cut.npz").write_bytes(raw[: len(raw) // 2] + raw[-2000:])
    with np.load(good) as z:
        arrays = {k: z[k] for k in z.files}
    spec_key = next(k for k in arrays if k.startswith("spec."))
    np.savez(tmp_path / "nospec.npz", **{k: v for k, v in arrays.items() if k != spec_key})
    nan = dict(arrays, xyz=np.full_like(arrays["xyz"], np.nan))
    np.savez(tmp_path / "nan.npz", **nan)
    for name, match in (("cut", "damaged|not a packed"), ("nospec", "damaged"), ("nan", "NaN")):
        with pytest.raises(SeededGraspError, match=match) as e:
            load_packed(tmp_path / f"{name}.npz")
        assert f"{name}.npz" in str(e.value) and "\n" not in str(e.value)
