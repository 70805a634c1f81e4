"""Remake a built dataset's first train scenes with this environment's MuJoCo and say whether
they come out bit for bit the same (docs/dataset.md, "Which MuJoCo").

    MUJOCO_GL=egl python scripts/remake_scenes.py /path/to/dataset [--count 5]

A scene that differs means this install simulates the drop differently from the one that
built the dataset: do not resume that build or compare runs across the two.
"""

from __future__ import annotations

import argparse
import json
import tempfile
from pathlib import Path

import mujoco
import numpy as np

from seededgrasp.dataset.recipes import get_recipe, stored_recipe
from seededgrasp.dataset.tasks import TaskContext, plan, scene_task
from seededgrasp.scenes import load


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("dataset", type=Path)
    ap.add_argument("--count", type=int, default=5)
    a = ap.parse_args()
    desc = json.loads((a.dataset / "dataset.json").read_text())
    recipe = get_recipe(desc["recipe"])
    if stored_recipe(desc["recipe_config"]) != recipe.to_dict():
        raise SystemExit(f"{a.dataset} was built with a changed {desc['recipe']!r} recipe")
    tasks = [t for s in plan(recipe) for t in s if t.kind == "scene"][: a.count]
    print(f"MuJoCo {mujoco.__version__} here; the build recorded {desc.get('mujoco', 'none')}")
    same = 0
    with tempfile.TemporaryDirectory() as tmp:
        for t in tasks:
            scene_task(t, TaskContext(Path(tmp), recipe.seed, t))
            new, old = load(Path(tmp) / t.output), load(a.dataset / t.output)
            p, q = (np.array([o.pos for o in s.objects]) for s in (new, old))
            if (
                p.shape == q.shape
                and np.array_equal(p, q)
                and np.array_equal(new.points, old.points)
            ):
                same += 1
                print(f"{t.key}: identical")
            else:
                gap = f"{1e3 * np.abs(p - q).max():.2f} mm" if p.shape == q.shape else "objects"
                print(f"{t.key}: differs (largest object move {gap})")
    print(f"{same} of {len(tasks)} scenes identical")


if __name__ == "__main__":
    main()
