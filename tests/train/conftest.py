"""Fixtures: tiny synthetic sources (configs in train_tiny_setup.py)."""

import pytest
from train_tiny_setup import TINY_DATA

from seededgrasp.train.synthetic import SyntheticSource


@pytest.fixture()
def tiny_source():
    return SyntheticSource("train", seed=0, cfg=TINY_DATA)


@pytest.fixture()
def tiny_eval_source():
    return SyntheticSource("eval", seed=0, cfg=TINY_DATA)
