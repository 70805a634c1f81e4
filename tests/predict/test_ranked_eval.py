"""The evaluation's model policy with ``--samples K``: the grasp tested is the predict
ranking's best of K (the same order `seededgrasp predict` returns)."""

from __future__ import annotations

import numpy as np

from seededgrasp.evaluation.config import EvalConfig
from seededgrasp.evaluation.policies import checkpoint_predictor
from seededgrasp.grippers import load
from seededgrasp.model.checkpoint import load_sampler
from seededgrasp.predict.rank import rank_grasps


def test_k_samples_come_back_best_first(checkpoint, scene):
    seed_index = int(np.flatnonzero(scene.labels == 0)[0])
    predict = checkpoint_predictor(checkpoint)
    got = predict(scene, seed_index, "allegro", 8, 3)
    out = load_sampler(checkpoint).sample(
        scene.points, scene.normals, scene.curvature, seed_index, "allegro", k=8, seed=3
    )
    ranking = rank_grasps(
        load("allegro"),
        out.palm_position,
        out.hand_rotation,
        out.joints,
        scene.points,
        scene.normals,
        scene.table_plane,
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
