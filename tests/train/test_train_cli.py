"""`seededgrasp train --data synthetic --config cpu-small --out RUN --steps N [--resume]`."""

import json

import pytest
import tyro

from seededgrasp.errors import SeededGraspError
from seededgrasp.train.checkpoint import load_checkpoint
from seededgrasp.train.cli import main


def test_cli_trains_resumes_and_validates(tmp_path, capsys):
    run = tmp_path / "run"
    args = ["--data", "synthetic", "--config", "cpu-small", "--out", str(run), "--batch-size", "2",
            "--no-progress"]
    tyro.cli(main, args=args + ["--steps", "1", "--val-every", "0"])
    assert load_checkpoint(run)["step"] == 1
    tyro.cli(main, args=args + ["--steps", "2", "--resume"])
    ckpt = load_checkpoint(run)
    assert ckpt["step"] == 2 and ckpt["config"]["preset"] == "cpu-small"
    assert ckpt["config"]["model"]["point_dim"] == 128
    saved = json.loads((run / "config.json").read_text())
    assert saved["config"]["steps"] == 2 and saved["config"]["batch_size"] == 2
    out = capsys.readouterr().out
    assert "trained steps 1..2" in out and "trans_err" in out  # validation at the end


def test_cli_rejects_unknown_data(tmp_path):
    with pytest.raises(SeededGraspError, match="neither 'synthetic'"):
        main(data=str(tmp_path / "nope"), out=tmp_path / "run", steps=1, progress=False)
