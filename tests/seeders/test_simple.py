"""pixel / point / oracle seeders and the spec parser."""

from __future__ import annotations

import json

import numpy as np
import pytest
from seeder_helpers import on_object_pixel, table_pixel

import seededgrasp.seeders as seeders
from seededgrasp.errors import SeededGraspError


def test_get_parses_specs_and_lists_names_on_error():
    assert seeders.get("pixel:500,250").name == "pixel:500,250"
    assert seeders.get("point:0.1,-0.2,0.03").name == "point:0.1,-0.2,0.03"
    with pytest.raises(
        SeededGraspError, match="valid: pixel:Y,X, point:X,Y,Z, label, oracle, vlm:gemini"
    ):
        seeders.get("magic")
    for bad, msg in [
        ("pixel:1", "2 comma-separated"),
        ("pixel:a,b", "2 comma-separated"),
        ("pixel:1200,3", "outside 0..1000"),
        ("point:1,2", "3 comma-separated"),
        ("vlm", "name the VLM provider"),
        ("vlm:claude", "unknown VLM provider"),
        ("label:x", "takes no argument"),
        ("oracle", "seed_indices"),
    ]:
        with pytest.raises(SeededGraspError, match=msg):
            seeders.get(bad)
    with pytest.raises(SeededGraspError, match="unexpected keyword"):
        seeders.get("pixel:1,2", colour="red")
    assert "vlm:ollama" in seeders.names()


def test_pixel_seeder_projects_like_the_scene(scene):
    y, x = on_object_pixel(scene, 3)
    seed = seeders.get(f"pixel:{y},{x}").seed(scene, "")
    hit = scene.pixel_to_point(y, x)
    assert (seed.index, seed.label) == (hit.index, 3) and seed.pixel == (y, x)
    assert seed.object == scene.objects[3].id and seed.seeder.startswith("pixel:")
    assert json.loads(json.dumps(seed.to_json()))["label"] == 3
    ty, tx = table_pixel(scene)
    with pytest.raises(SeededGraspError, match="seed off every object.*the table"):
        seeders.get(f"pixel:{ty},{tx}").seed(scene, "")
    loose = seeders.get(f"pixel:{ty},{tx}", require_object=False).seed(scene, "")
    assert loose.label == -1 and loose.object is None


def test_point_seeder_snaps_to_the_nearest_cloud_point(scene):
    i = int(np.flatnonzero(scene.labels == 1)[5])
    target = scene.points[i] + np.array([0.001, -0.001, 0.0005])
    seed = seeders.get("point:" + ",".join(map(str, target))).seed(scene, "")
    d = np.linalg.norm(scene.points - target, axis=1)
    assert seed.index == int(np.argmin(d)) and seed.distance == pytest.approx(d.min())
    assert seed.label == scene.labels[seed.index]
    # its pixel is where the BEV camera sees it
    assert seed.pixel == pytest.approx(tuple(scene.point_to_pixel(seed.point)))
    table = int(np.flatnonzero(scene.labels == -1)[0])
    with pytest.raises(SeededGraspError, match="seed off every object"):
        seeders.get("point:" + ",".join(map(str, scene.points[table]))).seed(scene, "")
    with pytest.raises(SeededGraspError, match="from the nearest cloud point"):
        seeders.get("point:5,5,5").seed(scene, "")


def test_oracle_picks_a_ground_truth_seed(scene):
    idx = np.flatnonzero(scene.labels == 2)[:8]
    oracle = seeders.get("oracle", seed_indices=idx)
    picks = {oracle.seed(scene, "", rng=np.random.default_rng(s)).index for s in range(40)}
    assert picks <= set(idx.tolist()) and len(picks) > 1
    again = [oracle.seed(scene, "", rng=np.random.default_rng(3)).index for _ in range(2)]
    assert again[0] == again[1]  # seeded
    first = seeders.get("oracle", seed_indices=idx, pick="first").seed(scene, "")
    assert first.index == idx[0] and first.label == 2 and "ground-truth" in first.explanation
    with pytest.raises(SeededGraspError, match="needs rng"):
        oracle.seed(scene, "")
    with pytest.raises(SeededGraspError, match="0..2047"):
        seeders.get("oracle", seed_indices=[5000], pick="first").seed(scene, "")
