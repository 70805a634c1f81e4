"""A scene with one tiny object still yields the full cloud (table ring widened as needed)."""

from __future__ import annotations

import numpy as np

from seededgrasp.labels import TABLE
from seededgrasp.objects import ObjectSet, load_set
from seededgrasp.scenes.drop import DropConfig
from seededgrasp.scenes.generate import SceneConfig, make_scene


def test_single_die_scene_has_2048_points():
    ycb = load_set("ycb")
    die = "062_dice"  # 1.7 cm: too few object and nearby-table points for 2048 at first
    one = ObjectSet("die", [die], ycb.get, {die: ycb.entry(die)})
    made = make_scene(
        one, "ycb", seed=0, index=0, cfg=SceneConfig(drop=DropConfig(min_objects=1, max_objects=1))
    )
    assert made.arrays is not None, made.failures
    pts, labels = made.arrays["points"], made.arrays["labels"]
    assert pts.shape == (2048, 3) and np.isfinite(pts).all()
    assert (labels != TABLE).sum() > 20  # the die is in the cloud
