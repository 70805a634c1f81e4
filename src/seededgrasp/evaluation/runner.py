"""``evaluate``: run every (scene, gripper) job of a split, resumably, then write the report.

One job = the trials of one scene for one gripper; its record
``records/<gripper>/<split>/<scene>.json`` is written atomically when the job ends, so a
rerun skips finished jobs and redoes only what is missing (or failed). A scene that cannot
be read becomes an error record (reported, retried on the next run), never a crash of the
run. Jobs run inline or on spawned processes; the outcome does not depend on which.
"""

from __future__ import annotations

import dataclasses
import json
import time
import traceback
from functools import partial
from pathlib import Path
from typing import Any

from seededgrasp.errors import SeededGraspError, check
from seededgrasp.evaluation.config import EvalConfig, verifier_ranks
from seededgrasp.evaluation.policies import Job, Policy, make_policy
from seededgrasp.evaluation.protocols import make_protocol
from seededgrasp.evaluation.report import summarize, write_report
from seededgrasp.evaluation.seeding import external_seeder
from seededgrasp.evaluation.trials import TrialPlan, run_trials
from seededgrasp.io import settings_digest, write_json
from seededgrasp.sim import check_resume, publish_config

RECORDS_DIR = "records"
# fields that never change a result (a scene window's records are the whole run's)
_NOT_RESULTS = ("out", "workers", "json", "first_scene", "max_scenes")
ADDED_FIELDS = {"verifier_precision": "float32"}
"""Fields added to the eval (and language) configs after records began to store the digest,
with the value of a folder written before them: left out of the digest at that value and
filled into such a folder's saved config, so it still resumes and reads as this run's."""


def fill_added_fields(old: dict[str, Any], cfg: Any) -> None:
    """A saved config from before a field of ``ADDED_FIELDS`` that ``cfg`` has: the value
    that folder ran with."""
    for k, v in ADDED_FIELDS.items():
        if hasattr(cfg, k):
            old.setdefault(k, v)


def record_path(out: Path, gripper: str, split: str, scene: str) -> Path:
    return Path(out) / RECORDS_DIR / gripper / split / f"{scene}.json"


def settings_key(cfg: EvalConfig) -> str:
    """A digest of the settings that change a result (every field but ``_NOT_RESULTS``, the
    model's SHA-256 included), stored in each record: a record copied in from another eval,
    or written by a shard racing this one with other flags, is told apart from this run's."""
    added = tuple(k for k, v in ADDED_FIELDS.items() if getattr(cfg, k) == v)
    return settings_digest(cfg, _NOT_RESULTS + added)


def foreign(rec: dict[str, Any], key: str) -> bool:
    """``rec`` was made with other settings than ``key``'s (records from before the digest
    was stored carry none and count as this run's, as their folder's config.json did)."""
    return rec.get("settings", key) != key


def pin_checkpoint(cfg: Any) -> None:
    """Record the SHA-256 of a model policy's checkpoint on ``cfg`` (an eval or language
    config), before its resume is checked: the same path may hold a model retrained since.
    A missing checkpoint is one line saying how to make one."""
    if cfg.policy == "model" and cfg.checkpoint is not None:
        from seededgrasp.model.checkpoint import checkpoint_sha256

        cfg.checkpoint_sha256 = checkpoint_sha256(cfg.checkpoint)


def upgrade_saved(cfg: Any):
    """Saved eval (or language) configs from before a field existed, read as they ran:
    folders from before the checkpoint's SHA-256 was recorded take the one now given."""

    def upgrade(old: dict[str, Any]) -> None:
        old.setdefault("objects", [])  # folders written before --objects: every target
        fill_added_fields(old, cfg)  # ... and before the fields added since the digest
        upgrade_checkpoint(old, cfg)

    return upgrade


def upgrade_checkpoint(old: dict[str, Any], cfg: Any) -> None:
    """A saved eval or language config from before its checkpoint was recorded absolute and
    by SHA-256, read as it ran (the path from the working directory; the SHA-256 now given)."""
    if old.get("checkpoint"):
        old["checkpoint"] = str(Path(old["checkpoint"]).expanduser().absolute())
    old.setdefault("checkpoint_sha256", cfg.checkpoint_sha256)


# per-process caches (a worker handles many jobs) -------------------------------------------
_policies: dict[str, Policy] = {}
_object_sets: dict[str, Any] = {}


def cached_policy(
    name: str,
    *,
    checkpoint,
    guidance: float | None,
    standoff: float | None = None,
    samples: int = 1,
    refinement=None,
    verifier: str = "auto",
    verifier_precision: str = "float32",
    flow_step: float | None = None,
    x0_noise: float | None = None,
    spread_first: bool = False,
) -> Policy:
    """Policy ``name``, built once per process for each distinct set of its options (a
    model's checkpoint is loaded once); ``eval`` and ``eval-language`` share it. The
    ``model`` options (``samples`` ... ``spread_first``) are ignored by the others."""
    options: dict[str, Any] = {"checkpoint": checkpoint, "guidance": guidance, "standoff": standoff}
    if name == "model":
        options.update(
            k=samples,
            refine=refinement,
            verifier=verifier,
            verifier_precision=verifier_precision,
            flow_step=flow_step,
            x0_noise=x0_noise,
            spread_first=spread_first,
        )
    key = json.dumps([name, options], default=repr)  # dataclasses by their fields
    if key not in _policies:
        _policies[key] = make_policy(name, **options)
    return _policies[key]


def policy_for(cfg: EvalConfig) -> Policy:
    """The eval config's policy (:func:`cached_policy`)."""
    return cached_policy(
        cfg.policy,
        checkpoint=cfg.checkpoint,
        guidance=cfg.guidance_weight,
        standoff=cfg.standoff,
        samples=cfg.samples,
        refinement=cfg.refinement if cfg.refine else None,
        verifier=cfg.verifier,
        verifier_precision=cfg.verifier_precision,
        flow_step=cfg.flow_step,
        x0_noise=cfg.x0_noise,
        spread_first=cfg.spread_first,
    )


def _objects(scene) -> Any:
    key = str(scene.meta["object_set"])
    if key not in _object_sets:
        _object_sets[key] = scene.object_set()
    return _object_sets[key]


def _split_objects(data: Path, split: str) -> tuple[str, ...]:
    """The object ids dataset.json lists for ``split`` (empty when it lists none)."""
    try:
        desc = json.loads((data / "dataset.json").read_text())
        return tuple(desc["splits"][split]["object_ids"])
    except (OSError, ValueError, KeyError, TypeError):
        return ()


def _seen_objects(data: Path) -> frozenset[str]:
    return frozenset(_split_objects(data, "train"))


def run_job(
    cfg: EvalConfig, gripper: str, split: str, scene_name: str, policy: Policy | None = None
) -> dict[str, Any]:
    """Run and record one (scene, gripper) job; errors become an error record."""
    from seededgrasp.dataset import schema
    from seededgrasp.dataset.store import read_shard
    from seededgrasp.scenes import load

    t0 = time.perf_counter()
    path = record_path(cfg.out, gripper, split, scene_name)
    head = {"gripper": gripper, "split": split, "scene": scene_name, "settings": settings_key(cfg)}
    try:
        scene = load(cfg.data / schema.scene_path(split, scene_name))
        shard = cfg.data / schema.inscene_path(gripper, split, scene_name)
        gt = read_shard(shard) if shard.exists() else {}
        job = Job(scene, split, scene_name, gripper, gt, cfg.data, _seen_objects(cfg.data))
        policy = policy or policy_for(cfg)
        protocol = make_protocol(cfg.protocol, cfg.lift, cfg.disturbance)
        plan = TrialPlan(
            cfg.seed, cfg.trials_per_scene, cfg.seeder, cfg.every_sample, cfg.targets, cfg.objects
        )
        trials = run_trials(job, policy, protocol, plan, objects=_objects(scene))
        rec = {
            **head,
            "status": "done",
            "trials": trials,
            "note": None if trials else _no_trials(cfg, gripper),
        }
    except SeededGraspError as exc:
        rec = {**head, "status": "error", "error": str(exc)}
    except Exception as exc:  # a damaged file or an unexpected failure: report, go on
        rec = {
            **head,
            "status": "error",
            "error": f"{type(exc).__name__}: {exc}",
            "traceback": traceback.format_exc(),
        }
    rec["seconds"] = time.perf_counter() - t0
    write_json(path, rec)
    return rec


def _no_trials(cfg: EvalConfig, gripper: str) -> str:
    what = f"no {gripper} ground-truth grasps" if cfg.targets == "ground-truth" else "no target"
    return what + (f" on {', '.join(cfg.objects)}" if cfg.objects else "") + " in this scene"


def _check_objects(cfg: EvalConfig) -> None:
    """--objects must name objects of the split (a typo would give an empty eval)."""
    known = _split_objects(cfg.data, cfg.split) if cfg.objects else ()
    if not known:  # a dataset without the list: scenes without the objects give no trials
        return
    unknown = [o for o in cfg.objects if o not in known]
    check(
        not unknown,
        f"--objects {', '.join(unknown)} not in the {cfg.split} split of {cfg.data}; "
        f"its objects: {', '.join(known)}",
    )


def _job(args: tuple[EvalConfig, str, str, str]) -> dict[str, Any]:
    return run_job(*args)


def plan_jobs(cfg: EvalConfig, grippers: list[str]) -> list[tuple[str, str, str]]:
    """(gripper, split, scene) for the split's scene files in the window ``first_scene``,
    ``max_scenes``."""
    folder = cfg.data / "scenes" / cfg.split
    names = sorted(p.name[: -len(".npz")] for p in folder.glob("scene_*.npz"))[cfg.first_scene :]
    if cfg.max_scenes is not None:
        names = names[: cfg.max_scenes]
    return [(g, cfg.split, n) for g in grippers for n in names]


def _window(cfg: EvalConfig, jobs: list[tuple[str, str, str]]) -> dict[str, int] | None:
    """The scene window a --first-scene / --max-scenes run reported on (None: the split)."""
    if not cfg.first_scene and cfg.max_scenes is None:
        return None
    total = len(list((cfg.data / "scenes" / cfg.split).glob("scene_*.npz")))
    return {"first_scene": cfg.first_scene, "scenes": len({j[2] for j in jobs}), "of": total}


def resolve_grippers(cfg: EvalConfig) -> list[str]:
    from seededgrasp.dataset import open_dataset

    ds = open_dataset(cfg.data)
    if cfg.gripper == "all":
        check(bool(ds.grippers), f"dataset {cfg.data} lists no grippers")
        return list(ds.grippers)
    check(
        cfg.gripper in ds.grippers,
        f"gripper {cfg.gripper!r} is not in dataset {cfg.data}; "
        f"its grippers: {', '.join(ds.grippers)} (or --gripper all)",
    )
    return [cfg.gripper]


def _finished(cfg: EvalConfig, jobs: list[tuple[str, str, str]]) -> set[tuple[str, str, str]]:
    """The jobs with a finished record, after refusing a folder that holds records made with
    other settings (read once: what is finished and whose it is)."""
    key = settings_key(cfg)
    bad, done = [], set()
    for j in jobs:
        path = record_path(cfg.out, *j)
        try:
            rec = json.loads(path.read_text())
        except (OSError, ValueError):
            continue
        if not isinstance(rec, dict):
            continue
        if foreign(rec, key):
            bad.append(path)
        elif rec.get("status") == "done":
            done.add(j)
    check(
        not bad,
        f"{len(bad)} record(s) in {cfg.out / RECORDS_DIR} were made with other settings than "
        f"these (e.g. {bad[0] if bad else ''}): a shard run with other flags, or records "
        "copied from another eval; remove them, or evaluate into a new --out",
    )
    return done


def evaluate(
    cfg: EvalConfig, policy: Policy | None = None, progress: bool = True
) -> dict[str, Any]:
    """Run the missing jobs of ``cfg`` and write the report; returns the report dict.

    ``policy`` replaces the one ``cfg`` names (e.g. a :class:`ModelPolicy` around any
    predictor); it runs inline (``workers`` is ignored) since it may not pickle.
    """
    from tqdm import tqdm

    grippers = resolve_grippers(cfg)
    jobs = plan_jobs(cfg, grippers)
    past = f" from --first-scene {cfg.first_scene} on" if cfg.first_scene else ""
    check(bool(jobs), f"no scene files in {cfg.data / 'scenes' / cfg.split}{past}")
    _check_objects(cfg)
    if policy is None:  # a given policy is its own model: cfg.checkpoint is only its label
        pin_checkpoint(cfg)
    resume = partial(
        check_resume, cfg, cfg.out, "an evaluation", ignore=_NOT_RESULTS, upgrade=upgrade_saved(cfg)
    )
    resume()
    done = _finished(cfg, jobs)
    todo = [j for j in jobs if j not in done]
    if todo:  # fail early (a bad checkpoint, an unknown seeder) before anything is written
        p = policy or policy_for(cfg)
        if p.uses_seed and cfg.seeder != "oracle":
            external_seeder(cfg.seeder)
    publish_config(cfg, cfg.out, resume)
    bar = tqdm(total=len(todo), desc="eval", unit="job", disable=not progress)
    t0 = time.perf_counter()
    if cfg.workers == 1 or policy is not None or len(todo) <= 1:
        for j in todo:
            run_job(cfg, *j, policy=policy)
            bar.update(1)
    else:
        from seededgrasp.parallel import process_pool

        with process_pool(min(cfg.workers, len(todo))) as pool:
            for _ in pool.map(_job, [(cfg, *j) for j in todo]):
                bar.update(1)
    bar.close()
    return collect(
        cfg,
        grippers,
        jobs,
        seconds=time.perf_counter() - t0,
        policy_name=policy.name if policy is not None else cfg.policy,
    )


def verifier_used(cfg: EvalConfig) -> str | None:
    """The verifier file the model policy ranked with (``auto`` resolved), None if none."""
    if not verifier_ranks(cfg):
        return None
    if cfg.verifier != "auto":
        return str(cfg.verifier)
    from seededgrasp.model.checkpoint import checkpoint_sha256
    from seededgrasp.pretrained import default_verifier

    try:
        found = default_verifier(cfg.checkpoint_sha256 or checkpoint_sha256(cfg.checkpoint))
    except (OSError, SeededGraspError):
        return None
    return None if found is None else str(found)


def collect(
    cfg: EvalConfig,
    grippers: list[str],
    jobs: list[tuple[str, str, str]],
    seconds: float = 0.0,
    policy_name: str | None = None,
) -> dict[str, Any]:
    """Read every job record and write report.json / report.md / report.png."""
    records: list[dict[str, Any]] = []
    errors: list[dict[str, str]] = []
    done = 0
    key = settings_key(cfg)
    for g, split, name in jobs:
        path = record_path(cfg.out, g, split, name)
        try:
            rec = json.loads(path.read_text())
        except (OSError, ValueError) as exc:
            errors.append({"gripper": g, "scene": f"{split}/{name}", "error": f"no record ({exc})"})
            continue
        other = foreign(rec, key)
        if other or rec.get("status") != "done":
            error = "made with other settings" if other else rec.get("error", "unknown")
            errors.append({"gripper": g, "scene": f"{split}/{name}", "error": error})
            continue
        done += 1
        records.extend(rec["trials"])
    protocol = make_protocol(cfg.protocol, cfg.lift, cfg.disturbance)
    model = (policy_name or cfg.policy) == "model"
    meta = {
        "policy": policy_name or cfg.policy,
        "seeder": "none" if (policy_name or cfg.policy) == "ground-truth" else cfg.seeder,
        "split": cfg.split,
        "data": str(cfg.data),
        "checkpoint": str(cfg.checkpoint) if cfg.checkpoint else None,
        "guidance": cfg.guidance_weight,
        "flow_step": cfg.flow_step if model else None,
        "trials_per_scene": cfg.trials_per_scene,
        "samples": cfg.samples if model else None,
        "refine": cfg.refine if model else None,
        "refine_config": dataclasses.asdict(cfg.refinement) if model and cfg.refine else None,
        "every_sample": cfg.every_sample,
        "targets": cfg.targets,
        "objects": list(cfg.objects),
        "verifier": cfg.verifier if model else None,
        "verifier_used": verifier_used(cfg) if policy_name in (None, "model") else None,
        "verifier_precision": cfg.verifier_precision if model and cfg.verifier != "none" else None,
        "seed": cfg.seed,
        "protocol": protocol.params(),
        "jobs": {"planned": len(jobs), "done": done, "errors": len(errors)},
        "window": _window(cfg, jobs),
        "errors": errors,
        "run_seconds": seconds,
    }
    summary = summarize(records, grippers, meta)
    write_report(summary, cfg.out)
    return summary
