"""The evaluation's model policy with ``--samples K``: the grasp tested is the predict
ranking's best of K (the same order `seededgrasp predict` returns)."""

from __future__ import annotations

import numpy as np

from seededgrasp.evaluation.config import EvalConfig
from seededgrasp.evaluation.policies import checkpoint_predictor
from seededgrasp.grippers import load
from seededgrasp.model.checkpoint import load_sampler
from seededgrasp.predict.rank import rank_grasps
from seededgrasp.predict.view import Poses, SceneView


def test_k_samples_come_back_best_first(checkpoint, scene):
    seed_index = int(np.flatnonzero(scene.labels == 0)[0])
    predict = checkpoint_predictor(checkpoint)
    got = predict(scene, seed_index, "allegro", 8, 3)
    out = load_sampler(checkpoint).sample(
        scene.points, scene.normals, scene.curvature, seed_index, "allegro", k=8, seed=3
    )
    ranking = rank_grasps(
        load("allegro"),
        Poses(out.palm_position, out.hand_rotation, out.joints),
        SceneView.of(scene),
        scene.points[seed_index],
    )
    assert len(got) == 8
    for g, i in zip(got, ranking.order, strict=True):  # the ranking's order, best first
        np.testing.assert_allclose(g.palm_pos, out.palm_position[i], atol=1e-9)
        np.testing.assert_allclose(g.joints, out.joints[i], atol=1e-9)
    assert np.all(np.diff(ranking.score[ranking.order]) <= 0)
    one = predict(scene, seed_index, "allegro", 1, 3)  # k=1: the raw sample, unranked
    assert len(one) == 1


def test_samples_flag_is_checked(tmp_path):
    import pytest

    from seededgrasp.errors import SeededGraspError

    with pytest.raises(SeededGraspError, match="--samples"):
        EvalConfig(
            data=tmp_path, out=tmp_path / "o", policy="model", checkpoint=tmp_path, samples=0
        )


def _moving_checkpoint(tmp_path):
    """A tiny checkpoint whose velocity field is not zero (its heads start at zero)."""
    import torch

    from seededgrasp.model.checkpoint import save_checkpoint
    from seededgrasp.model.run_config import TrainConfig
    from seededgrasp.train.loop import build
    from shared_helpers import TINY_MODEL

    cfg = TrainConfig(
        preset="tiny", model=TINY_MODEL, batch_size=4, steps=1, warmup_steps=1, val_every=0
    )
    net, specs, norm = build(cfg)
    torch.manual_seed(0)
    for head in net.heads:  # zero-initialised: give the field a velocity to integrate
        torch.nn.init.normal_(head.weight, std=0.5)
    return save_checkpoint(tmp_path / "checkpoint.pt", net, None, cfg, norm, specs, 0)


def test_flow_step_sets_the_euler_steps_of_the_evaluated_sampler(tmp_path, scene):
    import dataclasses

    checkpoint = _moving_checkpoint(tmp_path)
    seed_index = int(np.flatnonzero(scene.labels == 0)[0])
    got = checkpoint_predictor(checkpoint, flow_step=0.5)(scene, seed_index, "allegro", 1, 3)
    sampler = load_sampler(checkpoint)
    sampler.flow = dataclasses.replace(sampler.flow, step=0.5)
    out = sampler.sample(scene.points, scene.normals, scene.curvature, seed_index, "allegro", 1, 3)
    assert sampler.steps_taken == 2  # 1 / 0.5
    np.testing.assert_allclose(got[0].palm_pos, out.palm_position[0], atol=1e-9)
    np.testing.assert_allclose(got[0].joints, out.joints[0], atol=1e-9)
    five = checkpoint_predictor(checkpoint)(scene, seed_index, "allegro", 1, 3)  # 0.2: 5 steps
    assert np.abs(five[0].palm_pos - got[0].palm_pos).max() > 1e-4


def test_a_flow_step_that_does_not_divide_the_unit_interval_is_refused(tmp_path):
    import pytest

    from seededgrasp.errors import SeededGraspError

    with pytest.raises(SeededGraspError, match="--flow-step must divide"):
        EvalConfig(data=tmp_path, out=tmp_path / "o", flow_step=0.3)
    assert EvalConfig(data=tmp_path, out=tmp_path / "o", flow_step=0.05).flow_step == 0.05


def test_x0_noise_zero_starts_every_sample_at_the_canonical_grasp(tmp_path, scene):
    import pytest

    from seededgrasp.errors import SeededGraspError

    checkpoint = _moving_checkpoint(tmp_path)
    seed_index = int(np.flatnonzero(scene.labels == 0)[0])
    fixed = checkpoint_predictor(checkpoint, verifier="none", x0_noise=0.0)
    got = fixed(scene, seed_index, "allegro", 4, 3)
    palms = np.stack([g.palm_pos for g in got])  # (4, 3): one ODE from one start
    assert np.abs(palms - palms[0]).max() < 1e-9
    # Another batch size and seed, the same start: float32 sums in another order (a 1e-8 m
    # difference seen on an AMD EPYC), far below the spread start's > 1e-4 below.
    alone = fixed(scene, seed_index, "allegro", 1, 7)[0].palm_pos
    assert np.abs(got[0].palm_pos - alone).max() < 1e-6
    spread = checkpoint_predictor(checkpoint, verifier="none")(scene, seed_index, "allegro", 4, 3)
    assert np.ptp(np.stack([g.palm_pos for g in spread]), axis=0).max() > 1e-4  # 0.1: K grasps
    with pytest.raises(SeededGraspError, match="--x0-noise must be >= 0"):
        EvalConfig(data=tmp_path, out=tmp_path / "o", x0_noise=-0.1)
