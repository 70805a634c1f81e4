"""The default model shipped in the package: it matches its pin, loads without a path and
predicts finite, in-limit grasps for every gripper."""

from __future__ import annotations

import json

import numpy as np

import seededgrasp.grippers as grippers
from seededgrasp.predict import SeededGrasp
from seededgrasp.pretrained import default as dm


def test_packaged_model_matches_its_pin_and_predicts(monkeypatch, scene):
    monkeypatch.delenv(dm.ENV_VAR, raising=False)
    pin = json.loads(dm.PIN_FILE.read_text())
    path = dm.HERE / pin["file"]
    assert path.is_file() and path.stat().st_size <= dm.MAX_PACKAGED_BYTES
    assert pin["sha256"] and pin["size"] == path.stat().st_size
    rule, found = dm.find_default()
    assert (rule, found) == ("packaged", path)  # size and SHA-256 checked on the way
    model = SeededGrasp.load()
    p = scene.points[np.flatnonzero(scene.labels == 0)[0]]
    seeder = "point:" + ",".join(f"{v:.6f}" for v in p)
    for name in grippers.names():
        pred = model.predict(scene, "", name, k=4, seeder=seeder, seed=0)
        hand = grippers.load(name)
        lo, hi = hand.joint_limits.T
        for g in pred.grasps:
            j = np.array([g["joints"][n] for n in hand.joint_names])
            assert np.isfinite(g["position"]).all() and np.isfinite(j).all()
            assert np.all(j >= lo - 1e-6) and np.all(j <= hi + 1e-6)
            # a grasp for this seed: the palm within 15 cm of it
            assert np.linalg.norm(np.asarray(g["position"]) - p) < 0.15


def test_the_shipped_verifier_belongs_to_the_shipped_model(monkeypatch, scene):
    """`SeededGrasp.load()` finds the packaged verifier (its pin names the packaged model's
    SHA-256), ranks the grippers it was trained on by it, and the rest by geometry."""
    from seededgrasp.model.checkpoint import checkpoint_sha256
    from seededgrasp.pretrained.verifier import PIN_NAME, VERIFIER_ENV

    monkeypatch.delenv(dm.ENV_VAR, raising=False)
    monkeypatch.delenv(VERIFIER_ENV, raising=False)
    pin = json.loads((dm.HERE / PIN_NAME).read_text())
    model_file = dm.HERE / json.loads(dm.PIN_FILE.read_text())["file"]
    assert pin["generator_sha256"] == checkpoint_sha256(model_file)
    total = model_file.stat().st_size + (dm.HERE / pin["file"]).stat().st_size
    assert total <= dm.MAX_PACKAGED_BYTES  # model + verifier: 25 MB or less in all
    model = SeededGrasp.load()
    assert model.verifier is not None
    p = scene.points[np.flatnonzero(scene.labels == 0)[0]]
    seeder = "point:" + ",".join(f"{v:.6f}" for v in p)
    for name in grippers.names():
        pred = model.predict(scene, "", name, k=8, seeder=seeder, seed=0)
        want = "verifier" if name in pin["trained_grippers"] else "geometry"
        assert {g["ranked_by"] for g in pred.grasps} == {want}
        if want == "verifier":
            p_lift = [g["p_lift"] for g in pred.grasps]
            assert p_lift == sorted(p_lift, reverse=True) and 0 <= p_lift[-1] <= p_lift[0] <= 1
    assert SeededGrasp.load(verifier=None).verifier is None


def test_the_shipped_verifier_in_bfloat16_scores_its_grasps_as_in_float32(monkeypatch, scene):
    """`verifier_precision="bfloat16"` (predict --verifier-precision; what "auto", the
    default, takes on a CPU with native bfloat16): the shipped nets give the same grasps'
    P(lift) to bfloat16 rounding, so its ranking is float32's up to near ties."""
    from seededgrasp.predict.view import Poses, SceneView
    from seededgrasp.pretrained.verifier import VERIFIER_ENV

    monkeypatch.delenv(dm.ENV_VAR, raising=False)
    monkeypatch.delenv(VERIFIER_ENV, raising=False)
    m32 = SeededGrasp.load(verifier_precision="float32")
    m16 = SeededGrasp.load(verifier_precision="bfloat16")
    assert (m32.verifier.precision, m16.verifier.precision) == ("float32", "bfloat16")
    view, seed = SceneView.of(scene), int(np.flatnonzero(scene.labels == 0)[0])
    for name in m32.verifier.info["trained_grippers"]:
        hand = m32.gripper(name)
        b = m32.grasps_at(scene, seed, name, k=16, seed=0)
        poses = Poses(b.palm, b.rot, b.joints)
        p32 = m32.verifier.score(hand, poses, view, scene.points[seed])
        p16 = m16.verifier.score(hand, poses, view, scene.points[seed])
        np.testing.assert_allclose(p32, b.p_lift, rtol=1e-6)  # the seam's own scores
        assert 0 < np.abs(p16 - p32).max() < 0.02, (name, np.abs(p16 - p32).max())
