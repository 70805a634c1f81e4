"""The command line: user mistakes print one line and exit 2, never a traceback."""

from __future__ import annotations

import subprocess
import sys

import pytest

from seededgrasp import cli
from seededgrasp.errors import SeededGraspError
from seededgrasp.registry import Registry


def _run(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-m", "seededgrasp.cli", *args],
        capture_output=True,
        text=True,
        timeout=120,
    )


def test_unknown_command_is_one_line_exit_2():
    res = _run("fly")
    assert res.returncode == 2
    assert res.stderr.strip().count("\n") == 0
    assert "unknown command 'fly'" in res.stderr and "grippers" in res.stderr
    assert "Traceback" not in res.stderr


def test_help_lists_commands():
    res = _run("--help")
    assert res.returncode == 0
    for name in cli.COMMANDS:
        assert name in res.stdout


def test_objects_list_unknown_set_exit_2():
    res = _run("objects", "list", "nosuchset")
    assert res.returncode == 2
    assert "unknown object set 'nosuchset'" in res.stderr and "Traceback" not in res.stderr


def test_registry_lists_valid_names():
    reg: Registry[int] = Registry("seeder")
    reg.register("label", lambda: 1)
    reg.register("oracle", lambda: 2)
    assert reg.get("oracle") == 2
    with pytest.raises(SeededGraspError, match="unknown seeder 'vlm'; valid names: label, oracle"):
        reg.get("vlm")
