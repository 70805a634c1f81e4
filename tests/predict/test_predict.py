"""The Python API: output schema, agreement with the sampler, determinism, user clouds."""

from __future__ import annotations

import json

import numpy as np
import pytest
from predict_helpers import BOX_HALF, box_on_table

import seededgrasp.grippers as grippers
from seededgrasp.errors import SeededGraspError
from seededgrasp.geometry import quat_to_matrix
from seededgrasp.seeders.label import top_centre_index


def _object_point(scene, label=0) -> str:
    p = scene.points[top_centre_index(scene, label)]
    return "point:" + ",".join(f"{v:.6f}" for v in p)


def test_output_schema_and_ranking(model, scene, scene_file):
    pred = model.predict(
        scene_file, "the first object", "allegro", k=8, seeder=_object_point(scene)
    )
    out = json.loads(json.dumps(pred.to_json()))  # JSON-serialisable as is
    hand = grippers.load("allegro")
    assert out["gripper"] == "allegro" and out["k"] == 8
    assert out["joint_names"] == hand.joint_names
    seed = out["seed"]
    assert {"pixel", "point", "object", "seeder", "raw", "index"} <= set(seed)
    assert seed["seeder"].startswith("point:") and seed["object"] == scene.objects[0].id
    assert len(seed["pixel"]) == 2 and all(0 <= v <= 1000 for v in seed["pixel"])
    assert seed["raw"] is None
    assert set(out["timings_ms"]) >= {"seed", "encode_sample", "rank", "total"}
    assert all(v >= 0 for v in out["timings_ms"].values())
    assert out["timings_ms"]["total"] >= out["timings_ms"]["encode_sample"]
    grasps = out["grasps"]
    assert len(grasps) == 8 and [g["rank"] for g in grasps] == list(range(8))
    assert sorted(g["sample"] for g in grasps) == list(range(8))
    scores = [g["score"] for g in grasps]
    assert scores == sorted(scores, reverse=True)
    # each grasp is the sampler's own sample (same seed), rotation as a unit w-first quaternion
    raw = model.sampler.sample(
        scene.points, scene.normals, scene.curvature, seed["index"], "allegro", k=8, seed=0
    )
    lo, hi = hand.joint_limits.T
    for g in grasps:
        i = g["sample"]
        assert len(g["position"]) == 3 and len(g["quaternion"]) == 4
        np.testing.assert_allclose(g["position"], raw.palm_position[i], atol=1e-12)
        q = np.asarray(g["quaternion"])
        assert np.linalg.norm(q) == pytest.approx(1.0) and q[0] >= 0
        np.testing.assert_allclose(quat_to_matrix(q), raw.hand_rotation[i], atol=1e-9)
        assert list(g["joints"]) == hand.joint_names
        j = np.array(list(g["joints"].values()))
        np.testing.assert_allclose(j, raw.joints[i], atol=1e-12)
        assert ((j >= lo - 1e-12) & (j <= hi + 1e-12)).all()
        d = np.linalg.norm(np.asarray(g["position"]) - seed["point"])
        assert g["seed_distance_m"] == pytest.approx(d)
        assert g["collision_free"] == (g["penetration_m"] <= 0.01 and g["table_height_m"] >= 0.005)
    assert (
        len(model.predict(scene, "x", "allegro", k=8, seeder=_object_point(scene), top=3).grasps)
        == 3
    )


def test_same_seed_same_grasps(model, scene):
    spec = _object_point(scene, 1)
    a = model.predict(scene, "", "franka_panda", k=6, seeder=spec, seed=5).grasps
    b = model.predict(scene, "", "franka_panda", k=6, seeder=spec, seed=5).grasps
    c = model.predict(scene, "", "franka_panda", k=6, seeder=spec, seed=6).grasps
    assert a == b
    assert [g["position"] for g in a] != [g["position"] for g in c]


def test_predict_on_a_user_npy_cloud(model, tmp_path):
    np.save(tmp_path / "mine.npy", box_on_table(seed=7))
    pred = model.predict(
        tmp_path / "mine.npy",
        "the box",
        "robotiq_3finger",
        k=4,
        seeder=f"point:0,0,{2 * BOX_HALF[2]}",
    )
    assert len(pred.grasps) == 4 and pred.seed.object == "cluster0"
    assert pred.seed.pixel is None  # no BEV camera for this cloud
    assert len(pred.grasps[0]["joints"]) == 11


def test_user_cloud_seeders_that_cannot_work_say_why(model, tmp_path):
    np.save(tmp_path / "mine.npy", box_on_table(seed=8))
    with pytest.raises(SeededGraspError, match="known objects"):
        model.predict(tmp_path / "mine.npy", "the box", "allegro", k=1, seeder="label")
    with pytest.raises(SeededGraspError, match="needs a BEV image.*point:X,Y,Z"):
        model.predict(tmp_path / "mine.npy", "the box", "allegro", k=1, seeder="pixel:500,500")
    with pytest.raises(SeededGraspError, match="needs a BEV image"):
        model.predict(tmp_path / "mine.npy", "the box", "allegro", k=1, seeder="vlm:gemini")


def test_bad_k_and_gripper(model, scene):
    with pytest.raises(SeededGraspError, match="k"):
        model.predict(scene, "", "allegro", k=0, seeder=_object_point(scene))
    with pytest.raises(SeededGraspError, match="franka_panda"):
        model.predict(scene, "", "shadow_hand", k=1, seeder=_object_point(scene))


def test_one_seam_for_predict_and_eval_with_and_without_refinement(model, scene, checkpoint):
    from seededgrasp.evaluation.policies import checkpoint_predictor
    from seededgrasp.predict.pipeline import SeededGrasp
    from seededgrasp.predict.refine import RefineConfig

    i = top_centre_index(scene, 0)
    b = model.grasps_at(scene, i, "allegro", k=6, seed=3)
    assert b.stage == "sampled" and len(b) == 6 and not b.refined.any()
    assert np.all(np.diff(b.ranking.score) <= 0)  # best first
    assert sorted(b.sample.tolist()) == list(range(6))
    # eval's predictor returns exactly the seam's grasps, in its order
    evald = checkpoint_predictor(checkpoint)(scene, i, "allegro", 6, 3)
    np.testing.assert_allclose([g.palm_pos for g in evald], b.palm)
    refined = SeededGrasp(model.sampler, refine=RefineConfig()).grasps_at(
        scene, i, "allegro", k=6, seed=3
    )
    assert refined.stage == "refined"
    by_default = SeededGrasp.load(checkpoint).grasps_at(scene, i, "allegro", k=6, seed=3)
    assert by_default.stage == "refined"  # what predict, serve and the demo deliver
    np.testing.assert_allclose(by_default.palm, refined.palm)
    hand = grippers.load("allegro")
    # a refined grasp sits on its sample's approach line, backed off by its offset
    for r in range(6):
        if not refined.refined[r]:
            continue
        s = int(refined.sample[r])
        raw = b.palm[list(b.sample).index(s)]
        approach = refined.rot[r] @ hand.approach_axis
        np.testing.assert_allclose(raw - refined.backoff[r] * approach, refined.palm[r], atol=1e-9)
