"""Shared fixtures: one stand-in dataset built once per session (inline, a few seconds)."""

from __future__ import annotations

import shutil
from pathlib import Path

import pytest
from dataset_helpers import standin_recipe

from seededgrasp.dataset.runner import build


@pytest.fixture(scope="session")
def built(tmp_path_factory) -> Path:
    root = tmp_path_factory.mktemp("built") / "ds"
    report = build(standin_recipe(), root, backend="inline", progress=False)
    assert report.complete, report.summary()
    return root


@pytest.fixture
def built_copy(built, tmp_path) -> Path:
    """A private copy of the session dataset, free to damage."""
    dst = tmp_path / "ds"
    shutil.copytree(built, dst)
    return dst
