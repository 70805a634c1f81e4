"""The shipped manifest matches the reference tree; verify passes on it and catches changes."""

from __future__ import annotations

import shutil

import pytest
from assets_helpers import SHARED

from seededgrasp import cli
from seededgrasp.assets import manifest as mf
from seededgrasp.errors import SeededGraspError

PANDA = "grippers/franka_panda"


def test_shipped_manifest_is_current():
    """manifest.json is what scripts/make_manifest.py makes from the reference tree now."""
    assert mf.build(SHARED) == mf.load()


def test_manifest_covers_the_three_grippers_and_every_ycb_object():
    man = mf.load()
    paths = {e.path for e in man.entries}
    for folder in mf.MGG_FOLDERS:
        assert any(p.startswith(f"grippers/{folder}/") for p in paths), folder
    ids = sorted(p.name for p in (SHARED / "objects" / "ycb").iterdir() if p.is_dir())
    for oid in ids:
        assert {
            f"objects/ycb/{oid}/textured.obj",
            f"objects/ycb/{oid}/collision_vhacd.obj",
        } <= paths
    pinned = [
        e.source["url"] for e in man.entries if "raw.githubusercontent" in e.source.get("url", "")
    ]
    assert pinned and all(f"/{mf.MGG_COMMIT}/" in u for u in pinned)
    assert len(mf.MGG_COMMIT) == 40 and mf.MGG_COMMIT.startswith("ee00ac4")


def test_packaged_catalog_is_the_reference_one():
    entry = mf.load().by_path()["objects/ycb/catalog.json"]
    assert mf.sha256_bytes(mf.packaged_bytes(entry.source["resource"])) == entry.sha256


def test_strip_mtl_drops_only_material_lines():
    obj = b"# c\nmtllib a.mtl\nv 0 0 0\n  usemtl m\nf 1 1 1\n"
    assert mf.strip_mtl(obj) == b"# c\nv 0 0 0\nf 1 1 1\n"
    assert mf.strip_mtl(b"v 1 2 3\n") == b"v 1 2 3\n"


def test_verify_passes_on_the_reference_tree():
    result = mf.verify(SHARED)
    assert result.problems == []
    assert len(result.ok) == len(mf.load().entries)


def test_verify_detects_modified_missing_and_truncated_files(tmp_path, capsys):
    shutil.copytree(SHARED / PANDA, tmp_path / PANDA)
    flipped = tmp_path / PANDA / "franka_panda.urdf"
    data = bytearray(flipped.read_bytes())
    data[-20] ^= 0x20  # same size
    flipped.write_bytes(bytes(data))
    truncated = tmp_path / PANDA / "meshes" / "collision" / "hand.obj"
    truncated.write_bytes(truncated.read_bytes()[:-1])
    (tmp_path / PANDA / "LICENSE.txt").unlink()
    result = mf.verify(tmp_path, only=[PANDA])
    assert result.wrong_hash == [f"{PANDA}/franka_panda.urdf"]
    assert result.wrong_size == [f"{PANDA}/meshes/collision/hand.obj"]
    assert result.missing == [f"{PANDA}/LICENSE.txt"]
    assert len(result.ok) == len(mf.load().select([PANDA])) - 3
    with pytest.raises(SystemExit) as exit_:
        cli.main(["assets", "verify", "--root", str(tmp_path), "--only", PANDA])
    assert exit_.value.code == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("error: asset root fails verification") and "\n" not in err
    assert "1 missing" in err and "1 wrong size" in err and "1 wrong sha256" in err


def test_verify_reports_a_locally_derived_file_as_derived(tmp_path):
    folder = "objects/ycb/013_apple"
    shutil.copytree(SHARED / folder, tmp_path / folder)
    (tmp_path / folder / "collision_vhacd.obj").write_text("o convex_0\nv 0 0 0\n")
    result = mf.verify(tmp_path, only=[folder])
    assert result.problems == [] and result.derived == [f"{folder}/collision_vhacd.obj"]
    (tmp_path / folder / "collision_vhacd.obj").unlink()
    assert mf.verify(tmp_path, only=[folder]).missing == [f"{folder}/collision_vhacd.obj"]


def test_only_that_matches_nothing_is_an_error():
    with pytest.raises(SeededGraspError, match="matches no file"):
        mf.load().select(["grippers/no_such_hand"])


def test_verify_of_a_missing_root_is_an_error(tmp_path):
    with pytest.raises(SeededGraspError, match="is not a folder"):
        mf.verify(tmp_path / "nope")
