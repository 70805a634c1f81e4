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


def test_version_names_the_release_and_the_packages_that_change_results():
    import importlib.metadata as md

    import seededgrasp

    res = _run("--version")
    assert res.returncode == 0 and res.stderr == ""
    line = res.stdout.strip()
    assert line.startswith(f"seededgrasp {seededgrasp.__version__} (")
    for name in ("mujoco", "torch", "numpy"):
        assert f"{name} {md.version(name)}" in line
    assert "python 3." in line and _run("-V").stdout == res.stdout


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


@pytest.mark.parametrize(
    "make, reason",
    [
        (lambda t: t / "a_folder.png", "give a file path, not a folder"),
        (lambda t: t / "a_file" / "x.png", "a part of the path is a file"),
    ],
)
def test_an_os_error_at_the_output_is_one_line_exit_2(tmp_path, make, reason):
    (tmp_path / "a_folder.png").mkdir()  # a folder named like the PNG it should be
    (tmp_path / "a_file").write_text("x")
    out = make(tmp_path)
    r = _run("grippers", "show", "franka_panda", "--out", str(out))
    assert r.returncode == 2, r.stderr
    assert "Traceback" not in r.stderr
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: ") and reason in lines[0]


@pytest.mark.parametrize(
    "exc",
    [
        IsADirectoryError(21, "Is a directory", "/x"),
        PermissionError(13, "Permission denied", "/root/y"),
        OSError(28, "No space left on device", "/z"),
        OSError("no filename"),
    ],
)
def test_os_error_lines_name_path_and_fix(exc):
    line = cli.os_error_line(exc)
    assert "\n" not in line and ";" in line
    if exc.filename:
        assert line.startswith(exc.filename)


def test_an_interrupt_stops_with_one_line_even_when_a_torn_object_fails_at_exit():
    """A stop (Ctrl-C, or SIGTERM turned into one) can cut an object off mid-construction,
    e.g. a ZipFile inside an .npz read, whose __del__ then fails at exit; the command still
    ends with "interrupted" and exit 130, no traceback."""
    code = """
import sys
from seededgrasp import cli

class Torn:
    def __del__(self):
        raise AttributeError("_writing")  # what an interrupted ZipFile.__init__ leaves

def run(argv):
    cli._keep = Torn()
    raise KeyboardInterrupt

cli.run = run
cli.main(["eval"])
"""
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)
    assert r.returncode == 130 and r.stderr.strip() == "interrupted", r.stderr
