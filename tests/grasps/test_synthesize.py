"""Mid-air synthesis: candidates, determinism across calls, index ranges and processes."""

from __future__ import annotations

import json

import numpy as np
import pytest
from grasp_helpers import BOX

import seededgrasp.grippers as grippers
from seededgrasp.geometry import quat_to_matrix
from seededgrasp.grasps.candidates import CandidateSampler, HandGeometry
from seededgrasp.grasps.config import SynthesisConfig
from seededgrasp.grasps.mgg import read_mgg
from seededgrasp.grasps.synthesize import SynthesizeArgs, synthesize_command, synthesize_object
from seededgrasp.objects import load_set
from seededgrasp.parallel import process_pool
from seededgrasp.rng import rng_for

FAST = SynthesisConfig(axis_test_duration=0.3, contact_settle_time=0.5)


def test_antipodal_candidates_straddle_the_box():
    g = grippers.load("franka_panda")
    s = CandidateSampler(g, BOX)
    assert s.strategy == "antipodal"
    h = HandGeometry(g)
    rng = rng_for("cand")
    for _ in range(20):
        c = s.sample(rng)
        R = quat_to_matrix(c.quat)
        centre = c.pos + R @ (h.approach * (h.tip - 0.02))
        pair = R @ h.finger_axis
        # the pair axis is a box axis and the approach is perpendicular to it
        assert np.isclose(np.abs(pair).max(), 1, atol=1e-6)
        assert abs((R @ h.approach) @ pair) < 1e-9
        # the pair midpoint is on the box's mid-plane across that axis (width <= opening)
        k = int(np.argmax(np.abs(pair)))
        assert abs(centre[k]) < 0.025 and 2 * BOX.collision[0].size[k] <= h.opening


@pytest.mark.parametrize("name", ["robotiq_3finger", "allegro"])
def test_normal_candidates_face_the_object(name):
    g = grippers.load(name)
    ball = load_set("procedural").get("p03_green_ball")
    s = CandidateSampler(g, ball)
    assert s.strategy == "normal"
    rng = rng_for("normal", name)
    for _ in range(20):
        c = s.sample(rng)
        R = quat_to_matrix(c.quat)
        palm = c.pos + R @ g.palm_point
        approach = R @ g.approach_axis
        r = np.linalg.norm(palm)
        assert 0.035 - 5e-4 <= r <= 0.035 + 0.015 + 1e-6  # standoff off the (tessellated) surface
        assert approach @ (-palm / r) > np.cos(0.25 + 1e-6)  # towards the ball, within jitter


def test_synthesize_object_arrays_and_determinism():
    a = synthesize_object("franka_panda", "procedural", "p07_purple_cube", 3, 7, FAST)
    assert a["pose"].shape == (3, 7) and a["joints"].shape == (3, 2)
    assert a["axis_pass"].shape == (3, 6) and a["passed"].dtype == bool
    np.testing.assert_array_equal(a["passed"], a["axis_pass"].all(axis=1))
    np.testing.assert_allclose(np.linalg.norm(a["pose"][:, 3:], axis=1), 1, atol=1e-9)
    assert a["passed"].sum() >= 2  # a small cube between the Panda's fingers is easy
    b = synthesize_object("franka_panda", "procedural", "p07_purple_cube", 3, 7, FAST)
    for k in a:
        np.testing.assert_array_equal(a[k], b[k])
    # a shard of indices 1..2 equals rows 1..2 of the full run
    part = synthesize_object("franka_panda", "procedural", "p07_purple_cube", 2, 7, FAST, start=1)
    for k in a:
        np.testing.assert_array_equal(a[k][1:], part[k])
    # another seed gives other grasps
    c = synthesize_object("franka_panda", "procedural", "p07_purple_cube", 3, 8, FAST)
    assert not np.allclose(a["pose"], c["pose"])


def _in_worker(args):
    return synthesize_object(*args)


def test_same_rows_in_a_spawned_process():
    args = ("robotiq_3finger", "procedural", "p03_green_ball", 2, 3, FAST)
    here = synthesize_object(*args)
    with process_pool(1) as pool:
        there = pool.submit(_in_worker, args).result()
    for k in here:
        np.testing.assert_array_equal(here[k], there[k])
    assert here["passed"].any()


def test_synthesize_command_writes_mgg_files_and_resumes(tmp_path, capsys):
    args = SynthesizeArgs(
        gripper="franka_panda",
        objects="procedural",
        out=tmp_path,
        per_object=2,
        ids=("p07_purple_cube",),
        synthesis=FAST,
    )
    done = synthesize_command(args)
    f = tmp_path / "franka_panda-p07_purple_cube.json"
    g = read_mgg(f)
    assert len(g) == 2 and g.gripper == "franka_panda" and g.object_id == "p07_purple_cube"
    assert done["p07_purple_cube"] == (int(g.passed.sum()), 2)
    direct = synthesize_object("franka_panda", "procedural", "p07_purple_cube", 2, 0, FAST)
    np.testing.assert_allclose(g.pose, direct["pose"])
    np.testing.assert_array_equal(g.passed, direct["passed"])
    cfg = json.loads((tmp_path / "config.json").read_text())
    assert cfg["config"]["synthesis"]["per_object"] == 2
    before = f.stat().st_mtime_ns
    synthesize_command(args)  # resumed: nothing left to do
    assert f.stat().st_mtime_ns == before
