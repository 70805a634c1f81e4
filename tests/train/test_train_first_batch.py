"""The run folder is written only once the first batch is drawn (issue 16, class 3)."""

from __future__ import annotations

import pytest
from train_tiny_setup import tiny_config

from seededgrasp.errors import SeededGraspError
from seededgrasp.train.loop import train
from seededgrasp.train.tensor_batch import BatchMaker


def test_a_first_batch_that_fails_leaves_no_run_folder(tmp_path, tiny_source, monkeypatch):
    def fail(self, *args, **kwargs):
        raise SeededGraspError("no batch from this split")

    monkeypatch.setattr(BatchMaker, "draw", fail)
    with pytest.raises(SeededGraspError, match="no batch"):
        train(tiny_config(), tiny_source, tmp_path / "run", progress=False)
    assert not (tmp_path / "run").exists()


def test_the_first_batch_is_the_one_of_its_step(tmp_path, tiny_source):
    """Drawn early, the first batch is still step 0's: two runs agree loss for loss."""
    a = train(tiny_config(steps=3), tiny_source, tmp_path / "a", progress=False)
    b = train(tiny_config(steps=3), tiny_source, tmp_path / "b", progress=False)
    assert a.losses == b.losses and len(a.losses) == 3
