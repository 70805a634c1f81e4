"""The language test (the method's Table 3): does the seed land on the named object, and
does the grasp at that seed hold it?

For each prompt ``{"target", "kind", "text"}`` and each of ``scenes_per_prompt`` scenes, a
cluttered scene holding the target among seeded distractors is dropped and rendered (the
scenes package's own generator, so the VLM sees the usual BEV image), the seeder answers
the prompt's text, and the grasp policy grasps at the seed under the lift test. Per kind:
``recognition`` = seeds on the target / all, ``success`` = lifted / recognised (the grasp
is only scored where the seed was right). One record per (prompt, scene), atomically
written: a rerun does only the missing ones.
"""

from __future__ import annotations

import dataclasses
import json
import os
import time
from functools import partial
from pathlib import Path
from typing import Any

import numpy as np

from seededgrasp.errors import SeededGraspError, check
from seededgrasp.evaluation.config import LanguageConfig
from seededgrasp.evaluation.protocols import LiftProtocol
from seededgrasp.evaluation.seeding import SeedChoice, choose_seed, external_seeder, from_index
from seededgrasp.evaluation.stats import rate_entry
from seededgrasp.io import settings_digest, write_json, write_text
from seededgrasp.rng import rng_for, stable_hash
from seededgrasp.sim import check_resume, publish_config

KINDS = ("easy", "difficult")
LANGUAGE_JSON = "language.json"
LANGUAGE_MD = "language.md"


def read_prompts(path: str | Path, known_ids=None) -> list[dict[str, str]]:
    """The prompts of a prompts file, checked (target known, kind easy|difficult, text)."""
    path = Path(path)
    try:
        data = json.loads(path.read_text())
    except OSError as exc:
        raise SeededGraspError(f"cannot read prompts file {path}: {exc.strerror}") from None
    except ValueError as exc:
        raise SeededGraspError(f"prompts file {path} is not valid JSON ({exc})") from None
    check(
        isinstance(data, dict) and isinstance(data.get("prompts"), list),
        f"prompts file {path} must be a JSON object with a list 'prompts'",
    )
    out = []
    for i, p in enumerate(data["prompts"]):
        check(
            isinstance(p, dict)
            and all(isinstance(p.get(k), str) and p.get(k) for k in ("target", "kind", "text")),
            f"{path}: prompt {i} needs non-empty strings 'target', 'kind' and 'text'",
        )
        check(
            p["kind"] in KINDS, f"{path}: prompt {i} has kind {p['kind']!r}; use easy or difficult"
        )
        if known_ids is not None:
            check(
                p["target"] in known_ids,
                f"{path}: prompt {i} targets {p['target']!r}, which "
                "is not in the object set; check --objects / --objects-dir",
            )
        out.append({"target": p["target"], "kind": p["kind"], "text": p["text"]})
    check(bool(out), f"prompts file {path} has no prompts")
    return out


def resolve_prompts(path: str | Path) -> Path:
    """A prompts file path, or the shipped file of a bare name (``ycb-eval``, ...)."""
    path = Path(path)
    if not path.exists() and path.suffix == "" and os.sep not in str(path):
        return shipped_prompts(str(path))
    return path


def _subset(objects, ids: list[str]):
    from seededgrasp.objects import ObjectSet

    return ObjectSet(objects.name, ids, objects.get, {i: objects.entry(i) for i in ids})


def scene_ids(
    target: str, all_ids: list[str], distractors: tuple[int, int], rng: np.random.Generator
) -> list[str]:
    """The target plus a seeded draw of distractors (no repeats, never the target)."""
    others = [i for i in all_ids if i != target]
    lo, hi = distractors
    n = min(int(rng.integers(lo, hi + 1)), len(others))
    picks = [others[k] for k in rng.choice(len(others), size=n, replace=False)] if n else []
    return [target, *picks]


def make_prompt_scene(
    objects, set_key: str, target: str, cfg: LanguageConfig, prompt: int, j: int, out: Path
):
    """Drop, render and save scene ``j`` of prompt ``prompt``; returns the loaded Scene."""
    from seededgrasp.scenes import load
    from seededgrasp.scenes.drop import DropConfig
    from seededgrasp.scenes.format import write_scene
    from seededgrasp.scenes.generate import SceneConfig, make_scene

    path = out / "scenes" / f"prompt_{prompt:04d}_{j:02d}.npz"
    if not path.is_file():
        ids = scene_ids(
            target,
            list(objects.ids),
            cfg.distractors,
            rng_for(cfg.seed, "language-objects", prompt, j),
        )
        sub = _subset(objects, ids)
        scfg = SceneConfig(drop=DropConfig(min_objects=len(ids), max_objects=len(ids)))
        made = make_scene(sub, set_key, stable_hash(cfg.seed, "language", prompt) % 2**31, j, scfg)
        if made.arrays is None:
            raise SeededGraspError(
                f"scene {j} of prompt {prompt} could not be dropped: {'; '.join(made.reasons)}"
            )
        write_scene(path, made.arrays, made.meta)
    return load(path)


def oracle_language_seed(scene, target: int) -> SeedChoice:
    """The target's cloud point nearest its top centre (mean x, y; highest z): on the target
    by construction, so recognition is 1 and the grasp rate is the policy's upper bound."""
    on = np.flatnonzero(np.asarray(scene.labels) == target)
    check(len(on) > 0, "the target has no cloud points in this scene")
    pts = np.asarray(scene.points, np.float64)[on]
    top = np.r_[pts[:, :2].mean(0), pts[:, 2].max()]
    return from_index(scene, int(on[int(np.argmin(np.linalg.norm(pts - top, axis=1)))]), "oracle")


def shipped_prompts(name: str) -> Path:
    """Path of a prompts file shipped with the package: ``ycb-train``, ``ycb-eval``,
    ``procedural``."""
    from importlib import resources

    path = Path(str(resources.files("seededgrasp.evaluation") / "prompts" / f"{name}.json"))
    check(
        path.is_file(),
        f"no shipped prompts file {name!r}; shipped: ycb-train, ycb-eval, procedural",
    )
    return path


def _object_set(cfg: LanguageConfig):
    from seededgrasp.objects import load_set
    from seededgrasp.scenes.generate import set_key

    key = set_key(cfg.objects, cfg.objects_dir)
    return key, load_set(key)  # shared per process by load_set


def run_prompt(
    cfg: LanguageConfig, i: int, prompt: dict[str, str], j: int, seeder=None, policy=None
) -> dict[str, Any]:
    """One (prompt, scene): build the scene, seed, grasp, test; write and return the record."""
    from seededgrasp.evaluation.policies import Job
    from seededgrasp.grasps.world import HandWorld

    # outside the record's try: a setting that fails stops the run, it is no record's error
    policy = policy or check_settings(cfg, seeder)
    t0 = time.perf_counter()
    rec: dict[str, Any] = {
        "prompt": i,
        "scene": j,
        **prompt,
        "gripper": cfg.gripper,
        "seeder": cfg.seeder,
        "policy": cfg.policy,
    }
    try:
        key, objects = _object_set(cfg)
        scene = make_prompt_scene(objects, key, prompt["target"], cfg, i, j, cfg.out)
        target = next(o.label for o in scene.objects if o.id == prompt["target"])
        rng = rng_for(cfg.seed, "language-seed", i, j)
        if seeder is not None:
            s = seeder.seed(scene, prompt["text"], gripper=cfg.gripper, rng=rng)
            seed = from_index(scene, int(s.index), str(getattr(s, "seeder", "custom")))
        elif cfg.seeder == "oracle":
            seed = oracle_language_seed(scene, target)
        else:
            seed = choose_seed(
                cfg.seeder, scene, prompt["text"], cfg.gripper, np.zeros((0, 1)), rng
            )
        rec.update(
            seed=seed.to_json(),
            recognised=bool(seed.label == target),
            seed_object=scene.objects[seed.label].id if seed.label >= 0 else None,
        )
        rec["success"] = False
        if rec["recognised"]:
            job = Job(scene, "language", f"prompt_{i:04d}_{j:02d}", cfg.gripper, {})
            grasp = policy.propose(job, target, seed, rng_for(cfg.seed, "language-policy", i, j))
            if grasp is not None:
                out = LiftProtocol(cfg.lift).run(
                    HandWorld(scene, cfg.gripper, objects), grasp, target
                )
                rec.update(success=bool(out.success), failure=out.failure, grasp=grasp.to_json())
        rec["status"] = "done"
    except SeededGraspError as exc:
        rec.update(status="error", error=str(exc))
    rec["seconds"] = time.perf_counter() - t0
    write_json(cfg.out / "records" / f"prompt_{i:04d}_{j:02d}.json", rec)
    return rec


_checked: dict[str, Any] = {}
"""A worker's policy per language test, its settings checked once (not per record)."""


def _job(args) -> dict[str, Any]:
    cfg = args[0]
    key = settings_digest(cfg)
    if key not in _checked:
        _checked[key] = check_settings(cfg)
    return run_prompt(*args, None, _checked[key])


def summarize_language(records: list[dict[str, Any]]) -> dict[str, Any]:
    """Per kind and overall: recognition over all scene-prompt pairs, success over the
    recognised ones (each with counts and a 95% Wilson interval)."""
    out: dict[str, Any] = {}
    for kind in (*KINDS, "overall"):
        rs = [r for r in records if r.get("status") == "done" and kind in (r["kind"], "overall")]
        rec_n = sum(r["recognised"] for r in rs)
        ok = sum(bool(r["success"]) for r in rs if r["recognised"])
        recog, succ = rate_entry(rec_n, len(rs)), rate_entry(ok, rec_n)
        out[kind] = {
            "recognition": recog["rate"],
            "success": succ["rate"],
            "pairs": len(rs),
            "recognised": rec_n,
            "grasped": ok,
            "recognition_ci95": recog["ci95"],
            "success_ci95": succ["ci95"],
        }
    return out


def check_settings(cfg: LanguageConfig, seeder=None, policy=None):
    """The grasp policy, after refusing what would fail every record alike: an unknown
    gripper, an unknown seeder (or its missing package or API key), a policy that does not
    build (a checkpoint that is missing or does not load). The seeder and the policy are
    made once per process, by ``eval``'s own code (``external_seeder``,
    ``runner.cached_policy``); a given ``seeder`` / ``policy`` replaces the configured one."""
    from seededgrasp.evaluation.runner import cached_policy
    from seededgrasp.grippers import info

    info(cfg.gripper)  # unknown name: one line listing the valid ones
    if seeder is None and cfg.seeder != "oracle":
        external_seeder(cfg.seeder)
    return policy or cached_policy(
        cfg.policy,
        checkpoint=cfg.checkpoint,
        guidance=cfg.guidance,
        samples=cfg.samples,
        refinement=cfg.refinement if cfg.refine else None,
        verifier=cfg.verifier,
        verifier_precision=cfg.verifier_precision,
    )


def _upgrade(cfg: LanguageConfig):
    """Saved configs from before paths were recorded absolute and inputs by SHA-256, read as
    they ran (a relative path from the working directory; the SHA-256s now given)."""

    from seededgrasp.evaluation.runner import fill_added_fields, upgrade_checkpoint

    def upgrade(old: dict[str, Any]) -> None:
        upgrade_checkpoint(old, cfg)
        if old.get("objects_dir"):
            old["objects_dir"] = str(Path(old["objects_dir"]).expanduser().resolve())
        old.setdefault("objects_sha256", cfg.objects_sha256)
        fill_added_fields(old, cfg)  # folders from before a field: as they ran

    return upgrade


def evaluate_language(
    cfg: LanguageConfig, seeder=None, policy=None, progress: bool = True
) -> dict[str, Any]:
    """Run the missing (prompt, scene) pairs and write language.json / language.md.

    ``seeder`` (an object with ``seed(scene, text, gripper=, rng=)``) and ``policy`` replace
    the configured ones (they run inline). Validate first, write last: the prompts, the
    object set, a resume's settings and :func:`check_settings` are checked before ``out``
    is made.
    """
    from tqdm import tqdm

    from seededgrasp.evaluation.runner import pin_checkpoint
    from seededgrasp.scenes.generate import catalog_sha256

    cfg.prompts = resolve_prompts(cfg.prompts)
    key, objects = _object_set(cfg)
    prompts = read_prompts(cfg.prompts, set(objects.ids))
    if policy is None:  # a given policy is its own model
        pin_checkpoint(cfg)
    cfg.objects_sha256 = catalog_sha256(cfg.objects_dir) if cfg.objects_dir else None
    resume = partial(
        check_resume, cfg, cfg.out, "a language test", ignore=("out", "workers", "json"),
        upgrade=_upgrade(cfg),
    )  # fmt: skip
    resume()
    pairs = [(i, p, j) for i, p in enumerate(prompts) for j in range(cfg.scenes_per_prompt)]

    def done(i: int, j: int) -> bool:
        path = cfg.out / "records" / f"prompt_{i:04d}_{j:02d}.json"
        try:
            return json.loads(path.read_text()).get("status") == "done"
        except (OSError, ValueError):
            return False

    todo = [t for t in pairs if not done(t[0], t[2])]
    # before anything is written (a model's checkpoint is loaded here, once)
    checked = check_settings(cfg, seeder, policy) if todo else None
    publish_config(cfg, cfg.out, resume)
    bar = tqdm(total=len(todo), desc="prompts", unit="scene", disable=not progress)
    if cfg.workers == 1 or seeder is not None or policy is not None:
        for i, p, j in todo:
            run_prompt(cfg, i, p, j, seeder, checked)
            bar.update(1)
    else:
        from seededgrasp.parallel import process_pool

        with process_pool(min(cfg.workers, len(todo) or 1)) as pool:
            for _ in pool.map(_job, [(cfg, i, p, j) for i, p, j in todo]):
                bar.update(1)
    bar.close()
    records = []
    for i, _, j in pairs:
        path = cfg.out / "records" / f"prompt_{i:04d}_{j:02d}.json"
        records.append(json.loads(path.read_text()))
    summary = summarize_language(records)
    summary.update(
        errors=[
            {"prompt": r["prompt"], "scene": r["scene"], "error": r["error"]}
            for r in records
            if r.get("status") != "done"
        ],
        prompts=str(cfg.prompts),
        objects=key,
        seeder=cfg.seeder,
        policy=cfg.policy,
        gripper=cfg.gripper,
        scenes_per_prompt=cfg.scenes_per_prompt,
        checkpoint=str(cfg.checkpoint) if cfg.checkpoint else None,
        samples=cfg.samples if cfg.policy == "model" else None,
        refine=cfg.refine if cfg.policy == "model" else None,
        refine_config=(
            dataclasses.asdict(cfg.refinement) if cfg.policy == "model" and cfg.refine else None
        ),
        verifier=cfg.verifier if cfg.policy == "model" else None,
        verifier_precision=cfg.verifier_precision if cfg.policy == "model" else None,
        seed=cfg.seed,
        protocol={"name": "lift", **dataclasses.asdict(cfg.lift)},
    )
    write_json(cfg.out / LANGUAGE_JSON, summary)
    write_text(cfg.out / LANGUAGE_MD, language_markdown(summary))
    return summary


def language_markdown(summary: dict[str, Any]) -> str:
    n = summary.get("samples")
    lines = [
        f"# Language test: seeder `{summary.get('seeder')}`, policy "
        f"`{summary.get('policy')}`, gripper `{summary.get('gripper')}`",
        "",
        *(
            [
                f"Model `{summary.get('checkpoint')}`: {n} sample{'' if n == 1 else 's'} per "
                f"seed, refine {summary.get('refine')}, verifier `{summary.get('verifier')}`.",
                "",
            ]
            if summary.get("policy") == "model"
            else []
        ),
        "| kind | pairs | recognition % | grasp success % (of recognised) |",
        "|---|---:|---:|---:|",
    ]
    for kind in (*KINDS, "overall"):
        e = summary[kind]
        lines.append(
            f"| {kind} | {e['pairs']} | {100 * e['recognition']:.1f} "
            f"({e['recognised']}) | {100 * e['success']:.1f} ({e['grasped']}) |"
        )
    if summary.get("errors"):
        lines += ["", "Errors:"] + [
            f"- prompt {e['prompt']} scene {e['scene']}: {e['error']}" for e in summary["errors"]
        ]
    return "\n".join(lines) + "\n"
