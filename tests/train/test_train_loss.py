"""The flow loss: weights, joint masking, per-gripper balance."""

import pytest
import torch

from seededgrasp.model.config import FlowConfig
from seededgrasp.train.loss import flow_loss


def _masks(counts):
    m = torch.zeros(len(counts), 16)
    for i, c in enumerate(counts):
        m[i, :c] = 1
    return m


def test_weighted_total_on_known_errors():
    flow = FlowConfig()
    u = torch.zeros(2, 22)
    v = torch.zeros(2, 22)
    v[:, 0:3] = 0.5  # trans error 0.5
    v[:, 3:6] = -2.0  # rot error 2
    v[:, 6:8] = 1.0  # joint error 1 on the two Panda joints
    out = flow_loss(v, u, _masks([2, 2]), torch.tensor([0, 0]), flow, 3)
    assert out["trans"].item() == pytest.approx(0.5)
    assert out["rot"].item() == pytest.approx(2.0)
    assert out["joints"].item() == pytest.approx(1.0)
    assert out["total"].item() == pytest.approx(0.4 * 0.5 + 0.04 * 2.0 + 0.8 * 1.0)
    assert torch.isnan(out["per_gripper"][1]) and out["per_gripper"][0].item() == pytest.approx(
        1.08
    )


def test_padded_joints_do_not_move_the_loss():
    g = torch.Generator().manual_seed(0)
    v, u = torch.randn(3, 22, generator=g), torch.randn(3, 22, generator=g)
    mask, gid = _masks([2, 11, 16]), torch.tensor([0, 1, 2])
    base = flow_loss(v, u, mask, gid, FlowConfig(), 3)["total"]
    v2, u2 = v.clone(), u.clone()
    v2[0, 6 + 2 :] += 7.0  # Panda: joints 2..15 are padding
    u2[1, 6 + 11 :] -= 3.0  # Robotiq: joints 11..15 are padding
    assert flow_loss(v2, u2, mask, gid, FlowConfig(), 3)["total"].item() == base.item()
    v2[0, 6 + 1] += 1.0  # a used Panda joint does move it
    assert flow_loss(v2, u2, mask, gid, FlowConfig(), 3)["total"].item() != base.item()


def test_each_gripper_weighs_the_same_in_the_joint_loss():
    u = torch.zeros(4, 22)
    v = torch.zeros(4, 22)
    v[:3, 6:8] = 1.0  # three Panda samples with joint error 1
    v[3, 6:22] = 3.0  # one Allegro sample with joint error 3
    out = flow_loss(v, u, _masks([2, 2, 2, 16]), torch.tensor([0, 0, 0, 2]), FlowConfig(), 3)
    assert out["joints"].item() == pytest.approx((1.0 + 3.0) / 2)  # not (1+1+1+3)/4
