"""The label seeder with the real packaged MiniLM model (loaded offline once per session)."""

from __future__ import annotations

import numpy as np
import pytest

import seededgrasp.seeders as seeders
from seededgrasp.seeders.label import embed, top_centre_index

PARAPHRASES = {
    "white mug": "the coffee cup",
    "green ball": "grab the ball",
    "wooden plank": "the board of wood",
    "dumbbell": "the exercise weight",
    "blue can": "the tin can",
    "orange bowl": "the dish",
    "hammer": "a tool for nails",
}


@pytest.fixture(scope="module")
def label():
    return seeders.get("label")


def test_embeddings_are_real_sentence_vectors():
    v = embed(["a red mug", "a coffee cup", "a tennis ball"])
    assert v.shape == (3, 384)
    assert np.allclose(np.linalg.norm(v, axis=1), 1.0, atol=1e-5)
    assert v[0] @ v[1] > v[0] @ v[2] + 0.1  # mug ~ cup, not ~ ball


def test_label_matches_descriptions_and_paraphrases(label, two_scenes):
    checked = 0
    for scene in two_scenes:
        names = [o.name for o in scene.objects]
        assert len(set(names)) == len(names)
        for obj in scene.objects:
            queries = [obj.description] + (
                [PARAPHRASES[obj.name]] if obj.name in PARAPHRASES else []
            )
            for q in queries:
                seed = label.seed(scene, q)
                assert seed.object_name == obj.name, (q, seed.explanation)
                assert seed.label == obj.label and scene.labels[seed.index] == obj.label
                checked += 1
        assert label.name in seed.seeder and "cosine" in seed.explanation
    assert checked >= 15


def test_label_point_is_on_top_of_the_object(label, scene):
    for obj in scene.objects:
        i = top_centre_index(scene, obj.label)
        pts = scene.points[scene.labels == obj.label]
        assert scene.labels[i] == obj.label
        # among the object's highest points: within the top half of its height
        z = scene.points[i, 2]
        assert z >= pts[:, 2].min() + 0.5 * np.ptp(pts[:, 2]) - 1e-6
        assert (
            np.linalg.norm(scene.points[i, :2] - pts[:, :2].mean(0)) <= np.ptp(pts[:, :2], 0).max()
        )


def test_label_needs_an_instruction(label, scene):
    with pytest.raises(Exception, match="needs an instruction"):
        label.seed(scene, "  ")


def test_loading_the_model_shows_no_bar_and_keeps_the_callers_setting():
    """The packaged MiniLM loads without transformers' "Loading weights" bar on stderr, and
    a caller's own progress-bar setting is as it was afterwards."""
    import subprocess
    import sys

    code = (
        "import transformers\n"
        "from seededgrasp.seeders.label import embed\n"
        "assert embed(['a mug']).shape == (1, 384)\n"
        "print(transformers.utils.logging.is_progress_bar_enabled())\n"
    )
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr
    assert r.stdout.strip() == "True" and "Loading weights" not in r.stderr, r.stderr
