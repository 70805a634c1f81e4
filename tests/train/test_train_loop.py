"""Overfitting one batch, checkpoints, exact resume, Ctrl-C, validation and the CLI."""

import json
import re

import numpy as np
import pytest
import torch
from train_tiny_setup import tiny_config

from seededgrasp.errors import SeededGraspError
from seededgrasp.model.checkpoint import build_net, load_checkpoint, load_sampler, save_checkpoint
from seededgrasp.model.config import FlowConfig
from seededgrasp.rng import rng_for
from seededgrasp.train.batch import make_batch
from seededgrasp.train.data import draw_sample
from seededgrasp.train.loop import build, train
from seededgrasp.train.loss import batch_loss
from seededgrasp.train.tensor_batch import BatchMaker
from seededgrasp.train.validate import validate


def test_model_overfits_one_batch(tiny_source):
    cfg = tiny_config()
    net, specs, norm = build(cfg)
    rng = np.random.default_rng(0)
    samples = [draw_sample(tiny_source, rng) for _ in range(8)]
    batch = make_batch(
        samples, specs, cfg.model.grippers, norm, cfg.flow, None, rng, cond_drop=False, knn=16
    )
    opt = torch.optim.Adam(net.parameters(), lr=3e-3)
    losses = []
    for _ in range(150):
        loss = batch_loss(net, batch, cfg.flow, 3)["total"]
        opt.zero_grad()
        loss.backward()
        opt.step()
        losses.append(loss.item())
    assert losses[-1] < losses[0] / 10, (losses[0], losses[-1])


def _weights(net):
    return {k: v.clone() for k, v in net.state_dict().items()}


def test_checkpoint_round_trip_gives_the_same_outputs(tmp_path, tiny_source):
    cfg = tiny_config()
    net, specs, norm = build(cfg)
    torch.nn.init.normal_(net.heads[0].weight)  # non-trivial outputs
    path = save_checkpoint(tmp_path / "c.pt", net, None, cfg, norm, specs, step=7, data="x")
    ckpt = load_checkpoint(path)
    assert ckpt["step"] == 7 and ckpt["normalizer"]["trans_bound"] == cfg.flow.trans_bound
    net2 = build_net(ckpt)
    rng = np.random.default_rng(1)
    batch = make_batch(
        [draw_sample(tiny_source, rng) for _ in range(3)],
        specs,
        cfg.model.grippers,
        norm,
        cfg.flow,
        None,
        rng,
    )
    net.eval()
    torch.testing.assert_close(
        batch_loss(net2, batch, cfg.flow, 3)["total"], batch_loss(net, batch, cfg.flow, 3)["total"]
    )
    s = draw_sample(tiny_source, rng)
    a = load_sampler(path).sample(
        s.scene_points, s.scene_normals, s.scene_curvature, s.seed_index, s.gripper, k=4
    )
    from seededgrasp.model.sampler import GraspSampler

    b = GraspSampler(net, norm, cfg.flow, specs).sample(
        s.scene_points, s.scene_normals, s.scene_curvature, s.seed_index, s.gripper, k=4
    )
    np.testing.assert_allclose(a.palm_position, b.palm_position, atol=1e-6)
    np.testing.assert_allclose(a.joints, b.joints, atol=1e-6)


def test_bad_checkpoints_are_reported(tmp_path):
    with pytest.raises(SeededGraspError, match="no checkpoint"):
        load_checkpoint(tmp_path)
    (tmp_path / "checkpoint.pt").write_bytes(b"not a checkpoint")
    with pytest.raises(SeededGraspError, match="not a readable"):
        load_checkpoint(tmp_path)


def interrupt_at_draw(monkeypatch, n: int) -> None:
    """Ctrl-C while the ``n``-th batch is drawn (``monkeypatch.undo()`` ends it)."""
    draws = []
    real_draw = BatchMaker.draw

    def draw(self, *args, **kwargs):
        draws.append(1)
        if len(draws) == n:
            raise KeyboardInterrupt
        return real_draw(self, *args, **kwargs)

    monkeypatch.setattr(BatchMaker, "draw", draw)


def test_resume_continues_the_same_curve(tmp_path, tiny_source, monkeypatch):
    """Interrupted (here: Ctrl-C while step 3's batch is drawn) and resumed with the same
    settings, a run is bit-identical to one that never stopped, well past the warm-up."""
    cfg = dict(steps=8, checkpoint_every=3, warmup_steps=2)
    full = train(tiny_config(**cfg), tiny_source, tmp_path / "a", progress=False)
    interrupt_at_draw(monkeypatch, 4)
    with pytest.raises(KeyboardInterrupt):
        train(tiny_config(**cfg), tiny_source, tmp_path / "b", progress=False)
    monkeypatch.undo()
    with pytest.raises(SeededGraspError, match="--resume"):
        train(tiny_config(**cfg), tiny_source, tmp_path / "b", progress=False)
    rest = train(tiny_config(**cfg), tiny_source, tmp_path / "b", resume=True, progress=False)
    assert rest.start_step == 3 and rest.end_step == 8
    assert rest.losses == full.losses[3:]  # bit-identical curve
    ca, cb = load_checkpoint(tmp_path / "a"), load_checkpoint(tmp_path / "b")
    assert ca["ema"]["updates"] == cb["ema"]["updates"] == 8
    for wa, wb in ((ca["model"], cb["model"]), (ca["ema"]["weights"], cb["ema"]["weights"])):
        for k in wa:
            torch.testing.assert_close(wa[k], wb[k], rtol=0, atol=0)
    assert (tmp_path / "a" / "config.json").is_file()
    assert any((tmp_path / "a" / "tb").iterdir())
    lines = [json.loads(x) for x in (tmp_path / "a" / "metrics.jsonl").read_text().splitlines()]
    assert {"loss/total", "loss/trans", "loss/rot", "loss/joints", "lr", "samples_per_s"} <= set(
        lines[0]
    )


def test_resume_refuses_other_settings_and_data_but_may_extend(tmp_path, tiny_source, capsys):
    """Only how long to run and how often to save or log may change on --resume; a longer
    --steps re-plans the cosine over the new total (said on stderr), from the saved state."""
    from seededgrasp.train.loop import lr_at

    out = tmp_path / "r"
    train(tiny_config(steps=4), tiny_source, out, progress=False)
    saved = (out / "config.json").read_bytes()
    for kw, name in ((dict(lr=5e-4), "lr=0.001 (given 0.0005)"), (dict(batch_size=2), "batch")):
        with pytest.raises(SeededGraspError, match=re.escape(name)) as err:
            train(tiny_config(steps=4, **kw), tiny_source, out, resume=True, progress=False)
        assert "\n" not in str(err.value) and "its config.json" in str(err.value)
    with pytest.raises(SeededGraspError, match="data=.*given 'synthetic'"):
        train(tiny_config(steps=4), "synthetic", out, resume=True, progress=False)
    assert (out / "config.json").read_bytes() == saved  # nothing rewritten
    capsys.readouterr()
    longer = tiny_config(steps=7, log_every=2)
    rest = train(longer, tiny_source, out, resume=True, progress=False)
    assert rest.start_step == 4 and rest.end_step == 7
    err = capsys.readouterr().err
    assert "re-planned over 7 steps" in err and f"{lr_at(longer, 4):.3g}" in err
    # the planned run had decayed to its floor; the longer plan is back up its cosine
    assert lr_at(longer, 4) > 2 * lr_at(tiny_config(steps=4), 4)


def test_a_run_saved_before_a_config_field_existed_resumes(tmp_path, tiny_source):
    """A field added since (here target_grippers) had its default in the older run: the
    run resumes; a value other than the default is still another run."""
    out = tmp_path / "r"
    train(tiny_config(steps=2), tiny_source, out, progress=False)
    path = out / "checkpoint.pt"
    ckpt = torch.load(path, weights_only=False)
    del ckpt["config"]["target_grippers"]  # as written before the field existed
    torch.save(ckpt, path)
    with pytest.raises(SeededGraspError, match=r"target_grippers=\(\) \(given \('allegro',\)\)"):
        cfg = tiny_config(steps=3, target_backoff=0.01, target_grippers=("allegro",))
        train(cfg, tiny_source, out, resume=True, progress=False)
    rest = train(tiny_config(steps=3), tiny_source, out, resume=True, progress=False)
    assert rest.start_step == 2 and rest.end_step == 3


def test_ctrl_c_writes_a_checkpoint(tmp_path, tiny_source, monkeypatch):
    cfg = tiny_config(steps=100, checkpoint_every=50, batch_size=2)
    interrupt_at_draw(monkeypatch, 4)
    with pytest.raises(KeyboardInterrupt):
        train(cfg, tiny_source, tmp_path, progress=False)
    assert load_checkpoint(tmp_path)["step"] == 3


def test_validation_reports_errors_per_gripper(tiny_eval_source):
    cfg = tiny_config()
    net, specs, norm = build(cfg)
    res = validate(net, tiny_eval_source, specs, norm, cfg)
    assert set(res) == {"franka_panda", "robotiq_3finger", "allegro"}
    for r in res.values():
        assert np.isfinite([r["loss"], r["trans_err"], r["joint_err"]]).all()
        assert r["trans_err"] > 0 and r["joint_err"] >= 0
        # 4 analytic grasps per object (several share a palm, turned): a finite floor that
        # an untrained net stays above
        assert 0 <= r["trans_floor"] < r["trans_err"]
    # an untrained net (zero velocity) leaves the samples near the canonical start: the palm
    # error is at least the gap between the start and the nearest ground-truth palm
    assert res["allegro"]["trans_err"] > 0.005


def test_batches_depend_only_on_seed_rank_and_step(tiny_source):
    a = draw_sample(tiny_source, rng_for("train-batch", 0, 0, 5))
    b = draw_sample(tiny_source, rng_for("train-batch", 0, 0, 5))
    np.testing.assert_array_equal(a.palm_position, b.palm_position)
    assert FlowConfig().guidance == 1.1 and FlowConfig().step == 0.2
