"""EMA weights: the update against a slow reference, what checkpoints store, resume, export."""

import pytest
import torch
from train_tiny_setup import tiny_config

from seededgrasp.errors import SeededGraspError
from seededgrasp.model.checkpoint import build_net, load_checkpoint
from seededgrasp.pretrained.export import export_checkpoint
from seededgrasp.train.ema import ema_of, ema_state, load_ema_state, warmup_decay
from seededgrasp.train.loop import train


def test_warmup_decay_starts_low_and_reaches_the_set_decay():
    assert warmup_decay(0.999, 0) == pytest.approx(0.1)
    assert warmup_decay(0.999, 10) == pytest.approx(11 / 20)
    assert warmup_decay(0.999, 100_000) == 0.999


def test_ema_follows_the_reference_recursion():
    torch.manual_seed(0)
    net = torch.nn.Linear(3, 2)
    ema = ema_of(net, 0.9)
    weights = [torch.randn(2, 3) for _ in range(30)]
    ref = None
    for i, w in enumerate(weights):
        with torch.no_grad():
            net.weight.copy_(w)
        ema.update_parameters(net)
        d = min(0.9, (1 + i) / (10 + i))
        ref = w.clone() if ref is None else d * ref + (1 - d) * w  # first update copies
    torch.testing.assert_close(ema.module.weight, ref)
    assert not torch.allclose(ema.module.weight, weights[-1])
    # a saved state restores the average and the update count
    other = ema_of(torch.nn.Linear(3, 2), 0.9)
    load_ema_state(other, ema_state(ema))
    assert int(other.n_averaged) == 30
    torch.testing.assert_close(other.module.weight, ema.module.weight)


def test_checkpoints_sample_with_the_ema_and_export_keeps_only_it(tmp_path, tiny_source):
    res = train(tiny_config(steps=5, ema_decay=0.99), tiny_source, tmp_path / "ema", progress=False)
    ckpt = load_checkpoint(tmp_path / "ema")
    assert ckpt["ema"]["updates"] == 5
    raw, avg = ckpt["model"], ckpt["ema"]["weights"]
    for k, v in res.sampling_net.state_dict().items():
        torch.testing.assert_close(v, avg[k], rtol=0, atol=0)
    assert any(not torch.equal(raw[k], avg[k]) for k in raw)
    for k, v in build_net(ckpt).state_dict().items():
        torch.testing.assert_close(v, avg[k], rtol=0, atol=0)
    facts = export_checkpoint(tmp_path / "ema", tmp_path / "m.pt")
    shipped = torch.load(facts["file"], weights_only=True)
    assert shipped["ema"] is None and shipped["extra"]["weights"] == "ema"
    for k, v in shipped["model"].items():
        torch.testing.assert_close(v, avg[k], rtol=0, atol=0)

    train(tiny_config(steps=5, ema_decay=0.0), tiny_source, tmp_path / "raw", progress=False)
    ckpt = load_checkpoint(tmp_path / "raw")
    assert ckpt["ema"] is None
    for k, v in build_net(ckpt).state_dict().items():
        torch.testing.assert_close(v, ckpt["model"][k], rtol=0, atol=0)


@pytest.mark.parametrize("decay", [1.0, -0.1])
def test_ema_decay_outside_0_1_is_refused(decay):
    with pytest.raises(SeededGraspError, match="--ema-decay"):
        tiny_config(ema_decay=decay)
