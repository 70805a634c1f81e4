"""``seededgrasp verifier train | evaluate | pin``: the learned grasp verifier's commands.

``train`` is the one command that retrains a verifier for a generator: it lift-tests the
generator's own K samples on TRAIN scenes (``seededgrasp eval --every-sample``, raw and
refined, resumable folders under ``--out``), then fits the verifier on those labels and
writes ``verifier.pt`` (pinned to the generator's SHA-256) and ``train.json``.
``evaluate`` scores a verifier on every-sample eval folders (ROC AUC, success of its
top-1); ``pin`` ships one beside the default model (``pretrained/verifier.json``);
``combine`` joins verifiers of one generator into an ensemble (mean logit).
"""

from __future__ import annotations

import json
import shutil
from dataclasses import asdict, dataclass, field
from pathlib import Path

from seededgrasp.errors import SeededGraspError, check
from seededgrasp.io import write_json


@dataclass
class TrainVerifierArgs:
    """Label the generator's samples on train scenes by the lift test, then fit a verifier."""

    out: Path
    """Folder for labels-raw/, labels-refined/ (eval records), verifier.pt and train.json."""
    data: Path | None = None
    """Dataset folder whose TRAIN scenes are lift-tested (not needed with --labels)."""
    checkpoint: Path | None = None
    """The generator (run folder or checkpoint.pt) the verifier is for; default: shipped.
    With --labels made by several generators (a fine-tune's and its predecessors'), the
    one to pin; it must have made one of them."""
    gripper: str = "all"
    """Grippers to label (a name or all of the dataset's)."""
    max_scenes: int = 150
    """Train scenes labelled per gripper."""
    trials_per_scene: int = 2
    samples: int = 32
    """Samples per seed, each lift-tested (the K that predict ranks)."""
    refine: str = "both"
    """Label raw samples, refined ones or both (raw | refined | both)."""
    seeder: str = "oracle"
    """Seeds of the labelling trials (oracle needs the dataset's in-scene grasps)."""
    targets: str = "ground-truth"
    """ground-truth | visible (for grippers the dataset has no in-scene grasps for; with
    --seeder label)."""
    objects: list[str] = field(default_factory=list)
    """Only these object ids are labelling targets (e.g. the train objects shaped like those
    the verifier gets wrong); empty: every target."""
    workers: int = 1
    labels: list[Path] = field(default_factory=list)
    """Existing every-sample eval folders to learn from instead of labelling anew."""
    epochs: int = 30
    lr: float = 1e-3
    """AdamW learning rate (cosine-annealed over the epochs); lower for a fine-tune."""
    init: Path | None = None
    """Fine-tune this verifier.pt (e.g. the shipped one) on the labels instead of fitting new
    nets: each net learns the labels of the grippers it scores, and keeps its weights
    unless an epoch beats them on held-out scenes. Same size, same features."""
    contact_steps: int | None = None
    """Increments in which the hand is closed for the contact features (0: none; default:
    VerifierConfig's, 8)."""
    hand_points: int | None = None
    """Points posed on the hand for its features (default: VerifierConfig's, 64)."""
    listwise: float = 0.0
    """Weight of an extra per-seed listwise term (0: binary cross-entropy only)."""
    seed: int = 0
    members: int = 1
    """Nets in the verifier (seeds seed, seed + 1, ...), averaged by logit."""

    def __post_init__(self) -> None:
        self.out = Path(self.out)
        check(self.refine in ("raw", "refined", "both"), "--refine must be raw, refined or both")
        check(bool(self.labels) or self.data is not None, "give --data DIR (or --labels DIR...)")
        check(
            self.max_scenes >= 1 and self.trials_per_scene >= 1,
            f"--max-scenes and --trials-per-scene must be >= 1, got {self.max_scenes} and "
            f"{self.trials_per_scene}",
        )
        check(self.samples >= 2, f"--samples must be >= 2 to choose among, got {self.samples}")
        check(
            self.contact_steps is None or self.contact_steps >= 0,
            f"--contact-steps must be >= 0, got {self.contact_steps}",
        )
        check(
            self.hand_points is None or self.hand_points >= 8,
            f"--hand-points must be >= 8, got {self.hand_points}",
        )


def _label(args: TrainVerifierArgs, checkpoint: Path) -> list[Path]:
    from seededgrasp.evaluation.config import EvalConfig
    from seededgrasp.evaluation.runner import evaluate

    modes = {"raw": [False], "refined": [True], "both": [False, True]}[args.refine]
    folders = []
    for refine in modes:
        out = args.out / ("labels-refined" if refine else "labels-raw")
        evaluate(
            EvalConfig(
                data=args.data,
                out=out,
                policy="model",
                checkpoint=checkpoint,
                gripper=args.gripper,
                seeder=args.seeder,
                targets=args.targets,
                objects=tuple(args.objects),
                split="train",
                trials_per_scene=args.trials_per_scene,
                max_scenes=args.max_scenes,
                samples=args.samples,
                every_sample=True,
                refine=refine,
                verifier="none",
                workers=args.workers,
                seed=args.seed,
            )
        )
        folders.append(out)
    return folders


def train(args: TrainVerifierArgs) -> None:
    """Label (resumable), fit, write verifier.pt + train.json into --out."""
    import sys

    from seededgrasp.predict.verify import VERIFIER_FILE
    from seededgrasp.train.verifier import VerifierTrainConfig, train_verifier

    if args.labels:
        folders = [Path(p) for p in args.labels]
    else:
        checkpoint = args.checkpoint
        if checkpoint is None:
            from seededgrasp.pretrained import default_checkpoint

            checkpoint = default_checkpoint()
            print(
                f"labelling the shipped generator {checkpoint} (--checkpoint RUN for yours)",
                file=sys.stderr,
            )
        folders = _label(args, Path(checkpoint))
    v = train_verifier(
        folders,
        VerifierTrainConfig(
            epochs=args.epochs,
            lr=args.lr,
            listwise=args.listwise,
            seed=args.seed,
            members=args.members,
        ),
        contact_steps=args.contact_steps,
        hand_points=args.hand_points,
        generator=Path(args.checkpoint) if args.labels and args.checkpoint else None,
        init=args.init,
    )
    path = v.save(args.out / VERIFIER_FILE)
    last = v.info["train"]["epochs"]
    best = max(last, key=lambda e: e.get("roc_auc") or 0.0)
    write_json(
        args.out / "train.json",
        {"args": json.loads(json.dumps(asdict(args), default=str)), **v.info},
    )
    print(
        f"verifier: {path} ({v.info['samples']} labelled samples, {v.info['positives']} lifted; "
        f"held-out ROC AUC {best.get('roc_auc')}, epoch {best['epoch']})"
    )
    auc = best.get("roc_auc")
    if auc is None or auc < 0.5:
        why = "no held-out scene had both outcomes" if auc is None else "below chance"
        print(
            f"warning: held-out ROC AUC {auc} ({why}): this verifier may rank worse than the "
            "geometric order; label more scenes (--max-scenes, --trials-per-scene)",
            file=sys.stderr,
        )


@dataclass
class EvaluateVerifierArgs:
    """A verifier's selection quality on every-sample eval folders (unseen objects)."""

    verifier: Path
    records: list[Path]
    """`seededgrasp eval --every-sample` folders (same generator as the verifier)."""
    out: Path | None = None
    """Write the metrics JSON here (default: print only)."""
    retests: list[Path] = field(default_factory=list)
    """`seededgrasp eval-retest` folders of some of the --records folders: for those, what
    the verifier's picks are (lifted in every test, flaky, in none)."""
    compare: list[Path] = field(default_factory=list)
    """Other verifiers (candidate ensembles) scored on the same samples, each as
    --verifier is (a folder's features are computed once per verifier config); their rows
    go under ``compared`` in the JSON."""


def _retest_row(retests: dict, folder: Path, gripper: str, score, sub) -> dict | None:
    """The verifier's picks on a folder's retested trials of ``gripper`` (None: not retested)."""
    import numpy as np

    from seededgrasp.evaluation.retest import pick_kinds

    tr = retests.get(Path(folder).resolve(), {}).get(gripper)
    if tr is None or not tr.first:
        return None
    rows: dict[tuple[str, int], list[int]] = {}
    for i, key in enumerate(sub.origin):
        rows.setdefault(key, []).append(i)
    trials = [np.array(rows.get(k, []), int) for k in tr.keys]
    check(
        all(
            len(a) == len(f) and np.array_equal(sub.success[a], f)
            for a, f in zip(trials, tr.first, strict=True)
        ),
        f"the retests of {folder} ({gripper}) do not match its records (other trials or "
        "outcomes); retest the folder again into a new --out",
    )
    picks = [int(np.argmax(score[a])) for a in trials]
    first = [f[p] for f, p in zip(tr.first, picks, strict=True)]
    return {
        "trials": len(tr.first),
        "top1_success": float(np.mean(first)),
        "informed_top1": float(
            np.mean([f[p] for f, p in zip(tr.first, tr.informed_picks(), strict=True)])
        ),
        "picks": pick_kinds(tr, picks),
    }


def evaluate(args: EvaluateVerifierArgs) -> None:
    """Per folder and gripper: ROC AUC and success of the verifier's top-1 among each trial's
    K, beside the geometric ranking's first, a raw sample and pass@k (the folder's report);
    with --retests, what its picks are on the retested trials."""
    import numpy as np

    from seededgrasp.evaluation.retest import read_folder
    from seededgrasp.predict.verify import Verifier, verifier_file
    from seededgrasp.train.verifier import read_labels, record_generator_sha256, selection_metrics

    args.verifier = verifier_file(args.verifier)
    retests = {}
    for r in args.retests:
        src, trials = read_folder(r)
        retests[src.resolve()] = trials
    rows: list[dict] = []
    compared: dict[str, list[dict]] = {str(c): [] for c in args.compare}
    for folder in args.records:
        sha = record_generator_sha256(folder)
        v = Verifier.load(args.verifier, sha)
        others = [(str(c), Verifier.load(c, sha)) for c in args.compare]
        cfg = json.loads((Path(folder) / "config.json").read_text())["config"]
        report = json.loads((Path(folder) / "report.json").read_text())
        features: dict = {}  # one feature pass per net config
        for name, c in [(None, v), *others]:
            key = json.dumps(c.cfg.to_json())
            if key not in features:
                features[key] = read_labels([folder], c.cfg)
            every = features[key]
            for g in sorted(set(every.gripper)):
                sub = every.subset(np.flatnonzero(np.array(every.gripper) == g))
                known = c.knows(g)
                score = c.score_features(sub.features) if known else -sub.rank.astype(float)
                m = selection_metrics(score, sub)
                m.update(
                    folder=str(folder),
                    gripper=g,
                    ranked_by="verifier" if known else "geometry",
                    **{k: cfg.get(k) for k in ("split", "seeder", "samples", "refine", "targets")},
                    objects=cfg.get("objects") or [],
                    pass_at=report["per_gripper"].get(g, {}).get("pass_at"),
                )
                retested = (
                    _retest_row(retests, folder, g, score, sub) if known and name is None else None
                )
                if retested is not None:
                    m["retest"] = retested
                (rows if name is None else compared[name]).append(m)
                auc = "-" if m["roc_auc"] is None else f"{m['roc_auc']:.3f}"
                head = ("" if name is None else f"[{name}] ") + f"{folder} {g}: "
                rest = (
                    f"by geometry {100 * m['rank0_success']:.1f} %, raw "
                    f"{100 * m['raw_success']:.1f} %, pass@K {100 * m['pass_at_k']:.1f} % "
                    f"({m['trials']} trials)"
                )
                if known:
                    print(
                        f"{head}AUC {auc}, top-1 by verifier {100 * m['top1_success']:.1f} %, {rest}"
                    )
                else:  # its AUC would be the geometric score's: say so instead
                    print(f"{head}no net of this verifier scores {g} (geometric ranking): {rest}")
                miss = m.get("top1_misses")
                if miss and miss["misses"] and known:
                    print(f"  top-1 misses: {_misses(miss)}")
                if retested is not None:
                    k = retested["picks"]
                    print(
                        f"  retested {retested['trials']} trials: top-1 "
                        f"{100 * retested['top1_success']:.1f} %, its picks lift in every "
                        f"test {k['robust']}, in some {k['flaky']}, in none {k['fails']}; a "
                        f"ranker that knew each sample's rate "
                        f"{100 * retested['informed_top1']:.1f} %"
                    )
    if args.out is not None:
        write_json(
            args.out,
            {
                "verifier": str(args.verifier),
                "info": _info(args.verifier),
                "rows": rows,
                **(
                    {
                        "compared": [
                            {"verifier": name, "info": _info(Path(name)), "rows": r}
                            for name, r in compared.items()
                        ]
                    }
                    if compared
                    else {}
                ),
            },
        )


def _misses(miss: dict, objects: int = 3) -> str:
    """One line: the top-1's misses by failure, and the objects with the most of them."""
    kinds = ", ".join(f"{k} {n}" for k, n in sorted(miss["failures"].items(), key=lambda x: -x[1]))
    most = ", ".join(f"{o} {n} of {t}" for o, n, t, _ in miss["objects"][:objects])
    return f"{miss['misses']} ({kinds}); most on {most} trials"


def _info(path: Path) -> dict:
    import torch

    d = torch.load(path, map_location="cpu", weights_only=True)
    info = d.get("info") or {}
    return {
        "generator_sha256": d.get("generator_sha256"),
        "trained_grippers": info.get("trained_grippers"),
        "samples": info.get("samples"),
        "positives": info.get("positives"),
        "labels": info.get("labels"),
        "size_bytes": Path(path).stat().st_size,
    }


@dataclass
class PinVerifierArgs:
    """Ship a verifier beside the default model: copy it into the package and pin it."""

    verifier: Path
    models_dir: Path | None = None
    """Default: the installed package's seededgrasp/pretrained/."""


def pin(args: PinVerifierArgs) -> None:
    from seededgrasp.io import sha256_file
    from seededgrasp.model.checkpoint import checkpoint_sha256
    from seededgrasp.predict.verify import Verifier
    from seededgrasp.pretrained.default import HERE, find_default, load_pin
    from seededgrasp.pretrained.verifier import PIN_NAME

    models = Path(args.models_dir or HERE)
    found = find_default(load_pin(models / "default.json"), models)
    if found is None:
        raise SeededGraspError(f"no default model in {models}; pin the generator first")
    v = Verifier.load(args.verifier, checkpoint_sha256(found[1]))  # refuses another generator
    dst = models / "verifier.pt"
    if Path(args.verifier).resolve() != dst.resolve():
        shutil.copyfile(args.verifier, dst)
    write_json(
        models / PIN_NAME,
        {
            "format": "seededgrasp-verifier-pin/1",
            "file": dst.name,
            "size": dst.stat().st_size,
            "sha256": sha256_file(dst),
            "generator_sha256": v.generator_sha256,
            "trained_grippers": v.info.get("trained_grippers"),
            "samples": v.info.get("samples"),
            "note": "The shipped verifier, written by `seededgrasp verifier pin`; used only "
            "beside the generator whose SHA-256 is generator_sha256.",
        },
    )
    print(f"pinned {dst} ({dst.stat().st_size} bytes) for generator {v.generator_sha256[:12]}...")


@dataclass
class CombineVerifierArgs:
    """Join verifiers of one config (and one generator, or --generator) into one ensemble."""

    verifiers: list[Path]
    out: Path
    grippers: list[str] = field(default_factory=list)
    """Per --verifiers file, the grippers its nets score: ``all`` or names joined by commas
    (e.g. ``all all allegro``: the third file's nets join the ensemble for the Allegro
    only). Default: every net scores every gripper."""
    generator: Path | None = None
    """The generator (checkpoint) the ensemble is for, when the files were trained for
    different ones: after a fine-tune, nets fitted on the previous generator's samples
    (the lift test's labels stay true) join nets fitted on this one's. At least one file
    must be trained for it. Default: every file's generator, which must be one."""


def _scopes(args: CombineVerifierArgs, grippers: tuple[str, ...]) -> list[tuple[str, ...] | None]:
    """The --grippers of each file: None (all) or the names, checked against ``grippers``."""
    if not args.grippers:
        return [None] * len(args.verifiers)
    check(
        len(args.grippers) == len(args.verifiers),
        f"--grippers has {len(args.grippers)} entries for {len(args.verifiers)} --verifiers; "
        "give one per file (all, or names joined by commas)",
    )
    scopes = []
    for entry in args.grippers:
        names = tuple(n.strip() for n in entry.split(",") if n.strip())
        bad = [n for n in names if n not in grippers]
        check(
            entry.strip() == "all" or (names and not bad),
            f"--grippers entry {entry!r}: use all or names from {', '.join(grippers)}",
        )
        scopes.append(None if entry.strip() == "all" else names)
    return scopes


def _narrow(net: tuple[str, ...] | None, entry: tuple[str, ...] | None) -> tuple[str, ...] | None:
    """A net's grippers under a file's --grippers entry (None: all): the two intersected."""
    if entry is None:
        return net
    if net is None:
        return entry
    return tuple(g for g in net if g in entry)


def combine(args: CombineVerifierArgs) -> None:
    """Their nets, averaged by logit; a gripper is known when every net that scores it was
    trained on it."""
    from seededgrasp.predict.verify import Verifier

    check(len(args.verifiers) >= 2, "give two or more --verifiers to combine")
    parts = [Verifier.load(p) for p in args.verifiers]
    first = parts[0]
    pin = first.generator_sha256
    if args.generator is not None:
        from seededgrasp.model.checkpoint import checkpoint_file, checkpoint_sha256

        check(
            checkpoint_file(args.generator).is_file(),
            f"--generator {args.generator} is not a checkpoint (a .pt file or a run folder)",
        )
        pin = checkpoint_sha256(args.generator)
        check(
            any(v.generator_sha256 == pin for v in parts),
            f"none of --verifiers was trained for {args.generator}; fit one on its samples "
            "(`seededgrasp verifier train --checkpoint ...`) and combine it with the others",
        )
    for path, v in zip(args.verifiers[1:], parts[1:], strict=True):
        check(
            args.generator is not None or v.generator_sha256 == first.generator_sha256,
            f"{path} was trained for another generator than {args.verifiers[0]}; an ensemble "
            "learns one generator's mistakes (give --generator CKPT to join nets of an earlier "
            "generator to one trained for CKPT)",
        )
        differ = [k for k in asdict(first.cfg) if getattr(v.cfg, k) != getattr(first.cfg, k)]
        check(
            not differ,
            f"{path} has another config than {args.verifiers[0]} (it differs in "
            f"{', '.join(differ)}); the nets of one verifier share their features: combine "
            "verifiers trained with the same settings",
        )
    scopes = _scopes(args, first.grippers)
    # A file's entry narrows what each of its nets scores (an ensemble's nets may already
    # be scoped); a net left with no gripper would score nothing and is left out.
    kept = [
        (n, v, _narrow(g, s))
        for v, s in zip(parts, scopes, strict=True)
        for n, g in zip(v.nets, v.net_grippers, strict=True)
        if _narrow(g, s) != ()
    ]
    check(bool(kept), "--grippers leaves no net that scores any gripper; widen an entry")
    trained = {
        g
        for g in first.grippers
        if any(s is None or g in s for _, _, s in kept)
        and all(
            g in v.info.get("trained_grippers", v.grippers)
            for _, v, s in kept
            if s is None or g in s
        )
    }
    info = {
        "trained_grippers": sorted(trained),
        "samples": max(v.info.get("samples", 0) for v in parts),  # the largest member's
        "positives": max(v.info.get("positives", 0) for v in parts),
        "labels": sorted({str(f) for v in parts for f in v.info.get("labels", [])}),
        "combined_from": [
            {
                "file": str(p),
                "nets": sum(1 for _, w, _ in kept if w is v),
                "grippers": "all" if s is None else list(s),
                "generator_sha256": v.generator_sha256,
                **{k: v.info.get(k) for k in ("samples", "labels")},
            }
            for p, v, s in zip(args.verifiers, parts, scopes, strict=True)
        ],
    }
    nets = [n for n, _, _ in kept]
    path = Verifier(nets, pin, info, [g for _, _, g in kept]).save(args.out)
    print(f"verifier: {path} ({len(nets)} nets from {len(parts)} files)")


COMMANDS = {"train": train, "evaluate": evaluate, "pin": pin, "combine": combine}
