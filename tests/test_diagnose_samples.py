"""scripts/diagnose_samples.py: a user mistake is one error line and exit 2, with no output."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def test_missing_checkpoint_is_one_line_and_writes_nothing(tmp_path):
    ckpt = ROOT / "src" / "seededgrasp" / "pretrained" / "cpu-small.pt"
    out = tmp_path / "d.json"
    for data, checkpoint, names in (
        (tmp_path / "nope", ckpt, "dataset folder"),
        (tmp_path, tmp_path / "none.pt", "no checkpoint"),
    ):
        r = subprocess.run(
            [sys.executable, str(ROOT / "scripts" / "diagnose_samples.py"), "--data", str(data),
             "--checkpoint", str(checkpoint), "--out", str(out)],
            capture_output=True, text=True,
        )  # fmt: skip
        assert r.returncode == 2, r.stderr
        lines = r.stderr.strip().splitlines()
        assert len(lines) == 1 and lines[0].startswith("error: ") and names in lines[0]
        assert not out.exists()
