"""``seededgrasp grippers list|show``."""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest
from PIL import Image

from seededgrasp.cli import run
from seededgrasp.errors import SeededGraspError


def test_list(capsys):
    run(["grippers", "list"])
    out = capsys.readouterr().out
    for name, joints in (("allegro", 16), ("franka_panda", 2), ("robotiq_3finger", 11)):
        assert any(line.split()[:2] == [name, str(joints)] for line in out.splitlines())


def test_show_prints_joints_and_writes_png(tmp_path, capsys):
    out = tmp_path / "panda.png"
    run(
        ["grippers", "show", "franka_panda", "--out", str(out), "--width", "160", "--height", "120"]
    )
    text = capsys.readouterr().out
    assert "panda_finger_joint1" in text and "0.0400" in text
    image = np.asarray(Image.open(out).convert("RGB"), dtype=np.float64)
    assert image.shape == (240, 320, 3)
    assert image.var() > 0
    left, right = image[:, :160], image[:, 160:]
    assert np.abs(left - right).mean() > 0.1  # open and closed differ


def test_show_refuses_an_out_path_that_is_not_a_png(tmp_path):
    r = subprocess.run(
        [sys.executable, "-c", "from seededgrasp.cli import main; main()", "grippers", "show"]
        + ["allegro", "--out", "x.txt"],
        capture_output=True,
        text=True,
        cwd=tmp_path,
        timeout=120,
    )
    assert r.returncode == 2 and r.stderr.strip().count("\n") == 0, r.stderr
    assert "ending in .png" in r.stderr and not (tmp_path / "x.txt").exists()


def test_cli_import_does_not_render():
    code = (
        "import sys, seededgrasp.grippers.cli; "
        "assert 'seededgrasp.grippers.render' not in sys.modules, 'render imported'"
    )
    subprocess.run([sys.executable, "-c", code], check=True)


def test_show_refuses_view_sizes_outside_the_range(tmp_path):
    for flag, value in (
        ("--width", "0"),
        ("--width", "-5"),
        ("--height", "15"),
        ("--width", "2049"),
    ):
        with pytest.raises(SeededGraspError, match=f"{flag} {value} is outside 16..2048") as err:
            run(["grippers", "show", "franka_panda", "--out", str(tmp_path / "x.png"), flag, value])
        assert "libegl1" not in str(err.value)
    assert not (tmp_path / "x.png").exists()


def test_show_renders_past_the_default_framebuffer(tmp_path, capsys):
    """641 px once hit MuJoCo's 640-px offscreen buffer (and advised installing EGL)."""
    out = tmp_path / "wide.png"
    run(["grippers", "show", "franka_panda", "--out", str(out), "--width", "641", "--height", "16"])
    assert f"wrote {out}" in capsys.readouterr().out
    image = np.asarray(Image.open(out).convert("RGB"))
    assert image.shape == (32, 1282, 3) and image.std() > 0
