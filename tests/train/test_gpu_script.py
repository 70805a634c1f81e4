"""scripts/gpu_train.sh runs end to end from a packed split (on the CPU, for the test)."""

import json
import os
import subprocess
import sys
from pathlib import Path

import torch

from seededgrasp.train.config import train_preset
from seededgrasp.train.loop import build
from seededgrasp.train.synthetic import SyntheticConfig, SyntheticSource
from seededgrasp.train.tensors import load_split

ROOT = Path(__file__).resolve().parents[2]


def test_gpu_script_trains_and_exports_from_a_pack(tmp_path):
    cfg = train_preset("cpu-small")
    _, specs, _ = build(cfg)
    source = SyntheticSource("train", 0, SyntheticConfig(train_scenes=3, eval_scenes=1))
    pack = load_split(source, specs, cfg.model.grippers, cfg.model.knn).save(
        tmp_path / "train.npz", specs
    )
    env = dict(os.environ, SEEDEDGRASP_ALLOW_CPU="1", STEPS="2", BATCH="2", M="3", LIMIT_S="120")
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
    model = torch.load(out / "model.pt", weights_only=True)
    assert model["step"] == 2
    assert all(v.dtype == torch.float16 for v in model["model"].values() if v.is_floating_point())
