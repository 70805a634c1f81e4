"""The Ray backend on a local instance makes the same shards as the local backend."""

from __future__ import annotations

import os
import sys
from pathlib import Path

import pytest
import ray  # the optional extra; the test environment installs it
from dataset_helpers import standin_recipe
from test_runner import assert_same_dataset

from seededgrasp.dataset.runner import build


@pytest.fixture(scope="module")
def local_ray():
    """One local Ray instance for the module (its start-up is the slow part)."""
    env = {"PYTHONPATH": os.pathsep.join([str(Path(__file__).parent), *sys.path])}
    ray.init(
        num_cpus=2,
        include_dashboard=False,
        log_to_driver=False,
        object_store_memory=80 * 1024**2,
        runtime_env={"env_vars": env},
    )
    yield
    ray.shutdown()


def test_ray_backend_gives_identical_shards(local_ray, built, tmp_path):
    root = tmp_path / "ray"
    report = build(standin_recipe(), root, workers=2, backend="ray", progress=False)
    assert report.complete, report.summary()
    assert_same_dataset(root, built)
    # a killed Ray worker is reported as interrupted; the rerun finishes the same dataset
    root2 = tmp_path / "ray2"
    root2.mkdir()
    (root2 / "KILL").write_text("franka_panda/p03_green_ball\n")
    first = build(standin_recipe(), root2, workers=2, backend="ray", progress=False)
    assert ("midair", "franka_panda/p03_green_ball") in first.interrupted
    (root2 / "KILL").unlink()
    assert build(standin_recipe(), root2, workers=2, backend="ray", progress=False).complete
    assert_same_dataset(root2, built)
