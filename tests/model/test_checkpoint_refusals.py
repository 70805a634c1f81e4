"""Checkpoints that load but are not what they claim (issue 16, class 4): missing keys, NaN
weights, gripper facts that do not cover the model, damaged files; each is one
SeededGraspError line naming the file and what is wrong."""

from __future__ import annotations

import copy
from pathlib import Path

import pytest
import torch
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from seededgrasp.errors import SeededGraspError
from seededgrasp.model.checkpoint import REQUIRED, load_checkpoint, load_sampler
from shared_helpers import refused

SHIPPED = Path(__file__).parents[2] / "src" / "seededgrasp" / "pretrained" / "cpu-small.pt"


@pytest.fixture(scope="module")
def base() -> dict:
    return torch.load(SHIPPED, map_location="cpu", weights_only=True)


def _save(tmp_path: Path, ckpt: dict, name: str = "c.pt") -> Path:
    path = tmp_path / name
    torch.save(ckpt, path)
    return path


def test_the_shipped_checkpoint_passes_its_checks(base):
    assert load_checkpoint(SHIPPED)["step"] == base["step"]


@pytest.mark.parametrize("key", REQUIRED)
def test_missing_keys(tmp_path, base, key):
    ckpt = {k: v for k, v in base.items() if k != key}
    refused(load_checkpoint, _save(tmp_path, ckpt), f"lacks '{key}'")


def _edit(base: dict, fn) -> dict:
    ckpt = copy.copy(base)
    ckpt["model"] = dict(base["model"])
    ckpt["grippers"] = dict(base["grippers"])
    ckpt["config"] = copy.deepcopy(base["config"])
    ckpt["normalizer"] = dict(base["normalizer"])
    fn(ckpt)
    return ckpt


def _poison(value: float):
    def fn(ckpt):
        name = next(k for k, v in ckpt["model"].items() if v.is_floating_point() and v.numel())
        t = ckpt["model"][name].clone()
        t.view(-1)[0] = value
        ckpt["model"][name] = t

    return fn


def _drop_weight(ckpt):
    del ckpt["model"][next(k for k in ckpt["model"] if k != "gripper_xyz")]


EDITS = {
    "nan weight": (_poison(float("nan")), "holds NaN/inf in its model weight"),
    "inf weight": (_poison(float("inf")), "holds NaN/inf in its model weight"),
    "no gripper facts": (
        lambda c: c["grippers"].pop("franka_panda"),
        "has no gripper facts for franka_panda though its model lists franka_panda",
    ),
    "foreign gripper": (
        lambda c: c["grippers"].update(hand=c["grippers"]["allegro"]),
        "has gripper facts for hand, which its model does not list",
    ),
    "broken gripper facts": (
        lambda c: c["grippers"].update(allegro={"joint_limits": []}),
        "has no gripper facts for allegro",
    ),
    "model not tensors": (
        lambda c: c.update(model={"a": 1}),
        "'model' weights that are not a mapping of tensors",
    ),
    "no gripper clouds": (lambda c: c["model"].pop("gripper_xyz"), "gripper_xyz"),
    "negative step": (lambda c: c.update(step=-3), "has step -3"),
    "config lacks model": (lambda c: c["config"].pop("model"), "config this release cannot read"),
    "config out of range": (
        lambda c: c["config"].update(batch_size=0),
        "config that does not check .*--batch-size must be >= 1",
    ),
    "config not a mapping": (lambda c: c.update(config=[1]), "has no config mapping"),
    "normalizer lacks bounds": (lambda c: c["normalizer"].pop("lower"), "broken normalizer"),
    "ema without weights": (lambda c: c.update(ema={"decay": 0.9}), "'ema' entry without"),
}


@pytest.mark.parametrize("case", EDITS)
def test_checkpoints_that_load_but_are_not_what_they_claim(tmp_path, base, case):
    fn, match = EDITS[case]
    refused(load_checkpoint, _save(tmp_path, _edit(base, fn)), match)


def test_weights_that_do_not_fit_the_network(tmp_path, base):
    path = _save(tmp_path, _edit(base, _drop_weight))
    refused(load_sampler, path, "weights do not fit the network")


def test_damaged_files(tmp_path):
    good = SHIPPED.read_bytes()
    for name, blob in {
        "empty.pt": b"",
        "text.pt": b"not a checkpoint",
        "half.pt": good[: len(good) // 2],
        "short.pt": good[:-100],
    }.items():
        path = tmp_path / name
        path.write_bytes(blob)
        refused(load_checkpoint, path, "is not a readable checkpoint")
    torch.save({"weights": torch.zeros(3)}, tmp_path / "other.pt")
    refused(load_checkpoint, tmp_path / "other.pt", "is not a SeededGrasp checkpoint")


def test_a_folder_without_a_checkpoint(tmp_path):
    msg = refused(load_checkpoint, tmp_path, "no checkpoint at")
    assert "does not exist" in msg and "run folder" in msg
    f = tmp_path / "file"
    f.write_text("x")
    assert "is a file, not a folder" in refused(
        load_checkpoint, f / "checkpoint.pt", "no checkpoint at"
    )


@settings(
    max_examples=25, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture]
)
@given(data=st.data())
def test_fuzzed_checkpoint_files_are_one_error_line(tmp_path, data):
    good = SHIPPED.read_bytes()
    blob = bytearray(good[: data.draw(st.integers(0, len(good)))])
    for _ in range(data.draw(st.integers(0, 4))):
        if blob:
            blob[data.draw(st.integers(0, len(blob) - 1))] = data.draw(st.integers(0, 255))
    path = tmp_path / "fuzz.pt"
    path.write_bytes(bytes(blob))
    try:
        load_checkpoint(path)
    except SeededGraspError as exc:
        assert "\n" not in str(exc) and str(path) in str(exc)


@pytest.mark.parametrize(
    ("name", "match"),
    [("gpu", "unknown device 'gpu'"), ("meta", "is not supported"), ("cuda:0", "no usable CUDA")],
)
def test_a_device_this_torch_cannot_use_is_a_one_line_error(name, match):
    if name.startswith("cuda") and torch.cuda.is_available():  # a GPU machine: it loads there
        assert load_sampler(SHIPPED, name).device.type == "cuda"
        return
    with pytest.raises(SeededGraspError, match=match) as err:
        load_sampler(SHIPPED, name)
    assert "\n" not in str(err.value) and "cpu" in str(err.value)
