"""``seededgrasp verifier train | evaluate`` on labels from every-sample eval folders: the
verifier file is written, pinned to the generator, and refuses one-grasp records."""

from __future__ import annotations

import json

import pytest
from eval_helpers import three_kinds

from seededgrasp.cli import main
from seededgrasp.evaluation import runner
from seededgrasp.evaluation.config import EvalConfig
from seededgrasp.evaluation.policies import ModelPolicy
from seededgrasp.model.checkpoint import checkpoint_sha256
from seededgrasp.predict.verify import Verifier
from shared_helpers import tiny_checkpoint


def test_train_then_evaluate(labelled, tmp_path, capsys):
    ckpt, labels = labelled
    out = tmp_path / "v"
    with pytest.raises(SystemExit) as e:
        main(["verifier", "train", "--out", str(out), "--labels", str(labels), "--epochs", "3"])
    assert e.value.code in (0, None)
    info = json.loads((out / "train.json").read_text())
    assert info["samples"] == 4 * 6 and info["positives"] >= 6  # two top-down grasps lift
    assert info["trained_grippers"] == ["franka_panda"]
    v = Verifier.load(out / "verifier.pt", checkpoint_sha256(ckpt))  # pinned to this generator
    assert v.knows("franka_panda") and (out / "verifier.pt").stat().st_size < 2_000_000
    capsys.readouterr()
    with pytest.raises(SystemExit):
        main(
            [
                "verifier",
                "evaluate",
                "--verifier",
                str(out / "verifier.pt"),
                "--records",
                str(labels),
                "--out",
                str(tmp_path / "m.json"),
            ]
        )
    (m,) = json.loads((tmp_path / "m.json").read_text())["rows"]
    assert m["gripper"] == "franka_panda" and m["ranked_by"] == "verifier"
    assert m["pass_at"]["4"] == pytest.approx(m["pass_at_k"])
    assert m["trials"] == 6 and m["rank0_success"] == 0.0  # the far grasp comes first
    assert m["pass_at_k"] >= m["top1_success"] > 0 and 0.5 < m["roc_auc"] <= 1
    assert "AUC" in capsys.readouterr().out


def test_one_grasp_records_are_refused_in_one_line(mini_data, labelled, tmp_path, capsys):
    ckpt, _ = labelled
    plain = tmp_path / "plain"
    cfg = EvalConfig(data=mini_data, out=plain, policy="model", checkpoint=ckpt, trials_per_scene=1)
    runner.evaluate(cfg, policy=ModelPolicy(three_kinds, 1), progress=False)
    with pytest.raises(SystemExit) as e:
        main(["verifier", "train", "--out", str(tmp_path / "v"), "--labels", str(plain)])
    err = capsys.readouterr().err.strip()
    assert e.value.code == 2 and "--every-sample" in err and len(err.splitlines()) == 1


def test_the_same_labels_and_seed_give_the_same_verifier(labelled):
    from seededgrasp.train.verifier import VerifierTrainConfig, train_verifier

    _, labels = labelled
    a, b = (
        train_verifier([labels], VerifierTrainConfig(epochs=2), progress=False) for _ in range(2)
    )
    for (ka, va), (kb, vb) in zip(
        a.net.state_dict().items(), b.net.state_dict().items(), strict=True
    ):
        assert ka == kb and va.equal(vb)


def test_net_settings_from_the_command_line_reach_the_saved_config(labelled, tmp_path):
    """--hand-points and --contact-steps set the saved net's features; the file scores
    the labels' features of that config (one (S,) P(lift) per sample)."""
    from seededgrasp.train.verifier import read_labels

    ckpt, labels = labelled
    out = tmp_path / "h"
    with pytest.raises(SystemExit):
        main(
            [
                "verifier", "train", "--out", str(out), "--labels", str(labels),
                "--epochs", "1", "--hand-points", "16", "--contact-steps", "2",
            ]
        )  # fmt: skip
    v = Verifier.load(out / "verifier.pt", checkpoint_sha256(ckpt))
    assert (v.cfg.hand_points, v.cfg.contact_steps) == (16, 2)
    f = read_labels([labels], v.cfg).features
    assert f.hand.shape[1:] == (16, 6) and f.contact.shape[1] == 16
    p = v.score_features(f)
    assert p.shape == (4 * 6,) and ((p > 0) & (p < 1)).all()


def test_an_ensemble_averages_its_nets_logits_and_round_trips(labelled, tmp_path, capsys):
    """--members 2 fits two nets (seeds 0 and 1); the file keeps both, and P(lift) is the
    sigmoid of their mean logit. combine joins single-net files of one generator."""
    import numpy as np
    import torch

    from seededgrasp.model.verifier import VerifierConfig
    from seededgrasp.predict.verify import Features
    from seededgrasp.train.verifier import read_labels

    ckpt, labels = labelled
    out = tmp_path / "ens"
    args = ["verifier", "train", "--out", str(out), "--labels", str(labels), "--epochs", "2"]
    with pytest.raises(SystemExit):
        main([*args, "--members", "2"])
    v = Verifier.load(out / "verifier.pt", checkpoint_sha256(ckpt))
    assert len(v.nets) == 2 and len(v.info["members"]) == 1 and v.info["members"][0]["seed"] == 1
    a, b = (dict(n.state_dict()) for n in v.nets)
    assert any(not a[k].equal(b[k]) for k in a)  # two different fits
    f = read_labels([labels], v.cfg).features
    x = [torch.from_numpy(getattr(f, k)) for k in Features.KEYS]
    with torch.inference_mode():
        mean = torch.stack([n(*x) for n in v.nets]).mean(0)
    np.testing.assert_allclose(v.score_features(f), torch.sigmoid(mean).numpy(), rtol=1e-5)

    one = tmp_path / "one"
    with pytest.raises(SystemExit):
        main([*args[:2], "--out", str(one), *args[4:]])  # one net, seed 0: the first member
    single = Verifier.load(one / "verifier.pt")
    assert len(single.nets) == 1
    with pytest.raises(SystemExit):
        main(
            [
                "verifier",
                "combine",
                "--verifiers",
                str(one / "verifier.pt"),
                str(out / "verifier.pt"),
                "--out",
                str(tmp_path / "c.pt"),
            ]
        )
    c = Verifier.load(tmp_path / "c.pt", checkpoint_sha256(ckpt))
    assert len(c.nets) == 3 and c.knows("franka_panda")
    for k, val in single.net.state_dict().items():
        assert c.nets[0].state_dict()[k].equal(val)
    # a verifier of another config does not join: one line, exit 2
    other = Verifier(
        [type(v.net)(VerifierConfig(grippers=v.cfg.grippers, contact_steps=0))],
        v.generator_sha256,
    ).save(tmp_path / "other.pt")
    capsys.readouterr()
    with pytest.raises(SystemExit) as e:
        main(
            [
                "verifier",
                "combine",
                "--verifiers",
                str(other),
                str(one / "verifier.pt"),
                "--out",
                str(tmp_path / "bad.pt"),
            ]
        )
    err = capsys.readouterr().err.strip()
    assert e.value.code == 2 and "another config" in err and len(err.splitlines()) == 1
    assert not (tmp_path / "bad.pt").exists()


def test_combine_scopes_a_files_nets_to_the_grippers_named(labelled, tmp_path, capsys):
    """--grippers all franka_panda: the second file's nets join for the Panda only; a
    gripper no net scores is not known; bad entries are one line, exit 2, no file."""
    import numpy as np

    from seededgrasp.model.verifier import VerifierConfig, VerifierNet
    from seededgrasp.train.verifier import read_labels

    ckpt, labels = labelled
    sha = checkpoint_sha256(ckpt)
    trained = {"trained_grippers": ["allegro", "franka_panda"]}
    a = Verifier(VerifierNet(VerifierConfig()), sha, trained).save(tmp_path / "a.pt")
    b = Verifier([VerifierNet(VerifierConfig())] * 2, sha, trained).save(tmp_path / "b.pt")
    out = tmp_path / "c.pt"
    args = ["verifier", "combine", "--verifiers", str(a), str(b), "--out", str(out)]
    with pytest.raises(SystemExit):
        main([*args, "--grippers", "all", "franka_panda"])
    c = Verifier.load(out, sha)
    assert c.net_grippers == [None, ("franka_panda",), ("franka_panda",)]
    assert c.knows("franka_panda") and c.knows("allegro") and not c.knows("robotiq_3finger")
    info = c.info["combined_from"]
    assert [m["grippers"] for m in info] == ["all", ["franka_panda"]]
    f = read_labels([labels], c.cfg).features  # the Panda's samples: all three nets
    three = Verifier([*Verifier.load(a).nets, *Verifier.load(b).nets], sha)
    np.testing.assert_array_equal(c.score_features(f), three.score_features(f))
    for bad, says in ((["all", "pandas"], "use all or names"), (["all"], "one per file")):
        capsys.readouterr()
        with pytest.raises(SystemExit) as e:
            main([*args[:-1], str(tmp_path / "bad.pt"), "--grippers", *bad])
        err = capsys.readouterr().err.strip()
        assert e.value.code == 2 and says in err and len(err.splitlines()) == 1
        assert not (tmp_path / "bad.pt").exists()


def test_combine_narrows_the_scopes_an_ensemble_already_has(labelled, tmp_path, capsys):
    """An entry narrows each net's own scope, never widens it: an Allegro-only net of an
    ensemble stays Allegro-only under ``franka_panda,allegro`` and is left out under
    ``franka_panda`` (it would score nothing), so the Panda's ensemble is unchanged."""
    from seededgrasp.model.verifier import VerifierConfig, VerifierNet

    ckpt, _ = labelled
    sha = checkpoint_sha256(ckpt)
    trained = {"trained_grippers": ["allegro", "franka_panda"]}
    nets = [VerifierNet(VerifierConfig()) for _ in range(2)]
    a = Verifier(nets, sha, trained, [None, ("allegro",)]).save(tmp_path / "a.pt")
    b = Verifier(VerifierNet(VerifierConfig()), sha, trained).save(tmp_path / "b.pt")
    for entry, want, n_a in (
        ("franka_panda,allegro", [("franka_panda", "allegro"), ("allegro",), None], 2),
        ("franka_panda", [("franka_panda",), None], 1),
    ):
        out = tmp_path / f"c{n_a}.pt"
        with pytest.raises(SystemExit) as e:
            main(["verifier", "combine", "--verifiers", str(a), str(b), "--out", str(out),
                  "--grippers", entry, "all"])  # fmt: skip
        assert e.value.code == 0
        c = Verifier.load(out, sha)
        assert c.net_grippers == want
        assert c.members("franka_panda") == [0, len(want) - 1]
        assert [m["nets"] for m in c.info["combined_from"]] == [n_a, 1]
    only = Verifier(nets[0], sha, trained, [("allegro",)]).save(tmp_path / "only.pt")
    with pytest.raises(SystemExit) as e:
        main(["verifier", "combine", "--verifiers", str(only), str(only), "--out",
              str(tmp_path / "x.pt"), "--grippers", "franka_panda", "franka_panda"])  # fmt: skip
    assert e.value.code == 2 and "leaves no net" in capsys.readouterr().err
    assert not (tmp_path / "x.pt").exists()


def test_combine_for_a_fine_tuned_generator_joins_nets_of_the_one_before(
    labelled, tmp_path, capsys
):
    """Files trained for two generators are refused, unless --generator names the one the
    ensemble is for and some file was trained for it; the pin is then that generator's."""
    from seededgrasp.model.verifier import VerifierConfig, VerifierNet

    ckpt, _ = labelled
    tuned = tiny_checkpoint(tmp_path / "tuned.pt", seed=1)
    old, new = checkpoint_sha256(ckpt), checkpoint_sha256(tuned)
    assert old != new
    a = Verifier(VerifierNet(VerifierConfig()), old).save(tmp_path / "a.pt")
    b = Verifier(VerifierNet(VerifierConfig()), new).save(tmp_path / "b.pt")
    out = tmp_path / "c.pt"
    args = ["verifier", "combine", "--verifiers", str(a), str(b), "--out", str(out)]
    for extra, says in (([], "--generator CKPT"), (["--generator", str(ckpt)], None)):
        capsys.readouterr()
        with pytest.raises(SystemExit) as e:
            main([*args, *extra])
        if says:  # two generators, none named: one line, exit 2, no file
            err = capsys.readouterr().err.strip()
            assert e.value.code == 2 and says in err and len(err.splitlines()) == 1
            assert not out.exists()
    assert Verifier.load(out, old).generator_sha256 == old  # --generator the first one's
    with pytest.raises(SystemExit):
        main([*args, "--generator", str(tuned)])
    c = Verifier.load(out, new)
    assert len(c.nets) == 2
    assert [m["generator_sha256"] for m in c.info["combined_from"]] == [old, new]
    other = tiny_checkpoint(tmp_path / "other.pt", seed=2)
    capsys.readouterr()
    with pytest.raises(SystemExit) as e:
        main([*args[:-1], str(tmp_path / "d.pt"), "--generator", str(other)])
    err = capsys.readouterr().err.strip()
    assert e.value.code == 2 and "none of --verifiers was trained for" in err
    assert not (tmp_path / "d.pt").exists()


def test_evaluate_with_retests_says_what_the_verifiers_picks_are(labelled, tmp_path):
    """With exact retests (shift 0) a pick either lifts every time or never, so the robust
    picks are the top-1's lifts, and the informed top-1 is pass@K."""
    from seededgrasp.evaluation.retest import RetestConfig, retest
    from seededgrasp.model.verifier import VerifierConfig, VerifierNet

    ckpt, labels = labelled
    v = Verifier(VerifierNet(VerifierConfig()), checkpoint_sha256(ckpt)).save(tmp_path / "v.pt")
    retest(RetestConfig(labels, tmp_path / "r", shifts=(0.0,)), progress=False)
    out = tmp_path / "sel.json"
    args = ["--verifier", str(v), "--records", str(labels), "--retests", str(tmp_path / "r")]
    with pytest.raises(SystemExit):
        main(["verifier", "evaluate", *args, "--out", str(out)])
    (row,) = json.loads(out.read_text())["rows"]
    r = row["retest"]
    assert r["trials"] == row["trials"] and r["top1_success"] == row["top1_success"]
    assert r["picks"]["flaky"] == 0 and r["picks"]["robust"] + r["picks"]["fails"] == r["trials"]
    assert r["picks"]["robust"] == round(r["top1_success"] * r["trials"])
    assert r["informed_top1"] == pytest.approx(row["pass_at_k"])
    # a retest still under way (its first scene not done yet) scores the trials it has
    first = sorted((tmp_path / "r" / "records").glob("*/*/*.json"))[0]
    gone = len(json.loads(first.read_text())["trials"])
    first.unlink()
    with pytest.raises(SystemExit):
        main(["verifier", "evaluate", *args, "--out", str(out)])
    (part,) = json.loads(out.read_text())["rows"]
    assert part["retest"]["trials"] == r["trials"] - gone and gone > 0


def test_compare_scores_candidates_on_the_same_samples_as_evaluating_each(
    labelled, tmp_path, capsys
):
    """--compare B A: B's rows are what evaluating B alone gives, A's are the main rows; a
    missing candidate is one line, exit 2, before any work."""
    _, labels = labelled
    files = {}
    for name, seed in (("a", 0), ("b", 3)):
        out = tmp_path / name
        args = ["--out", str(out), "--labels", str(labels), "--epochs", "2", "--seed", str(seed)]
        with pytest.raises(SystemExit):
            main(["verifier", "train", *args])
        files[name] = str(out / "verifier.pt")

    def evaluate(*args):
        out = tmp_path / f"m{len(list(tmp_path.glob('m*.json')))}.json"
        with pytest.raises(SystemExit) as e:
            main(["verifier", "evaluate", "--records", str(labels), "--out", str(out), *args])
        assert e.value.code in (0, None)
        return json.loads(out.read_text())

    both = evaluate("--verifier", files["a"], "--compare", files["b"], files["a"])
    alone = evaluate("--verifier", files["b"])
    assert "compared" not in alone
    by = {c["verifier"]: c["rows"] for c in both["compared"]}
    assert by[files["b"]] == alone["rows"] and by[files["a"]] == both["rows"]
    assert both["compared"][0]["info"]["size_bytes"] > 0
    capsys.readouterr()
    with pytest.raises(SystemExit) as e:
        main(
            [
                "verifier",
                "evaluate",
                "--verifier",
                files["a"],
                "--records",
                str(labels),
                "--compare",
                str(tmp_path / "nope.pt"),
            ]
        )
    err = capsys.readouterr().err.strip()
    assert e.value.code == 2 and "nope.pt does not exist" in err and len(err.splitlines()) == 1


def test_labels_of_several_generators_train_one_verifier_pinned_to_the_named_one(
    labelled, tmp_path, capsys
):
    """A fine-tune's verifier may learn from its predecessors' labels too: refused without
    --checkpoint, pinned to it with, refused for a generator that labelled none; a scene's
    samples from every folder share one held-out id."""
    import shutil

    import numpy as np

    from seededgrasp.model.verifier import VerifierConfig
    from seededgrasp.train.verifier import read_labels

    ckpt, labels = labelled
    tuned = tiny_checkpoint(tmp_path / "tuned.pt", seed=1)
    theirs = tmp_path / "labels-tuned"  # the same trials, as if the fine-tune had made them
    shutil.copytree(labels, theirs)
    cfg = json.loads((theirs / "config.json").read_text())
    cfg["config"]["checkpoint"] = str(tuned)
    (theirs / "config.json").write_text(json.dumps(cfg))
    out = tmp_path / "v"
    args = ["verifier", "train", "--out", str(out), "--labels", str(labels), str(theirs)]
    args += ["--epochs", "2"]
    for extra, says in (([], "--checkpoint"), (["--checkpoint", str(tmp_path / "o.pt")], None)):
        if extra:
            tiny_checkpoint(tmp_path / "o.pt", seed=2)
            says = "none of the label folders was made with"
        capsys.readouterr()
        with pytest.raises(SystemExit) as e:
            main([*args, *extra])
        err = capsys.readouterr().err.strip()
        assert e.value.code == 2 and says in err and len(err.splitlines()) == 1, err
        assert not (out / "verifier.pt").exists()
    with pytest.raises(SystemExit) as e:
        main([*args, "--checkpoint", str(tuned)])
    assert e.value.code in (0, None)
    v = Verifier.load(out / "verifier.pt", checkpoint_sha256(tuned))
    assert v.info["samples"] == 2 * 4 * 6 and v.info["generator"] == str(tuned)
    both = read_labels([labels, theirs], VerifierConfig(grippers=("franka_panda",)))
    one = read_labels([labels], VerifierConfig(grippers=("franka_panda",)))
    half = len(one)
    assert np.array_equal(both.scene[:half], both.scene[half:])  # same scenes, same ids
    assert np.array_equal(both.scene[:half], one.scene)


def test_init_fine_tunes_a_verifiers_own_nets_and_refuses_what_it_cannot_keep(
    labelled, tmp_path, capsys
):
    """--init: the file's two nets, trained further on the labels (same scopes, same
    config, a record of what it started from); --members or another generator's file is
    one line, exit 2, and no file."""
    ckpt, labels = labelled
    args = ["verifier", "train", "--labels", str(labels), "--epochs", "2"]
    with pytest.raises(SystemExit):
        main([*args, "--out", str(tmp_path / "ens"), "--members", "2", "--hand-points", "16"])
    start = tmp_path / "ens" / "verifier.pt"
    with pytest.raises(SystemExit) as e:
        main([*args, "--out", str(tmp_path / "ft"), "--init", str(start), "--lr", "1e-4"])
    assert e.value.code in (0, None)
    v0, v = (
        Verifier.load(p, checkpoint_sha256(ckpt)) for p in (start, tmp_path / "ft" / "verifier.pt")
    )
    assert len(v.nets) == 2 and v.cfg == v0.cfg and v.net_grippers == v0.net_grippers
    info = json.loads((tmp_path / "ft" / "train.json").read_text())
    assert info["fine_tuned_from"]["file"] == str(start) and info["samples"] == 2 * 4 * 6
    assert info["args"]["lr"] == 1e-4 and [n["tuned"] for n in info["nets"]] == [True, True]
    assert [n["epochs"][0]["epoch"] for n in info["nets"]] == [0, 0]  # the start, scored
    for bad, why in (
        (["--members", "2"], "leave out"),
        (["--hand-points", "32"], "leave out"),
    ):
        capsys.readouterr()
        with pytest.raises(SystemExit) as e:
            main([*args, "--out", str(tmp_path / "x"), "--init", str(start), *bad])
        err = capsys.readouterr().err.strip()
        assert e.value.code == 2 and why in err and len(err.splitlines()) == 1
    other = Verifier(v0.nets, "b" * 64).save(tmp_path / "other.pt")
    with pytest.raises(SystemExit) as e:
        main([*args, "--out", str(tmp_path / "x"), "--init", str(other)])
    err = capsys.readouterr().err.strip()
    assert e.value.code == 2 and "trained for generator" in err and len(err.splitlines()) == 1
    assert not (tmp_path / "x" / "verifier.pt").exists()


def test_evaluate_says_when_no_net_scores_a_gripper(labelled, tmp_path, capsys):
    """A verifier with nets for the Allegro only, on the Panda's records: the row is the
    geometric ranking's, and the terminal says so instead of an AUC and a 'verifier' top-1."""
    from seededgrasp.model.verifier import VerifierConfig, VerifierNet

    ckpt, labels = labelled
    only = Verifier(
        [VerifierNet(VerifierConfig())], checkpoint_sha256(ckpt), None, [("allegro",)]
    ).save(tmp_path / "allegro.pt")
    capsys.readouterr()
    with pytest.raises(SystemExit):
        main(["verifier", "evaluate", "--verifier", str(only), "--records", str(labels),
              "--out", str(tmp_path / "m.json")])  # fmt: skip
    (line,) = [s for s in capsys.readouterr().out.splitlines() if "franka_panda" in s]
    assert "no net of this verifier scores franka_panda (geometric ranking)" in line
    assert "AUC" not in line and "by verifier" not in line and "pass@K" in line
    (m,) = json.loads((tmp_path / "m.json").read_text())["rows"]
    assert m["ranked_by"] == "geometry"


def test_labels_of_one_outcome_are_refused_and_a_train_folder_is_a_verifier(
    labelled, tmp_path, capsys
):
    """Labels with no lift teach nothing: refused in one line. A `verifier train --out`
    folder is accepted wherever a verifier.pt is (its file)."""
    import shutil

    def fail(node):  # every lift test of the copy failed
        if isinstance(node, dict):
            return {k: (False if k == "success" else fail(v)) for k, v in node.items()}
        return [fail(v) for v in node] if isinstance(node, list) else node

    ckpt, labels = labelled
    none = tmp_path / "none"
    shutil.copytree(labels, none)
    for path in (none / "records").rglob("*.json"):
        path.write_text(json.dumps(fail(json.loads(path.read_text()))))
    with pytest.raises(SystemExit) as e:
        main(["verifier", "train", "--out", str(tmp_path / "v0"), "--labels", str(none)])
    err = capsys.readouterr().err.strip().splitlines()
    assert e.value.code == 2 and len(err) == 1 and "0 of them lifted" in err[0], err
    assert not (tmp_path / "v0" / "verifier.pt").exists()
    out = tmp_path / "v"
    with pytest.raises(SystemExit):
        main(["verifier", "train", "--out", str(out), "--labels", str(labels), "--epochs", "2"])
    v = Verifier.load(out, checkpoint_sha256(ckpt))  # the folder: its verifier.pt
    assert v.knows("franka_panda")


def test_evaluate_scores_records_whose_generator_file_moved_by_their_recorded_sha(
    labelled, tmp_path, capsys
):
    """The eval's config.json keeps the generator's SHA-256, so its records are scored after
    the checkpoint file is gone; without that field a missing file is one line, exit 2."""
    import shutil

    from seededgrasp.model.verifier import VerifierConfig, VerifierNet

    ckpt, labels = labelled
    v = Verifier(VerifierNet(VerifierConfig()), checkpoint_sha256(ckpt)).save(tmp_path / "v.pt")
    moved = tmp_path / "moved"
    shutil.copytree(labels, moved)
    cfg_file = moved / "config.json"
    doc = json.loads(cfg_file.read_text())
    doc["config"]["checkpoint_sha256"] = checkpoint_sha256(ckpt)  # as `seededgrasp eval` writes
    doc["config"]["checkpoint"] = str(tmp_path / "gone" / "checkpoint.pt")
    cfg_file.write_text(json.dumps(doc))
    args = ["verifier", "evaluate", "--verifier", str(v), "--records"]
    with pytest.raises(SystemExit):
        main([*args, str(labels), "--out", str(tmp_path / "a.json")])
    with pytest.raises(SystemExit):
        main([*args, str(moved), "--out", str(tmp_path / "b.json")])
    (a,) = json.loads((tmp_path / "a.json").read_text())["rows"]
    (b,) = json.loads((tmp_path / "b.json").read_text())["rows"]
    assert b["top1_success"] == a["top1_success"] and b["roc_auc"] == a["roc_auc"]
    del doc["config"]["checkpoint_sha256"]
    cfg_file.write_text(json.dumps(doc))
    capsys.readouterr()
    with pytest.raises(SystemExit) as e:
        main([*args, str(moved)])
    assert e.value.code == 2
    err = capsys.readouterr().err.strip()
    assert "which is not there" in err and len(err.splitlines()) == 1
