"""``export-model``: the shipped file samples exactly like the run's checkpoint, is smaller,
is pinned by SHA-256, and cannot be resumed from."""

from __future__ import annotations

import hashlib
import json

import numpy as np
import pytest

from seededgrasp.errors import SeededGraspError
from seededgrasp.predict import SeededGrasp
from seededgrasp.pretrained.default import Pin, default_checkpoint
from seededgrasp.pretrained.export import main as export_main


def _grasps(model, scene):
    p = scene.points[np.flatnonzero(scene.labels == 0)[0]]
    seeder = "point:" + ",".join(f"{v:.6f}" for v in p)
    pred = model.predict(scene, "", "franka_panda", k=4, seeder=seeder, seed=5)
    return [
        (np.asarray(g["position"]), np.asarray(list(g["joints"].values()))) for g in pred.grasps
    ]


def test_exported_model_predicts_like_the_checkpoint(checkpoint, scene, tmp_path, capsys):
    pin = tmp_path / "default.json"
    pin.write_text(json.dumps({"name": "t", "file": "x.pt"}))
    out = tmp_path / "pkg" / "m.pt"
    export_main(checkpoint, out, pin=pin)
    assert "sha256" in capsys.readouterr().out
    assert out.stat().st_size < checkpoint.stat().st_size  # no optimizer state
    d = json.loads(pin.read_text())
    assert d["file"] == "m.pt" and d["size"] == out.stat().st_size
    assert d["sha256"] == hashlib.sha256(out.read_bytes()).hexdigest()
    # the resolver accepts it as the packaged default under that pin
    p = Pin(d["name"], d["file"], d["size"], d["sha256"])
    assert default_checkpoint(download=False, pin=p, packaged_dir=out.parent) == out
    a, b = _grasps(SeededGrasp.load(checkpoint), scene), _grasps(SeededGrasp.load(out), scene)
    for (pa, ja), (pb, jb) in zip(a, b, strict=True):
        np.testing.assert_allclose(pa, pb, atol=1e-6)
        np.testing.assert_allclose(ja, jb, atol=1e-6)


def test_half_precision_export_is_smaller_and_close(checkpoint, scene, tmp_path):
    full, half = tmp_path / "f.pt", tmp_path / "h.pt"
    export_main(checkpoint, full)
    export_main(checkpoint, half, half=True)
    assert half.stat().st_size < full.stat().st_size
    import torch

    weights = torch.load(half, weights_only=True)["model"]
    assert all(v.dtype != torch.float32 for v in weights.values())
    a, b = _grasps(SeededGrasp.load(full), scene), _grasps(SeededGrasp.load(half), scene)
    assert max(np.abs(pa - pb).max() for (pa, _), (pb, _) in zip(a, b, strict=True)) < 0.02


def test_an_exported_model_cannot_be_resumed(checkpoint, tmp_path):
    from seededgrasp.model.checkpoint import checkpoint_config, load_checkpoint
    from seededgrasp.train.loop import train

    run = tmp_path / "run"
    export_main(checkpoint, run / "checkpoint.pt")
    cfg = checkpoint_config(load_checkpoint(run / "checkpoint.pt"))
    with pytest.raises(SeededGraspError, match="exported model"):
        train(cfg, "synthetic", run, resume=True, progress=False)
    with pytest.raises(SeededGraspError, match="no pin file"):
        export_main(checkpoint, tmp_path / "y.pt", pin=tmp_path / "missing.json")
    assert not (tmp_path / "y.pt").exists()  # nothing written for a bad --pin
