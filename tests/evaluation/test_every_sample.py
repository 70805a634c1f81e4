"""``seededgrasp eval --every-sample``: every one of the K grasps is lift-tested, the first
is the trial's outcome, and the report adds pass@k and what initial penetrations hit."""

from __future__ import annotations

import itertools
import json

import numpy as np
import pytest
from eval_helpers import three_kinds

from seededgrasp.errors import SeededGraspError
from seededgrasp.evaluation import runner
from seededgrasp.evaluation.config import EvalConfig
from seededgrasp.evaluation.policies import ModelPolicy
from seededgrasp.evaluation.report import REPORT_MD, penetration_hits
from seededgrasp.evaluation.stats import pass_at_k

K = 4  # three_kinds gives four kinds of grasp


@pytest.fixture(scope="module")
def every(mini_data, tmp_path_factory):
    out = tmp_path_factory.mktemp("every")
    cfg = EvalConfig(
        data=mini_data,
        out=out,
        policy="model",
        checkpoint=out / "unused",
        trials_per_scene=2,
        samples=K,
        every_sample=True,
    )
    summary = runner.evaluate(cfg, policy=ModelPolicy(three_kinds, K), progress=False)
    trials = [
        t
        for p in sorted((out / "records").rglob("*.json"))
        for t in json.loads(p.read_text())["trials"]
    ]
    return out, summary, trials


def test_every_sample_is_tested_and_the_first_is_the_outcome(every):
    _, summary, trials = every
    assert trials and all(len(t["samples"]) == K for t in trials)
    for t in trials:
        s = t["samples"]
        assert (s[0]["success"], s[0]["failure"]) == (t["success"], t["failure"])
        assert s[0]["failure"] == "no_contact" and s[1]["failure"] == "initial_penetration"
        assert s[1]["penetrated"] == "table" and s[1]["penetration"] > 0.01
        assert s[0]["grasp"] == t["grasp"]
    assert summary["per_gripper"]["franka_panda"]["successes"] == 0  # the far grasp is first


def test_pass_at_k_is_the_mean_over_trials(every):
    out, summary, trials = every
    e = summary["per_gripper"]["franka_panda"]
    assert set(e["pass_at"]) == {"1", "2", "4"} and e["samples_tested"] == K * len(trials)
    counts = [sum(x["success"] for x in t["samples"]) for t in trials]
    assert any(counts), "the top-down grasps should lift in this fixture"
    for k in (1, 2, 4):
        assert e["pass_at"][str(k)] == pytest.approx(np.mean([pass_at_k(K, c, k) for c in counts]))
    assert e["pass_at"]["4"] >= e["pass_at"]["2"] >= e["pass_at"]["1"]
    assert e["penetration_hits"]["table"]["count"] >= len(trials)
    md = (out / REPORT_MD).read_text()
    assert "pass@4 %" in md and "what the hand starts inside" in md


@pytest.mark.parametrize("n, c", [(5, 0), (5, 2), (6, 3), (4, 4), (7, 1)])
def test_pass_at_k_matches_enumerating_every_subset(n, c):
    outcomes = [True] * c + [False] * (n - c)
    for k in range(1, n + 1):
        subsets = list(itertools.combinations(outcomes, k))
        assert pass_at_k(n, c, k) == pytest.approx(np.mean([any(s) for s in subsets]))
    with pytest.raises(ValueError):
        pass_at_k(3, 4, 1)


def test_penetration_hits_names_table_target_and_neighbour():
    def trial(into, depth):
        return {
            "object": "box",
            "failure": "initial_penetration",
            "details": {"penetrated": into, "penetration": depth},
        }

    hits = penetration_hits(
        [
            trial("table", 0.02),
            trial("box", 0.004),
            trial("can", 0.01),
            trial("can", 0.03),
            {"object": "box", "failure": "no_contact"},
        ]
    )
    assert [hits[k]["count"] for k in ("table", "target", "neighbour")] == [1, 1, 2]
    assert hits["neighbour"]["median_mm"] == pytest.approx(20.0)
    assert hits["target"]["median_mm"] == pytest.approx(4.0)


def test_every_sample_is_for_the_model_policy(mini_data, tmp_path):
    with pytest.raises(SeededGraspError, match="--every-sample"):
        EvalConfig(data=mini_data, out=tmp_path / "o", every_sample=True)


def test_a_verifier_file_is_for_the_model_policy(mini_data, tmp_path):
    with pytest.raises(SeededGraspError, match="--verifier v.pt ranks a model's samples"):
        EvalConfig(data=mini_data, out=tmp_path / "o", verifier="v.pt")
    assert EvalConfig(data=mini_data, out=tmp_path / "o", verifier="none").policy == "ground-truth"


def test_the_report_names_the_verifier_actually_used(mini_data, tmp_path):
    from seededgrasp.evaluation.runner import verifier_used

    def c(**kw):
        base = dict(data=mini_data, out=tmp_path / "o", policy="model", checkpoint=tmp_path / "g")
        return EvalConfig(**{**base, **kw})

    assert verifier_used(c(samples=1, verifier="v.pt")) is None  # one sample: nothing to rank
    assert verifier_used(c(samples=8, verifier="none")) is None
    assert verifier_used(c(samples=8, verifier="v.pt")) == "v.pt"
    assert verifier_used(c(samples=8)) is None  # auto, and no generator file to match a pin


def test_the_report_records_the_refinement_it_measured(every, mini_data, tmp_path):
    import dataclasses

    from seededgrasp.predict.refine import RefineConfig

    assert every[1]["refine_config"] is None  # not refined: nothing to record
    cfg = EvalConfig(
        data=mini_data,
        out=tmp_path / "r",
        policy="model",
        checkpoint=tmp_path / "unused",
        trials_per_scene=1,
        refine=True,
    )
    summary = runner.evaluate(cfg, policy=ModelPolicy(three_kinds, 1), progress=False)
    assert summary["refine_config"] == dataclasses.asdict(RefineConfig())
    assert summary["refine_config"]["open_fraction"] == 1.0  # the measured default
    saved = json.loads((tmp_path / "r" / "report.json").read_text())
    assert saved["refine_config"] == summary["refine_config"]


def test_refinement_settings_reach_the_policy_the_report_and_the_resume_check(
    every, mini_data, tmp_path, monkeypatch
):
    import dataclasses

    from seededgrasp.errors import SeededGraspError
    from seededgrasp.predict.refine import RefineConfig

    half = RefineConfig(open_fraction=0.5)
    seen = []
    monkeypatch.setattr(runner, "make_policy", lambda name, **kw: seen.append(kw) or name)
    monkeypatch.setattr(runner, "_policies", {})

    def c(**kw):
        base = dict(data=mini_data, out=tmp_path / "h", policy="model", checkpoint=tmp_path / "g")
        return EvalConfig(**{**base, "trials_per_scene": 1, **kw})

    runner.policy_for(c(refine=True, refinement=half))
    runner.policy_for(c(refine=True))
    runner.policy_for(c(refine=False, refinement=half))
    assert [kw["refine"] for kw in seen] == [half, RefineConfig(), None]

    summary = runner.evaluate(
        c(refine=True, refinement=half), policy=ModelPolicy(three_kinds, 1), progress=False
    )
    assert summary["refine_config"] == dataclasses.asdict(half)
    with pytest.raises(SeededGraspError, match="refinement differ"):
        runner.evaluate(c(refine=True), policy=ModelPolicy(three_kinds, 1), progress=False)
