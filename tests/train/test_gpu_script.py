"""scripts/gpu_train.sh runs end to end from a packed split (on the CPU, for the test)."""

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest
import torch

from seededgrasp.model.config import model_preset
from seededgrasp.representation.spec import GRIPPER_NAMES
from seededgrasp.train.config import train_preset
from seededgrasp.train.loop import build
from seededgrasp.train.synthetic import SyntheticConfig, SyntheticSource
from seededgrasp.train.tensors import load_split

ROOT = Path(__file__).resolve().parents[2]
SHIPPED = ROOT / "src" / "seededgrasp" / "pretrained" / "cpu-small.pt"


@pytest.mark.parametrize("init", [False, True])
def test_gpu_script_trains_and_exports_from_a_pack(tmp_path, init):
    """From scratch on a pack of the three built-ins, or (INIT) a fine-tune of the shipped
    model on a pack of two of them: the model serves the pack's grippers."""
    grippers = ("allegro", "franka_panda") if init else GRIPPER_NAMES
    cfg = train_preset("cpu-small", model=model_preset("cpu-small", grippers=grippers))
    _, specs, _ = build(cfg)
    source = SyntheticSource("train", 0, SyntheticConfig(train_scenes=3, eval_scenes=1), grippers)
    pack = load_split(source, specs, cfg.model.grippers, cfg.model.knn).save(
        tmp_path / "train.npz", specs
    )
    env = dict(os.environ, SEEDEDGRASP_ALLOW_CPU="1", STEPS="2", BATCH="2", M="3", LIMIT_S="120")
    if init:
        env.update(INIT=str(SHIPPED), LR="3e-4", WARMUP="1")
    env["PATH"] = f"{Path(sys.executable).parent}:{env['PATH']}"
    out = tmp_path / "out"
    r = subprocess.run(
        ["bash", str(ROOT / "scripts" / "gpu_train.sh"), str(pack), str(out)],
        cwd=ROOT,
        env=env,
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert r.returncode == 0, r.stderr[-2000:]
    summary = json.loads((out / "gpu_summary.json").read_text())
    assert summary["steps"] == [0, 2] and summary["samples"] == 12
    assert summary["grippers"] == list(grippers)
    model = torch.load(out / "model.pt", weights_only=True)
    assert model["step"] == 2 and tuple(model["config"]["model"]["grippers"]) == grippers
    assert all(v.dtype == torch.float16 for v in model["model"].values() if v.is_floating_point())
    if init:  # two small steps from the shipped weights, not a fresh start
        assert model["config"]["init"] == str(SHIPPED) and model["config"]["lr"] == 3e-4
        shipped = torch.load(SHIPPED, weights_only=True)["model"]
        w, s = model["model"]["cond_proj.weight"].float(), shipped["cond_proj.weight"]
        assert (w - s).abs().max() < 0.01
