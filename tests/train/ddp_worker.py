"""Run by ``torchrun`` from test_train_ddp.py: a tiny DDP training, weights saved per rank
(argv: OUT [GRIPPER]: with a gripper name, a model of that gripper alone)."""

import dataclasses
import json
import os
import sys
from pathlib import Path

import torch

sys.path.insert(0, str(Path(__file__).parent))
sys.path.insert(0, str(Path(__file__).parents[1]))  # tests/: shared_helpers
from train_tiny_setup import TINY_DATA, tiny_config  # noqa: E402

from seededgrasp.train import distributed  # noqa: E402
from seededgrasp.train.loop import train  # noqa: E402
from seededgrasp.train.synthetic import SyntheticSource  # noqa: E402
from shared_helpers import TINY_MODEL  # noqa: E402

out = Path(sys.argv[1])
grippers = tuple(sys.argv[2:]) or TINY_MODEL.grippers
model = dataclasses.replace(TINY_MODEL, grippers=grippers)
info = distributed.setup()
result = train(
    tiny_config(steps=3, batch_size=2, model=model),
    SyntheticSource("train", 0, TINY_DATA, grippers),
    out,
    progress=False,
)
rank = int(os.environ["RANK"])
torch.save(result.net.state_dict(), out / f"weights_rank{rank}.pt")  # this rank's own weights
(out / f"losses_rank{rank}.json").write_text(json.dumps(result.losses))
distributed.teardown(info)
