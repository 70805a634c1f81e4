"""Scene-aware approach prior: resting poses read from scenes, cone sampling, recipes."""

import numpy as np

from seededgrasp.dataset.recipes import get_recipe
from seededgrasp.dataset.tasks import plan
from seededgrasp.grasps.candidates import CandidateSampler
from seededgrasp.grasps.synthesize import ScenePrior
from seededgrasp.grippers import load
from seededgrasp.objects import load_set


def test_prior_from_poses_gives_up_axis_and_floor():
    R = np.array([[1.0, 0, 0], [0, 0, -1], [0, 1, 0]])  # object y axis points up in the world
    verts = np.array([[0, -0.02, 0], [0, 0.05, 0], [0.1, 0.0, 0.0]])
    p = ScenePrior.from_poses(R[None], (0, 0, 1), verts)
    np.testing.assert_allclose(p.up[0], R.T @ [0, 0, 1])
    np.testing.assert_allclose(p.floor[0], -0.02)


def test_cone_sampling_stays_in_cone_for_both_strategies():
    obj = load_set("procedural").get(load_set("procedural").ids[0])
    axis, cos_max = np.array([0.0, 0.0, -1.0]), np.sin(0.6)
    for name in ("franka_panda", "allegro"):
        s = CandidateSampler(load(name), obj)
        rng = np.random.default_rng(0)
        dots = [s.sample(rng, (axis, cos_max)).approach @ axis for _ in range(30)]
        assert np.mean(np.array(dots) >= cos_max - 1e-9) >= 0.9, name


def test_recipes_turn_the_prior_on_and_midair_tasks_wait_for_scenes():
    r = get_recipe("tiny")
    assert r.synthesis.scene_prior > 0
    scenes, midair, _ = plan(r)
    outputs = {t.output for t in scenes}
    assert all(t.deps and set(t.deps) <= outputs for t in midair)
    d = get_recipe("default")
    n = {t.params["gripper"]: t.params["synthesis"]["per_object"] for t in plan(d)[1]}
    assert n["robotiq_3finger"] == d.per_object_by_gripper["robotiq_3finger"]
    assert get_recipe("default", per_object=7).synthesis_for("robotiq_3finger").per_object == 7
