"""Messages name the real cause (issue 16, class 7): an existing folder or file is never
reported as missing."""

from __future__ import annotations

from pathlib import Path

import pytest

from seededgrasp.errors import SeededGraspError, missing_path


def test_missing_path_says_what_the_path_is(tmp_path):
    f = tmp_path / "f.txt"
    f.write_text("x")
    assert missing_path(tmp_path, "file") == "is a folder, not a file"
    assert missing_path(f, "folder") == "is a file, not a folder"
    assert missing_path(tmp_path / "nope", "file") == "does not exist"
    assert missing_path(f / "under", "file") == f"does not exist ({f} is a file, not a folder)"


def _loaders():
    from seededgrasp.dataset.stats import dataset_stats
    from seededgrasp.grippers.config import folder_info
    from seededgrasp.objects.folder import read_catalog
    from seededgrasp.scenes import list_dir

    return {
        "objects": lambda p: read_catalog(Path(p)),
        "gripper": folder_info,
        "scenes": list_dir,
        "dataset": dataset_stats,
    }


@pytest.mark.parametrize("name", ["objects", "gripper", "scenes", "dataset"])
def test_folders_given_a_file_say_so(tmp_path, name):
    f = tmp_path / "a_file"
    f.write_text("x")
    with pytest.raises(SeededGraspError) as err:
        _loaders()[name](f)
    msg = str(err.value)
    assert "is a file, not a folder" in msg and "does not exist" not in msg and "\n" not in msg
    with pytest.raises(SeededGraspError, match="does not exist"):
        _loaders()[name](tmp_path / "missing")
