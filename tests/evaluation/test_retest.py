"""``seededgrasp eval-retest``: the lift test again on an every-sample folder's samples.

Known truths: the same grasp in a fresh world gives the same outcome; a ranker that knew
the exact outcomes picks a lifting sample whenever one exists (informed top-1 = pass@K);
a palm moved 30 cm lifts nothing. Resume, refusals and the verifier's pick kinds."""

from __future__ import annotations

import json

import numpy as np
import pytest

from seededgrasp.cli import main
from seededgrasp.errors import SeededGraspError
from seededgrasp.evaluation import runner
from seededgrasp.evaluation.config import EvalConfig
from seededgrasp.evaluation.retest import (
    RetestConfig,
    RetestTrials,
    informed_pick,
    pick_kinds,
    read_folder,
    retest,
)


@pytest.fixture(scope="module")
def every_sample(labelled):
    """The shared every-sample folder and its eval report."""
    folder = labelled[1]
    return folder, json.loads((folder / "report.json").read_text())


def test_the_same_grasp_again_gives_the_same_outcome_and_a_far_one_nothing(every_sample, tmp_path):
    folder, report = every_sample
    s = retest(RetestConfig(folder, tmp_path / "r", shifts=(0.0, 0.3)), progress=False)
    r = s["per_gripper"]["franka_panda"]
    assert r["samples"] == 4 * r["trials"] and r["trials"] >= 2
    assert r["agree"][0] == 1.0  # deterministic physics: as is -> the same outcome
    assert 0 < r["success"] < 1  # the fixture's two top-down grasps of four lift
    src, trials = read_folder(tmp_path / "r")
    assert src == folder
    again = np.concatenate(trials["franka_panda"].again)
    assert again.shape == (r["samples"], 2) and not again[:, 1].any()  # 30 cm away: no lift
    # with exact retests, knowing each rate is knowing the outcome: the informed pick lifts
    # whenever a sample does, so it equals pass@K (and the eval report's pass@K)
    exact = retest(RetestConfig(folder, tmp_path / "e", shifts=(0.0,)), progress=False)
    e = exact["per_gripper"]["franka_panda"]
    assert e["informed_top1"] == e["pass_at_k"] == e["robust_pass_at_k"] > 0
    assert e["pass_at_k"] == pytest.approx(report["per_gripper"]["franka_panda"]["pass_at"]["4"])
    assert e["flaky"] == 0.0


def test_a_rerun_resumes_and_other_settings_are_refused(every_sample, tmp_path, capsys):
    folder, _ = every_sample
    out = tmp_path / "r"
    first = retest(RetestConfig(folder, out, shifts=(1e-6,)), progress=False)
    files = sorted((out / "records").glob("*/*/*.json"))
    stamps = [f.stat().st_mtime_ns for f in files]
    again = retest(RetestConfig(folder, out, shifts=(1e-6,)), progress=False)
    assert again == first and [f.stat().st_mtime_ns for f in files] == stamps
    assert json.loads((out / "retest.json").read_text()) == first
    capsys.readouterr()
    with pytest.raises(SystemExit) as e:
        main(["eval-retest", "--records", str(folder), "--out", str(out), "--shifts", "0.002"])
    err = capsys.readouterr().err.strip()
    assert e.value.code == 2 and "other settings (shifts differ;" in err
    assert len(err.splitlines()) == 1
    with pytest.raises(SeededGraspError, match="no records of allegro; it has franka_panda"):
        retest(RetestConfig(folder, tmp_path / "o2", gripper="allegro"), progress=False)


def test_a_folder_that_is_not_every_sample_is_refused_in_one_line(mini_data, tmp_path, capsys):
    one = tmp_path / "one"
    runner.evaluate(
        EvalConfig(data=mini_data, out=one, policy="canonical", gripper="franka_panda"),
        progress=False,
    )
    for args, says in (
        (["--records", str(one)], "not evaluated with --every-sample"),
        (["--records", str(tmp_path / "none")], "not an eval folder"),
        (["--records", str(one), "--shifts", "-1"], "finite distances >= 0"),
    ):
        capsys.readouterr()
        with pytest.raises(SystemExit) as e:
            main(["eval-retest", *args, "--out", str(tmp_path / "out")])
        err = capsys.readouterr().err.strip()
        assert e.value.code == 2 and says in err and len(err.splitlines()) == 1
    assert not (tmp_path / "out").exists()


def test_informed_picks_and_pick_kinds_on_a_known_case():
    first = [np.array([False, True, True]), np.array([False, False])]
    again = [  # retests at shifts (0, 1 mm)
        np.array([[False, False], [True, False], [False, True]]),  # rates 0, .5, .5
        np.array([[True, True], [False, False]]),  # rates 1, 0 (its first test failed)
    ]
    assert [informed_pick(a) for a in again] == [1, 0]  # ties: the earlier sample
    tr = RetestTrials(first, again, shifts=(0.0, 1e-3))
    assert tr.informed_picks() == [2, 0]  # the moved retest alone decides
    assert RetestTrials(first, again, shifts=(0.0, 0.0)).informed_picks() == [1, 0]
    assert pick_kinds(tr, [2, 0]) == {"robust": 0, "flaky": 2, "fails": 0}
    assert pick_kinds(tr, [0, 1]) == {"robust": 0, "flaky": 0, "fails": 2}
    assert pick_kinds(RetestTrials(first[:1], [np.ones((3, 2), bool)]), [1]) == {
        "robust": 1,
        "flaky": 0,
        "fails": 0,
    }
