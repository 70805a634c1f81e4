"""Training the grasp verifier on the generator's own samples, labelled by the lift test.

The labels are ``seededgrasp eval --every-sample`` record folders on TRAIN scenes: each
trial holds the K grasps the generator proposed at one seed and whether each lifted.
:func:`read_labels` turns them into verifier features (what a robot sees: the scene cloud,
its normals, the table plane, the seed), :func:`fit_verifier` trains
:class:`~seededgrasp.model.verifier.VerifierNet` with a binary cross-entropy (positives
weighted by their rarity), holding out whole scenes to pick the epoch by ROC AUC.
:func:`selection_metrics` scores a verifier on eval records (AUC, top-1 precision and the
success of the top-1 among the K tested samples).
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from seededgrasp.errors import SeededGraspError, check
from seededgrasp.predict.verify import Features, Verifier, grasp_features
from seededgrasp.predict.view import Poses, SceneView

if TYPE_CHECKING:  # the net's module imports torch: only where a verifier is fitted
    from seededgrasp.model.verifier import VerifierConfig


@dataclass(frozen=True)
class VerifierTrainConfig:
    """Optimisation of the verifier (defaults: a few minutes on 2 cores for ~20 k labels)."""

    epochs: int = 30
    lr: float = 1e-3
    weight_decay: float = 1e-4
    val_fraction: float = 0.15
    """Share of the label scenes held out to choose the epoch (whole scenes)."""
    listwise: float = 0.0
    """Weight of an extra listwise term: per trial, -log of the softmax mass on its lifting
    samples (which of a seed's K comes first). Off by default: on held-out train scenes
    it gave a lower ROC AUC (0.91 vs 0.94) and no better top-1 (docs/verifier.md)."""
    batch: int = 256
    """Samples per batch, drawn at random (without the listwise term)."""
    trials_per_batch: int = 8
    """With the listwise term: batches are whole trials (a seed's K samples), this many."""
    seed: int = 0
    members: int = 1
    """Nets fitted (seeds seed, seed + 1, ...: each its own held-out scenes and initial
    weights) and averaged by logit: an ensemble."""

    def __post_init__(self) -> None:
        check(
            self.epochs >= 1 and self.trials_per_batch >= 1,
            "verifier epochs and trials per batch must be >= 1",
        )
        check(self.members >= 1, f"verifier members must be >= 1, got {self.members}")
        check(self.listwise >= 0, "verifier listwise weight must be >= 0")
        check(self.lr > 0, "verifier lr must be > 0")
        check(0 <= self.val_fraction < 1, "verifier val_fraction must be in [0, 1)")


@dataclass
class Labels:
    """Features of every tested sample, its lift outcome, and its trial / scene ids."""

    features: Features
    success: np.ndarray  # (S,) bool
    trial: np.ndarray  # (S,) int, one id per (record folder, scene, trial)
    scene: np.ndarray  # (S,) int, one id per scene (dataset, split, name): all its folders'
    # and grippers' samples together, so a held-out scene is unseen by every gripper
    rank: np.ndarray  # (S,) position in the predict ranking (0 = what predict returned)
    gripper: list[str] = field(default_factory=list)  # per sample
    origin: list[tuple[str, int]] = field(default_factory=list)  # per sample: (scene, trial)
    failure: list[str | None] = field(default_factory=list)  # per sample: its lift failure
    target: list[str] = field(default_factory=list)  # per sample: its trial's target object

    def __len__(self) -> int:
        return len(self.success)

    def subset(self, idx: np.ndarray) -> Labels:
        """The samples ``idx`` (e.g. one gripper's)."""
        return Labels(
            self.features[idx],
            self.success[idx],
            self.trial[idx],
            self.scene[idx],
            self.rank[idx],
            [self.gripper[i] for i in idx] if self.gripper else [],
            [self.origin[i] for i in idx] if self.origin else [],
            [self.failure[i] for i in idx] if self.failure else [],
            [self.target[i] for i in idx] if self.target else [],
        )


LABEL_HOW = "make labels with `seededgrasp eval --policy model --every-sample --out DIR`"


def every_sample_config(folder: Path, how: str = LABEL_HOW) -> dict[str, Any]:
    """The config an ``--every-sample`` eval folder was run with (its config.json); a
    one-line error ending in ``how`` (the command that makes one) for any other folder."""
    try:
        cfg = json.loads((Path(folder) / "config.json").read_text())["config"]
    except (OSError, ValueError, KeyError) as exc:
        raise SeededGraspError(
            f"{folder} is not an eval folder (no readable config.json: {exc}); {how}"
        ) from None
    check(
        bool(cfg.get("every_sample")),
        f"{folder} was not evaluated with --every-sample: its records hold one grasp per "
        f"trial, not the K tested samples of each seed; {how}",
    )
    return cfg


def labelled_trials(folder: Path, grippers: tuple[str, ...]):
    """(record, trials) of each finished record of ``grippers`` in an every-sample folder,
    its trials those with tested samples and a seed (records in file-name order)."""
    for path in sorted((Path(folder) / "records").glob("*/*/*.json")):
        rec = json.loads(path.read_text())
        if rec.get("status") != "done" or rec["gripper"] not in grippers:
            continue
        trials = [t for t in rec["trials"] if t.get("samples") and "seed" in t]
        if trials:
            yield rec, trials


def record_checkpoint(folder: Path) -> Path:
    """The generator checkpoint an eval record folder was made with (its config.json)."""
    cfg = every_sample_config(folder)
    check(
        bool(cfg.get("checkpoint")),
        f"{folder} was not evaluated with --policy model --every-sample; its records hold no "
        "generator's samples for the verifier to learn from",
    )
    path = Path(cfg["checkpoint"])
    check(
        path.exists(),
        f"{folder} was made with generator {path}, which is not there"
        + (
            " (a relative path: run from the folder the eval ran in)"
            if not path.is_absolute()
            else ""
        )
        + "; a verifier is pinned to its generator's file",
    )
    return path


def record_generator_sha256(folder: Path) -> str:
    """The SHA-256 of the generator an eval record folder was made with: as its config.json
    recorded it (when the eval recorded it), so the records can be scored after the file
    moved; else the file's, which must still be where the eval found it."""
    from seededgrasp.model.checkpoint import checkpoint_sha256

    sha = every_sample_config(folder).get("checkpoint_sha256")
    return str(sha) if sha else checkpoint_sha256(record_checkpoint(folder))


def record_grasps(samples: list[dict]) -> Poses:
    """The poses (palm, world-from-hand rotation, joints) of tested samples."""
    from seededgrasp.geometry import quat_to_matrix

    palm = np.array([s["grasp"]["palm_pos"] for s in samples], np.float64)
    rot = np.stack([quat_to_matrix(np.asarray(s["grasp"]["quat"], np.float64)) for s in samples])
    joints = np.array([s["grasp"]["joints"] for s in samples], np.float64)
    return Poses(palm, rot, joints)


def read_labels(folders: list[Path], cfg: VerifierConfig) -> Labels:
    """Every tested sample of the every-sample record folders, as the features of a
    verifier of config ``cfg`` (its grippers' records only)."""
    import seededgrasp.grippers as gr
    from seededgrasp.scenes import load

    feats, ok, trial_id, scene_key, rank, names, origin = [], [], [], [], [], [], []
    failure, target = [], []
    n_trial = 0
    hands: dict[str, Any] = {}
    for folder in folders:
        folder = Path(folder)
        data = Path(every_sample_config(folder)["data"])
        for rec, trials in labelled_trials(folder, cfg.grippers):
            scene = load(data / "scenes" / rec["split"] / f"{rec['scene']}.npz")
            view = SceneView.of(scene)
            hand = hands.setdefault(rec["gripper"], gr.load(rec["gripper"]))
            for t in trials:
                seed = scene.points[int(t["seed"]["index"])]
                feats.append(
                    grasp_features(
                        hand,
                        cfg.grippers,
                        record_grasps(t["samples"]),
                        view,
                        seed,
                        cfg.hand_points,
                        cfg.patch_points,
                        cfg.closing,
                        cfg.contact_steps,
                        cfg.closing_path,
                    )
                )
                ok.extend(bool(s["success"]) for s in t["samples"])
                trial_id.extend([n_trial] * len(t["samples"]))
                scene_key.extend(
                    [(str(data.resolve()), rec["split"], rec["scene"])] * len(t["samples"])
                )
                rank.extend(range(len(t["samples"])))
                names.extend([rec["gripper"]] * len(t["samples"]))
                origin.extend([(rec["scene"], int(t["trial"]))] * len(t["samples"]))
                failure.extend(s.get("failure") for s in t["samples"])
                target.extend([str(t.get("object"))] * len(t["samples"]))
                n_trial += 1
    check(bool(feats), f"no labelled samples in {', '.join(map(str, folders))}")
    ids = {k: i for i, k in enumerate(sorted(set(scene_key)))}  # ids in scene-name order
    return Labels(
        Features.concat(feats),
        np.array(ok, bool),
        np.array(trial_id),
        np.array([ids[k] for k in scene_key]),
        np.array(rank),
        names,
        origin,
        failure,
        target,
    )


def roc_auc(score: np.ndarray, label: np.ndarray) -> float | None:
    """Area under the ROC curve (Mann-Whitney U with mid-ranks); None without both classes."""
    from scipy.stats import rankdata

    label = np.asarray(label, bool)
    pos, neg = int(label.sum()), int((~label).sum())
    if pos == 0 or neg == 0:
        return None
    r = rankdata(np.asarray(score, np.float64))
    return float((r[label].sum() - pos * (pos + 1) / 2) / (pos * neg))


def selection_metrics(score: np.ndarray, labels: Labels) -> dict[str, Any]:
    """How well ``score`` picks among each trial's samples: ROC AUC over all samples,
    success of its top-1 per trial, of the predict ranking's first (rank 0), of a raw
    sample (mean), and pass@K (any sample lifts); with the labels' failures and targets,
    what the top-1's misses are (:func:`top1_misses`)."""
    top, first, any_ok, raw, picks = [], [], [], [], []
    for t in np.unique(labels.trial):
        idx = np.flatnonzero(labels.trial == t)
        ok = labels.success[idx]
        picks.append(int(idx[int(np.argmax(score[idx]))]))
        top.append(bool(labels.success[picks[-1]]))
        first.append(bool(ok[labels.rank[idx] == 0].any()))
        any_ok.append(bool(ok.any()))
        raw.append(float(ok.mean()))
    out = {
        "samples": len(labels),
        "positives": int(labels.success.sum()),
        "trials": len(top),
        "roc_auc": roc_auc(score, labels.success),
        "top1_success": float(np.mean(top)),
        "rank0_success": float(np.mean(first)),
        "raw_success": float(np.mean(raw)),
        "pass_at_k": float(np.mean(any_ok)),
    }
    if labels.failure and labels.target:
        out["top1_misses"] = top1_misses(np.array(picks), np.array(any_ok), labels)
    return out


def top1_misses(picks: np.ndarray, lifts: np.ndarray, labels: Labels) -> dict[str, Any]:
    """What the picked samples (one per trial; ``lifts``: whether the trial has a lifting
    sample) that failed failed by, and on which target objects: ``objects`` lists [object,
    misses, trials, trials with a lifting sample], most misses first (ties by name); where a
    ranker's misses concentrate."""
    failures: dict[str, int] = {}
    per: dict[str, list[int]] = {}
    for j, lifted in zip(picks, lifts, strict=True):
        row = per.setdefault(labels.target[j], [0, 0, 0])
        row[1] += 1
        row[2] += bool(lifted)
        if not labels.success[j]:
            row[0] += 1
            kind = labels.failure[j] or "unknown"
            failures[kind] = failures.get(kind, 0) + 1
    objects = sorted(([k, *v] for k, v in per.items() if v[0]), key=lambda r: (-r[1], r[0]))
    return {"misses": int(sum(r[1] for r in objects)), "failures": failures, "objects": objects}


def listwise_loss(logits, y, sizes: list[int]):
    """Mean over the trials with a lifting sample of -log(softmax mass on those samples);
    ``logits`` and ``y`` hold the trials one after another, ``sizes`` their lengths."""
    import torch

    terms = []
    for chunk, ok in zip(torch.split(logits, sizes), torch.split(y, sizes), strict=True):
        if ok.any():
            terms.append(torch.logsumexp(chunk, 0) - torch.logsumexp(chunk[ok > 0], 0))
    return torch.stack(terms).mean() if terms else logits.sum() * 0.0


def _batches(tr: np.ndarray, trials: list[np.ndarray], cfg: VerifierTrainConfig, gen):
    """One epoch of (sample indices, trial sizes): random samples, or whole trials when the
    listwise term needs a seed's K together."""
    import torch

    if cfg.listwise <= 0:
        perm = torch.from_numpy(tr)[torch.randperm(len(tr), generator=gen)]
        for i in range(0, len(perm), cfg.batch):
            yield perm[i : i + cfg.batch], None
        return
    order = torch.randperm(len(trials), generator=gen).numpy()
    for i in range(0, len(order), cfg.trials_per_batch):
        chosen = [trials[j] for j in order[i : i + cfg.trials_per_batch]]
        yield torch.from_numpy(np.concatenate(chosen)), [len(c) for c in chosen]


def fit_verifier(
    labels: Labels, net, cfg: VerifierTrainConfig, progress: bool = True, keep_start: bool = False
) -> tuple[Any, dict[str, Any]]:
    """Train ``net`` on ``labels``; returns the net at its best held-out epoch and a log.
    ``keep_start`` (a fine-tune): the start is scored as epoch 0 and kept if no epoch beats
    it on the held-out scenes."""
    import copy

    import torch
    from tqdm import tqdm

    torch.manual_seed(cfg.seed)
    rng = np.random.default_rng(cfg.seed)
    scenes = np.unique(labels.scene)
    held = set(rng.permutation(scenes)[: int(round(cfg.val_fraction * len(scenes)))].tolist())
    is_val = np.isin(labels.scene, list(held))
    tr, va = np.flatnonzero(~is_val), np.flatnonzero(is_val)
    check(len(tr) > 0, "no training samples left after holding out the validation scenes")
    train_trials = [tr[labels.trial[tr] == t] for t in np.unique(labels.trial[tr])]
    f = labels.features
    X = [torch.from_numpy(getattr(f, k)) for k in Features.KEYS]
    y = torch.from_numpy(labels.success.astype(np.float32))
    pos = float(y[tr].sum())
    pos_weight = torch.tensor(max(1.0, (len(tr) - pos) / max(pos, 1.0)))
    loss_fn = torch.nn.BCEWithLogitsLoss(pos_weight=pos_weight)
    opt = torch.optim.AdamW(net.parameters(), lr=cfg.lr, weight_decay=cfg.weight_decay)
    sched = torch.optim.lr_scheduler.CosineAnnealingLR(opt, cfg.epochs)
    gen = torch.Generator().manual_seed(cfg.seed)

    def held_out(entry: dict[str, Any]) -> float:
        """Adds the held-out figures to ``entry``; returns the key of the best epoch (the
        held-out AUC, else the train loss's negative)."""
        fallback = -entry["train_loss"] if entry["train_loss"] is not None else -np.inf
        if not len(va):
            return fallback
        net.eval()
        with torch.inference_mode():
            s = torch.sigmoid(net(*(x[va] for x in X))).numpy()
        metrics = selection_metrics(s, labels.subset(va))
        metrics.pop("top1_misses", None)  # per epoch, only the figures (train.json stays small)
        entry.update(metrics)
        return entry["roc_auc"] if entry["roc_auc"] is not None else fallback

    best, best_state, log = -np.inf, copy.deepcopy(net.state_dict()), []
    if keep_start:
        log.append({"epoch": 0, "train_loss": None})
        best = held_out(log[-1])
    bar = tqdm(range(cfg.epochs), desc="verifier", unit="epoch", disable=not progress)
    for epoch in bar:
        net.train()
        total = 0.0
        for b, sizes in _batches(tr, train_trials, cfg, gen):
            logits = net(*(x[b] for x in X))
            loss = loss_fn(logits, y[b])
            if cfg.listwise > 0:
                loss = loss + cfg.listwise * listwise_loss(logits, y[b], sizes)
            opt.zero_grad()
            loss.backward()
            opt.step()
            total += loss.item() * len(b)
        sched.step()
        entry = {"epoch": epoch + 1, "train_loss": total / len(tr)}
        key = held_out(entry)
        if key > best:
            best, best_state = key, copy.deepcopy(net.state_dict())
        log.append(entry)
        bar.set_postfix(loss=f"{entry['train_loss']:.3f}", auc=entry.get("roc_auc"))
    net.load_state_dict(best_state)
    return net.eval(), {
        "epochs": log,
        "train_samples": len(tr),
        "val_samples": len(va),
        "val_scenes": len(held),
        "pos_weight": float(pos_weight),
    }


def train_verifier(
    folders: list[Path],
    cfg: VerifierTrainConfig | None = None,
    progress: bool = True,
    contact_steps: int | None = None,
    hand_points: int | None = None,
    generator: Path | None = None,
    init: Path | None = None,
) -> Verifier:
    """A verifier for the generator the label folders were made with (all must share it);
    with ``generator``, folders of several generators (a fine-tune's own and those of the
    generators before it: the lift test's labels stay true whoever proposed a grasp), pinned
    to ``generator``, which must have made one of them. ``contact_steps``: the net's
    closing-contact input (0: none), ``hand_points``: points posed on the hand (None: the
    config's). ``init``: fine-tune that verifier file's nets instead (see :func:`fine_tune`)."""
    import torch

    from seededgrasp.model.checkpoint import checkpoint_sha256, load_checkpoint
    from seededgrasp.model.verifier import VerifierConfig, VerifierNet

    cfg = cfg or VerifierTrainConfig()
    ckpts = {str(record_checkpoint(f)) for f in folders}
    shas = {checkpoint_sha256(c) for c in ckpts}
    if generator is None:
        check(
            len(shas) == 1,
            f"the label folders were made with different generators "
            f"({', '.join(sorted(ckpts))}); a verifier learns one generator's mistakes: label "
            "with one checkpoint, or name the one it is for with --checkpoint",
        )
    else:
        pin = checkpoint_sha256(generator)
        check(
            pin in shas,
            f"none of the label folders was made with {generator} (they were made with "
            f"{', '.join(sorted(ckpts))}); label it once: a verifier must see its own "
            "generator's samples",
        )
        ckpts, shas = {str(generator)}, {pin}
    if init is not None:
        check(
            contact_steps is None and hand_points is None and cfg.members == 1,
            "a fine-tune keeps the --init verifier's nets and features: leave out "
            "--contact-steps, --hand-points and --members",
        )
        start = Verifier.load(init, shas.pop())
        tuned = fine_tune(start, read_labels(folders, start.cfg), cfg, progress)
        before = start.info
        tuned.info.update(
            labels=[*before.get("labels", []), *map(str, folders)],
            generator=sorted(ckpts)[0],
            fine_tuned_from={
                "file": str(init),
                "samples": before.get("samples"),
                "labels": before.get("labels"),
            },
        )
        return tuned
    grippers = tuple(load_checkpoint(next(iter(ckpts)))["grippers"])
    given = {"contact_steps": contact_steps, "hand_points": hand_points}
    vcfg = VerifierConfig(grippers=grippers, **{k: v for k, v in given.items() if v is not None})
    labels = read_labels(folders, vcfg)
    lifted = int(labels.success.sum())
    check(
        0 < lifted < len(labels),
        f"{len(labels)} labelled samples, {lifted} of them lifted: a verifier learns from "
        "lifts and failures both; label more (--max-scenes, --trials-per-scene), with a "
        "generator whose samples sometimes lift",
    )
    nets, logs = [], []
    for m in range(cfg.members):
        member = replace(cfg, seed=cfg.seed + m)
        torch.manual_seed(member.seed)  # the initial weights too: same labels + seed, same net
        net, log = fit_verifier(labels, VerifierNet(vcfg), member, progress)
        nets.append(net)
        logs.append({**member.__dict__, **log})
    info = {
        "trained_grippers": sorted(set(labels.gripper)),
        "labels": [str(f) for f in folders],
        "generator": sorted(ckpts)[0],
        "samples": len(labels),
        "positives": int(labels.success.sum()),
        "train": logs[0],
        "members": logs[1:],
    }
    return Verifier(nets, shas.pop(), info)


def fine_tune(
    start: Verifier, labels: Labels, cfg: VerifierTrainConfig, progress: bool = True
) -> Verifier:
    """``start`` with each net trained further on the labels of the grippers it scores (net
    ``i`` with seed ``cfg.seed + i``, keeping its start unless an epoch beats it on held-out
    scenes); nets with no such labels stay as they were. For new objects or a new scene
    kind without relabelling what the verifier was first fitted on, which may be gone."""
    import copy

    names = np.array(labels.gripper)
    nets, logs = [], []
    for i, (net, scope) in enumerate(zip(start.nets, start.net_grippers, strict=True)):
        rows = np.flatnonzero(np.isin(names, scope or start.grippers))
        if not len(rows):
            nets.append(net)
            logs.append({"net": i, "tuned": False})
            continue
        member = replace(cfg, seed=cfg.seed + i)
        tuned, log = fit_verifier(
            labels.subset(rows), copy.deepcopy(net), member, progress, keep_start=True
        )
        nets.append(tuned)
        best = max(log["epochs"], key=lambda e: e.get("roc_auc") or -1.0)
        logs.append(
            {"net": i, "tuned": True, "best_epoch": best["epoch"], **member.__dict__, **log}
        )
    check(
        any(g["tuned"] for g in logs),
        f"no net of the verifier scores {', '.join(sorted(set(names))) or 'these'} grasps: "
        "fine-tune one whose nets score the labels' grippers, or fit a new one (leave out --init)",
    )
    before = start.info
    info = {
        "trained_grippers": sorted(set(before.get("trained_grippers", [])) | set(names)),
        "samples": int(before.get("samples", 0)) + len(labels),
        "positives": int(before.get("positives", 0)) + int(labels.success.sum()),
        "fine_tune_samples": len(labels),
        "train": next(g for g in logs if g["tuned"]),
        "nets": logs,
    }
    return Verifier(nets, start.generator_sha256, info, start.net_grippers)
