"""Pinned mid-air grasps: packed from a build, restored into a new one, refused when stale."""

from __future__ import annotations

import dataclasses
import json

import numpy as np
import pytest
from dataset_helpers import standin_recipe

from seededgrasp.dataset import pinned
from seededgrasp.dataset.runner import build
from seededgrasp.dataset.store import find_shards, read_shard
from seededgrasp.errors import SeededGraspError


def _arrays(root, sub):
    return {p.relative_to(root).as_posix(): read_shard(p) for p in find_shards(root, sub)}


def test_a_build_from_the_pin_equals_the_synthesized_build(built, tmp_path, monkeypatch):
    npz, side = pinned.pack_midair(built, tmp_path / "pins")
    doc = json.loads(side.read_text())
    assert doc["recipe_config"] == standin_recipe().to_dict()
    want_mid = _arrays(built, "midair")
    assert set(doc["shards"]) == set(want_mid) and want_mid
    # a fresh build with the pin synthesizes no mid-air shard and ends identical
    monkeypatch.setattr(pinned, "PIN_DIR", tmp_path / "pins")
    root = tmp_path / "fresh"
    report = build(standin_recipe(), root, backend="inline", progress=False)
    assert report.complete and report.restored == len(want_mid)
    assert "restored from the recipe's pin" in report.summary()
    for sub in ("midair", "inscene"):
        got, want = _arrays(root, sub), _arrays(built, sub)
        assert set(got) == set(want)
        for rel in want:
            for name in want[rel]:
                np.testing.assert_array_equal(got[rel][name], want[rel][name])
    # a rerun restores nothing more
    assert build(standin_recipe(), root, backend="inline", progress=False).restored == 0


def test_a_pin_of_another_recipe_or_a_damaged_pin_is_not_used(built, tmp_path):
    folder = tmp_path / "pins"
    npz, _ = pinned.pack_midair(built, folder)
    other = dataclasses.replace(standin_recipe(), seed=7)
    assert pinned.restore_midair(other, tmp_path / "a", folder) == 0
    assert not (tmp_path / "a" / "midair").exists()
    npz.write_bytes(npz.read_bytes()[:-10])
    with pytest.raises(SeededGraspError, match="SHA-256"):
        pinned.restore_midair(standin_recipe(), tmp_path / "b", folder)
    assert not (tmp_path / "b" / "midair").exists()


def test_packing_a_folder_that_is_not_a_dataset_is_refused(tmp_path):
    with pytest.raises(SeededGraspError, match="not a dataset folder"):
        pinned.pack_midair(tmp_path, tmp_path / "pins")


def test_the_shipped_default_pin_matches_the_default_recipe_and_restores(tmp_path):
    """The pin in the package is found for today's `default` recipe (a recipe change
    would silently orphan it), its archive matches its SHA-256, and every shard it lists
    comes back complete through the store."""
    from seededgrasp.dataset.pinned import _sha256, find_pin, restore_midair
    from seededgrasp.dataset.recipes import get_recipe
    from seededgrasp.dataset.runner import output_done

    recipe = get_recipe("default")
    found = find_pin(recipe)
    assert found is not None
    npz, doc = found
    assert _sha256(npz) == doc["sha256"]
    assert any(k.startswith("midair/franka_panda/") for k in doc["shards"])
    assert restore_midair(recipe, tmp_path) == len(doc["shards"])
    assert all(output_done(tmp_path, "midair", rel) for rel in doc["shards"])
    assert restore_midair(recipe, tmp_path) == 0  # nothing left to restore
