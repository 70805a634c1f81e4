"""Token shapes, the EdgeConv rewrite, ablations, presets and the guided sampler."""

import dataclasses

import numpy as np
import pytest
import torch

from seededgrasp.errors import SeededGraspError
from seededgrasp.model import (
    FlowConfig,
    GraspSampler,
    ModelConfig,
    SeededGraspNet,
    count_parameters,
    model_preset,
)
from seededgrasp.model.encoder import EdgeConv, knn_indices
from seededgrasp.representation import GRIPPER_NAMES, GraspNormalizer, gripper_spec

TINY = ModelConfig(
    scene_points=256,
    gripper_points=128,
    edge_channels=(8, 8),
    point_dim=16,
    hidden=16,
    depth=2,
    heads=2,
    time_freq_dim=16,
)


def make_net(cfg=TINY, seed=0):
    torch.manual_seed(seed)
    net = SeededGraspNet(cfg)
    g = torch.Generator().manual_seed(seed)
    xyz = torch.rand(len(cfg.grippers), cfg.gripper_points, 3, generator=g) * 0.1
    nrm = torch.nn.functional.normalize(
        torch.randn(len(cfg.grippers), cfg.gripper_points, 3, generator=g), dim=-1
    )
    net.set_gripper_clouds(
        xyz, nrm, torch.rand(len(cfg.grippers), cfg.gripper_points, generator=g) / 3
    )
    for head in net.heads:  # heads start at zero; give them weights so outputs depend on inputs
        torch.nn.init.normal_(head.weight, std=0.5)
    for block in net.blocks:
        torch.nn.init.normal_(block.adaLN_modulation[-1].weight, std=0.1)
    return net


def scene(B, N=256, seed=0):
    g = torch.Generator().manual_seed(seed)
    xyz = torch.rand(B, N, 3, generator=g) * 0.3
    nrm = torch.nn.functional.normalize(torch.randn(B, N, 3, generator=g), dim=-1)
    return xyz, nrm, torch.rand(B, N, generator=g) / 3, torch.randint(0, N, (B,), generator=g)


def test_token_shapes():
    net = make_net()
    B, D, H = 4, TINY.point_dim, TINY.hidden
    f_r = net.robot_tokens()
    assert f_r.shape == (3, 3, D)  # [max, mean, query] per gripper
    xyz, nrm, cur, seed = scene(B)
    f_c = net.scene_tokens(xyz, nrm, cur, seed)
    assert f_c.shape == (B, 18, D)  # [max, mean, 16 nearest the seed]
    mem = net.memory(f_r[[0, 1, 2, 0]], f_c)
    assert mem.shape == (B, 21, H)
    v = net.velocity(torch.randn(B, 22), torch.rand(B), torch.ones(B, 16), mem)
    assert v.shape == (B, 22)
    gid = torch.tensor([0, 1, 2, 0])
    v2 = net(
        torch.randn(B, 22),
        torch.rand(B),
        torch.ones(B, 16),
        gid,
        xyz,
        nrm,
        cur,
        seed,
        drop=torch.tensor([True, False, True, False]),
    )
    assert v2.shape == (B, 22) and torch.isfinite(v2).all()


def test_scene_tokens_are_max_mean_and_the_points_nearest_the_seed():
    net = make_net()
    xyz, nrm, cur, seed = scene(2)
    seen = {}
    net.scene_encoder.register_forward_hook(lambda m, i, o: seen.setdefault("h", o))
    f_c = net.scene_tokens(xyz, nrm, cur, seed)
    h = seen["h"]  # (B, N, D) per-point features
    torch.testing.assert_close(f_c[:, 0], h.amax(dim=1))
    torch.testing.assert_close(f_c[:, 1], h.mean(dim=1))
    for b in range(2):
        d = (xyz[b] - xyz[b, seed[b]]).norm(dim=-1)
        near = d.argsort()[:16]
        assert near[0] == seed[b]  # the seed itself comes first
        torch.testing.assert_close(f_c[b, 2:], h[b, near])


def test_seed_origin_scene_tokens_ignore_a_translation_of_the_scene():
    xyz, nrm, cur, seed = scene(2)
    shift = torch.tensor([0.31, -0.17, 0.05])
    seeded = make_net(dataclasses.replace(TINY, scene_origin="seed"))
    torch.testing.assert_close(
        seeded.scene_tokens(xyz + shift, nrm, cur, seed),
        seeded.scene_tokens(xyz, nrm, cur, seed),
        atol=1e-5,
        rtol=1e-5,
    )
    world = make_net()  # the method's form sees absolute coordinates
    moved = world.scene_tokens(xyz + shift, nrm, cur, seed)
    assert (moved - world.scene_tokens(xyz, nrm, cur, seed)).abs().max() > 1e-3
    # same weights, the world form at a seed that sits at the origin: the same tokens
    at_origin = xyz - xyz[torch.arange(2), seed][:, None]
    seeded.load_state_dict(world.state_dict())
    torch.testing.assert_close(
        seeded.scene_tokens(xyz, nrm, cur, seed), world.scene_tokens(at_origin, nrm, cur, seed)
    )
    with pytest.raises(SeededGraspError, match="scene_origin"):
        dataclasses.replace(TINY, scene_origin="object")


def test_ablation_token_counts_and_invalid_combination():
    no_query = make_net(dataclasses.replace(TINY, use_gripper_query=False))
    assert no_query.robot_tokens().shape == (3, 2, TINY.point_dim)
    no_cloud = make_net(dataclasses.replace(TINY, use_gripper_cloud=False))
    assert no_cloud.robot_tokens().shape == (3, 1, TINY.point_dim)
    assert not hasattr(no_cloud, "robot_encoder")
    xyz, nrm, cur, seed = scene(2)
    mem = no_cloud.memory(
        no_cloud.robot_tokens()[[0, 1]], no_cloud.scene_tokens(xyz, nrm, cur, seed)
    )
    assert mem.shape == (2, 19, TINY.hidden)
    with pytest.raises(SeededGraspError, match="both are off"):
        dataclasses.replace(TINY, use_gripper_query=False, use_gripper_cloud=False)


def test_config_validation():
    with pytest.raises(SeededGraspError, match="divisible"):
        dataclasses.replace(TINY, hidden=15)
    with pytest.raises(SeededGraspError, match="whole steps"):
        FlowConfig(step=0.3)
    with pytest.raises(SeededGraspError, match="valid"):
        model_preset("huge")


def test_edgeconv_equals_the_dgcnn_formula():
    """sigma(A x_i + max_j B x_j) == max_j sigma(W [x_i, x_j - x_i]) before the LayerNorm."""
    torch.manual_seed(0)
    conv = EdgeConv(5, 7)
    x = torch.randn(2, 40, 5, dtype=torch.float64)
    conv = conv.double()
    idx = knn_indices(torch.randn(2, 40, 3, dtype=torch.float64), 6)
    W1 = conv.center.weight + conv.neighbour.weight  # acts on x_i
    W2 = conv.neighbour.weight  # acts on x_j - x_i
    nbr = torch.stack([x[b][idx[b]] for b in range(2)])  # (B, N, k, C)
    edge = x[:, :, None] @ W1.T + (nbr - x[:, :, None]) @ W2.T + conv.center.bias
    naive = torch.nn.functional.leaky_relu(edge, 0.2).amax(dim=2)
    from seededgrasp.model.encoder import gather_max

    fast = torch.nn.functional.leaky_relu(conv.center(x) + gather_max(conv.neighbour(x), idx), 0.2)
    torch.testing.assert_close(fast, naive)


def test_gather_max_gradient_matches_amax():
    x = torch.randn(2, 30, 4, dtype=torch.float64, requires_grad=True)
    idx = knn_indices(torch.randn(2, 30, 3, dtype=torch.float64), 5)
    from seededgrasp.model.encoder import gather_max

    w = torch.randn(2, 30, 4, dtype=torch.float64)
    (gather_max(x, idx) * w).sum().backward()
    g_fast = x.grad.clone()
    x.grad = None
    nbr = torch.stack([x[b][idx[b]] for b in range(2)])
    (nbr.amax(dim=2) * w).sum().backward()
    torch.testing.assert_close(g_fast, x.grad)


def test_gather_max_without_autograd_gives_the_same_numbers():
    """Sampling's path (no autograd: amax of the gathered neighbours) and training's (the
    argmax's winners gathered) agree bit for bit, ties included, in float32."""
    from seededgrasp.model.encoder import gather_max

    torch.manual_seed(0)
    x = torch.randn(2, 200, 24).round(decimals=1)  # rounded: many exact ties
    idx = knn_indices(torch.randn(2, 200, 3), 16)
    trained = gather_max(x.clone().requires_grad_(True), idx).detach()
    with torch.inference_mode():
        sampled = gather_max(x, idx)
    with torch.no_grad():
        assert torch.equal(gather_max(x.clone().requires_grad_(True), idx), trained)
    assert torch.equal(sampled, trained)
    naive = torch.stack([x[b][idx[b]] for b in range(2)]).amax(dim=2)  # (B, N, C)
    assert torch.equal(sampled, naive)


def test_presets_and_parameter_counts():
    paper, small = model_preset("paper"), model_preset("cpu-small")
    assert (paper.point_dim, paper.knn, paper.scene_points, paper.gripper_points) == (
        512,
        16,
        2048,
        1024,
    )
    assert (small.knn, small.scene_points, small.gripper_points, small.seed_tokens) == (
        16,
        2048,
        1024,
        16,
    )
    assert count_parameters(SeededGraspNet(small)) < count_parameters(SeededGraspNet(paper))
    wide = model_preset("cpu-wide")  # cpu-small with the DiT twice as wide: only widths differ
    differ = {
        f.name for f in dataclasses.fields(small) if getattr(small, f.name) != getattr(wide, f.name)
    }
    assert differ == {"point_dim", "hidden", "heads"}
    assert wide.hidden // wide.heads == small.hidden // small.heads  # same head width
    n_small, n_wide = (
        count_parameters(SeededGraspNet(small)),
        count_parameters(SeededGraspNet(wide)),
    )
    assert 3 * n_small < n_wide < count_parameters(SeededGraspNet(paper))


def _sampler(net, guidance=1.1, noise=0.1, exact_first=True):
    specs = {g: gripper_spec(g, TINY.gripper_points) for g in GRIPPER_NAMES}
    norm = GraspNormalizer.for_grippers(list(specs.values()))
    flow = FlowConfig(guidance=guidance, x0_noise=noise, exact_first=exact_first)
    return GraspSampler(net, norm, flow, specs)


def test_the_first_start_is_the_exact_canonical_grasp_and_the_rest_are_unchanged():
    """Sample 0 of K integrates from the method's fixed canonical start (so it is the K = 1
    sample, whatever the spread); samples 1.. keep the same spread starts as without it."""
    net = make_net()
    xyz, nrm, cur, seed = scene(1)
    args = (xyz[0].numpy(), nrm[0].numpy(), cur[0].numpy(), int(seed[0]), "allegro")
    exact = _sampler(net).sample(*args, k=4, seed=5)
    spread = _sampler(net, exact_first=False).sample(*args, k=4, seed=5)
    fixed = _sampler(net, noise=0.0).sample(*args, k=1, seed=9)  # every start canonical
    np.testing.assert_allclose(exact.palm_position[0], fixed.palm_position[0], atol=1e-6)
    np.testing.assert_allclose(exact.joints[0], fixed.joints[0], atol=1e-6)
    np.testing.assert_allclose(exact.palm_position[1:], spread.palm_position[1:], atol=1e-6)
    assert np.abs(spread.palm_position[0] - exact.palm_position[0]).max() > 1e-4


def test_sampler_shapes_steps_and_limits():
    net = make_net()
    sampler = _sampler(net)
    xyz, nrm, cur, seed = scene(1)
    calls = []
    orig = net.velocity
    net.velocity = lambda *a, **k: (calls.append(a[0].shape[0]), orig(*a, **k))[1]
    out = sampler.sample(
        xyz[0].numpy(), nrm[0].numpy(), cur[0].numpy(), int(seed[0]), "allegro", k=6
    )
    assert sampler.steps_taken == 5 and calls == [12] * 5  # 5 steps, cond + uncond in one batch
    assert out.palm_position.shape == (6, 3) and out.hand_rotation.shape == (6, 3, 3)
    assert out.joints.shape == (6, 16)
    lim = sampler.specs["allegro"].joint_limits
    assert (out.joints >= lim[:, 0]).all() and (out.joints <= lim[:, 1]).all()
    np.testing.assert_allclose(
        np.einsum("kji,kjl->kil", out.hand_rotation, out.hand_rotation),
        np.tile(np.eye(3), (6, 1, 1)),
        atol=1e-9,
    )
    assert np.ptp(out.palm_position, axis=0).max() > 0  # K samples differ (noisy start)
    with pytest.raises(SeededGraspError, match="knows grippers"):
        sampler.sample(xyz[0].numpy(), nrm[0].numpy(), cur[0].numpy(), 0, "shadow_hand", k=1)


def test_one_flow_time_for_all_rows_gives_each_rows_own_velocity():
    """Sampling passes one t (shape (1,)) for the whole batch: it is embedded once and
    broadcast, and each row's velocity equals the one with that time per row, or for that
    row alone."""
    net = make_net().eval()
    xyz, nrm, cur, seed = scene(2)
    with torch.no_grad():
        mem = net.memory(net.robot_tokens()[[0, 2]], net.scene_tokens(xyz, nrm, cur, seed))
        x, mask = torch.randn(6, 22), torch.ones(6, 16)  # 3 grasps on each of 2 conditions
        t = torch.full((6,), 0.4)
        batch = net.velocity(x, t[:1], mask, mem)
        per_row = net.velocity(x, t, mask, mem)
        alone = torch.cat(
            [net.velocity(x[i : i + 1], t[:1], mask[:1], mem[i // 3 :][:1]) for i in range(6)]
        )
        mixed = net.velocity(x, torch.tensor([0.4, 0.4, 0.4, 0.4, 0.4, 0.7]), mask, mem)
    torch.testing.assert_close(batch, alone, rtol=1e-5, atol=1e-6)
    torch.testing.assert_close(batch, per_row, rtol=1e-5, atol=1e-6)
    torch.testing.assert_close(mixed[:5], batch[:5], rtol=1e-5, atol=1e-6)
    assert (mixed[5] - batch[5]).abs().max() > 1e-4  # another time: another velocity


def test_sampler_uses_the_training_knn_graph():
    """At predict time the scene graph is the kd-tree graph the training data precomputes."""
    from seededgrasp.geometry import knn_graph

    net = make_net()
    xyz, nrm, cur, seed = scene(1)
    seen = []
    orig = net.scene_tokens
    net.scene_tokens = lambda *a: (seen.append(a[4]), orig(*a))[1]
    _sampler(net).sample(
        xyz[0].numpy(), nrm[0].numpy(), cur[0].numpy(), int(seed[0]), "allegro", k=2
    )
    np.testing.assert_array_equal(seen[0][0].numpy(), knn_graph(xyz[0].numpy(), TINY.knn))


def test_guidance_one_sampler_follows_the_conditional_field():
    net = make_net()
    xyz, nrm, cur, seed = scene(1)
    args = (xyz[0].numpy(), nrm[0].numpy(), cur[0].numpy(), int(seed[0]), "franka_panda")
    s1 = _sampler(net, guidance=1.0).sample(*args, k=3, seed=5)
    # the same with the unconditional branch replaced by garbage: w = 1 must ignore it
    orig = net.velocity

    def velocity(x, t, mask, memory, drop=None):
        v = orig(x, t, mask, memory, drop)
        if drop is None:
            return v
        per_row = drop.repeat_interleave(x.shape[0] // drop.shape[0])  # (B*K,)
        return torch.where(per_row[:, None], v + 100.0, v)

    net.velocity = velocity
    s2 = _sampler(net, guidance=1.0).sample(*args, k=3, seed=5)
    np.testing.assert_allclose(s1.palm_position, s2.palm_position)
    s3 = _sampler(net, guidance=1.1).sample(*args, k=3, seed=5)
    assert np.abs(s3.palm_position - s1.palm_position).max() > 1e-3  # w = 1.1 does use it
