"""Two CPU processes on gloo under torchrun: finite losses, identical weights on both ranks."""

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import torch


def _torchrun(out: Path, *grippers: str) -> subprocess.CompletedProcess:
    worker = Path(__file__).parent / "ddp_worker.py"
    env = dict(os.environ, OMP_NUM_THREADS="1")
    cmd = [sys.executable, "-m", "torch.distributed.run", "--standalone", "--nproc_per_node=2"]
    proc = subprocess.run(
        [*cmd, str(worker), str(out), *grippers],
        env=env,
        capture_output=True,
        text=True,
        timeout=240,
    )
    assert proc.returncode == 0, proc.stderr[-3000:]
    return proc


def test_two_process_ddp(tmp_path):
    _torchrun(tmp_path)
    losses = [json.loads((tmp_path / f"losses_rank{r}.json").read_text()) for r in (0, 1)]
    assert all(len(x) == 3 and np.isfinite(x).all() for x in losses)
    assert losses[0] != losses[1]  # the ranks saw different batches
    w0 = torch.load(tmp_path / "weights_rank0.pt", weights_only=True)
    w1 = torch.load(tmp_path / "weights_rank1.pt", weights_only=True)
    assert w0.keys() == w1.keys()
    for k in w0:
        torch.testing.assert_close(w0[k], w1[k], rtol=0, atol=0)
    fresh = torch.load(tmp_path / "checkpoint.pt", weights_only=True)["model"]
    assert all(torch.equal(fresh[k], w0[k]) for k in w0)  # the checkpoint holds those weights


def test_one_gripper_ddp_trains_without_a_stride_warning(tmp_path):
    """A one-gripper model's query row gets its gradient as a strided row of the robot
    tokens; DDP's "Grad strides do not match" warning for those D numbers is not shown."""
    proc = _torchrun(tmp_path, "franka_panda")
    assert "Grad strides" not in proc.stderr, proc.stderr[-2000:]
    losses = json.loads((tmp_path / "losses_rank0.json").read_text())
    assert len(losses) == 3 and np.isfinite(losses).all()
