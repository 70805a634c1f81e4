"""`export-model` writes the same bytes for the same checkpoint, so its SHA-256 pin is
reproducible (the verifier's generator pin depends on it)."""

from __future__ import annotations

from pathlib import Path

import torch

from seededgrasp.io import sha256_file
from seededgrasp.model.checkpoint import load_checkpoint, write_torch
from seededgrasp.pretrained.export import export_checkpoint

SHIPPED = Path(__file__).parents[2] / "src" / "seededgrasp" / "pretrained" / "cpu-small.pt"


def test_two_exports_of_one_checkpoint_are_byte_identical(tmp_path):
    a = export_checkpoint(SHIPPED, tmp_path / "a" / "cpu-small.pt")
    b = export_checkpoint(SHIPPED, tmp_path / "b" / "other-name.pt")
    assert a["sha256"] == b["sha256"] == sha256_file(tmp_path / "b" / "other-name.pt")
    data = (tmp_path / "a" / "cpu-small.pt").read_bytes()
    assert b".tmp" not in data[:4096]  # no temp file name in the archive's record names
    got, want = load_checkpoint(tmp_path / "a" / "cpu-small.pt"), load_checkpoint(SHIPPED)
    assert got["step"] == want["step"] and got["model"].keys() == want["model"].keys()
    for k, v in want["model"].items():
        assert torch.equal(got["model"][k], v), k


def test_write_torch_is_atomic_and_deterministic(tmp_path):
    obj = {"w": torch.arange(6.0).reshape(2, 3), "n": 3}
    p, q = write_torch(tmp_path / "x.pt", obj), write_torch(tmp_path / "y.pt", obj)
    assert p.read_bytes() == q.read_bytes()
    assert sorted(f.name for f in tmp_path.iterdir()) == ["x.pt", "y.pt"]  # no temp left
    back = torch.load(p, weights_only=True)
    assert torch.equal(back["w"], obj["w"]) and back["n"] == 3
