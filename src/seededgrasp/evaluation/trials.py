"""The trials of one (scene, gripper): which targets, which seeds, which grasps, the tests.

Targets are the scene objects that have ground-truth in-scene grasps for the gripper, so
every policy is tested on the same (scene, object) pairs as the ground-truth row (or every
object the cloud sees; either narrowed to some object ids). Trial
``t`` takes the target ``order[t % n]`` of a seeded permutation, and draws its seed and its
grasp from ``rng_for(seed, "seed"|"policy", split, scene, gripper, t)``: the same settings
give the same trials whichever worker runs them and whatever ran before.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from typing import Any

import numpy as np

from seededgrasp.evaluation.policies import Job, Policy
from seededgrasp.evaluation.protocols import GraspProtocol
from seededgrasp.evaluation.seeding import SeedChoice, choose_seed
from seededgrasp.grasps.world import HandWorld
from seededgrasp.rng import rng_for


@dataclass(frozen=True)
class TrialPlan:
    """Settings shared by every trial of a run."""

    seed: int = 0
    trials_per_scene: int = 10
    seeder: str = "oracle"
    every_sample: bool = False
    """Lift-test every grasp of the policy's ``candidates`` (best first), not only the first."""
    targets: str = "ground-truth"
    """``ground-truth`` (objects with in-scene grasps) or ``visible`` (>= VISIBLE_POINTS)."""
    objects: tuple[str, ...] = ()
    """Only these object ids are targets (empty: every object ``targets`` allows)."""


VISIBLE_POINTS = 20
"""An object is a ``visible`` target with at least this many scene cloud points."""


def targets_of(job: Job, mode: str = "ground-truth", objects: tuple[str, ...] = ()) -> list[int]:
    """Scene labels with ground-truth grasps for the job's gripper (or, with ``visible``,
    with at least VISIBLE_POINTS cloud points), sorted; with ``objects``, only those ids."""
    found = _targets(job, mode)
    if objects:
        return [k for k in found if job.scene.objects[k].id in objects]
    return found


def _targets(job: Job, mode: str) -> list[int]:
    if mode == "visible":
        labels, counts = np.unique(np.asarray(job.scene.labels), return_counts=True)
        n = len(job.scene.objects)
        return [
            int(k)
            for k, c in zip(labels, counts, strict=True)
            if 0 <= k < n and c >= VISIBLE_POINTS
        ]
    if not job.gt or len(job.gt.get("object_index", ())) == 0:
        return []
    return sorted({int(k) for k in np.asarray(job.gt["object_index"])})


def sample_record(out, grasp) -> dict[str, Any]:
    """One tested sample of an ``every_sample`` trial: outcome, penetration, the grasp."""
    d = out.details
    return {
        "success": bool(out.success),
        "failure": out.failure,
        "penetration": d.get("penetration"),
        "penetrated": d.get("penetrated"),
        "grasp": grasp.to_json(),
    }


def _instruction(job: Job, target: int) -> str:
    return str(job.scene.objects[target].name)


def run_trials(
    job: Job,
    policy: Policy,
    protocol: GraspProtocol,
    plan: TrialPlan,
    world: HandWorld | None = None,
    objects=None,
) -> list[dict[str, Any]]:
    """Every trial of ``job``: one record (a JSON-able dict) per trial."""
    targets = targets_of(job, plan.targets, plan.objects)
    if not targets:
        return []
    order = rng_for(plan.seed, "targets", job.split, job.name, job.gripper).permutation(
        len(targets)
    )
    records = []
    for t in range(plan.trials_per_scene):
        target = targets[int(order[t % len(targets)])]
        obj = job.scene.objects[target]
        rec: dict[str, Any] = {
            "trial": t,
            "scene": job.scene_id,
            "gripper": job.gripper,
            "target": target,
            "object": obj.id,
            "policy": policy.name,
            "protocol": protocol.name,
            "seeder": plan.seeder if policy.uses_seed else "none",
            "success": False,
            "failure": None,
            "skipped": None,
        }
        t0 = time.perf_counter()
        seed: SeedChoice | None = None
        if policy.uses_seed:
            rows = job.gt_rows(target)
            seeds = np.asarray(job.gt["seeds"])[rows] if len(rows) else np.zeros((0, 1))
            seed = choose_seed(
                plan.seeder,
                job.scene,
                _instruction(job, target),
                job.gripper,
                seeds,
                rng_for(plan.seed, "seed", job.split, job.name, job.gripper, t),
            )
            if seed is None:
                rec["skipped"] = "no seed"
                records.append(rec)
                continue
            rec["seed"] = seed.to_json()
            rec["seed_on_target"] = seed.label == target
        rng = rng_for(plan.seed, "policy", job.split, job.name, job.gripper, t)
        if plan.every_sample:
            grasps = policy.candidates(job, target, seed, rng)
            grasp = grasps[0] if grasps else None
        else:
            grasp = policy.propose(job, target, seed, rng)
        t1 = time.perf_counter()
        if grasp is None:
            rec["skipped"] = f"the {policy.name} policy has no grasp for {obj.id}"
            records.append(rec)
            continue
        if world is None:
            world = HandWorld(job.scene, job.gripper, objects)
        t2 = time.perf_counter()
        out = protocol.run(world, grasp, target)
        if plan.every_sample:
            rec["samples"] = [sample_record(out, grasp)]
            rec["samples"] += [sample_record(protocol.run(world, g, target), g) for g in grasps[1:]]
        t3 = time.perf_counter()
        rec.update(
            success=bool(out.success),
            failure=out.failure,
            grasp=grasp.to_json(),
            details=out.details,
            timings={"policy_s": t1 - t0, "world_s": t2 - t1, "sim_s": t3 - t2},
        )
        records.append(rec)
    return records
