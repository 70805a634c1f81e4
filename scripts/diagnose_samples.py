"""Is a generator's error imprecision or a bias? Sampled grasps against the ground truth.

For the first ``--groups`` (scene, object) groups of each gripper in a split, K grasps are
sampled at the first ground-truth seed of the group's first grasp (as validation does) and
compared with the nearest ground-truth grasp of that object (by palm distance):

- ``palm_err_mm``: palm distance; ``rot_err_deg``: rotation angle to that same nearest
  grasp; ``pose_err_mm``: distance to the nearest ground truth in palm mm + 1 mm per degree;
  ``approach_err_deg``: angle from the sample's approach axis to the nearest approach of any
  ground truth of the object; ``approach_vs_normal_deg`` (sample) and
  ``gt_approach_vs_normal_deg`` (the group's first ground truth): angle from the approach to
  minus the seed normal (the canonical start's approach);
  ``depth_mm``: palm offset along the ground truth's
  approach axis (> 0: deeper into the object than the ground truth);
- ``closure``: where the sampled joints lie on the line from the open joints (0) to the
  ground truth's (1), a least-squares projection; a bias toward the open start shows as a
  median well below 1, imprecision as a spread around 1;
- ``min_z_mm``: the lowest hand surface point above the table (z = 0) for the sample, for
  the sample's pose with the ground truth's joints, and for the ground truth's pose with
  the sample's joints: which of the two (pose or joints) puts links under the table;
- ``floor``: over the groups with two ground truths or more, the mean palm error (as
  validation: per group, then over groups) beside its leave-one-out floor
  (``train.validate.palm_error_floor``: how far a held-out ground truth lies from the
  others, what a perfect sampler of the data scores) and the canonical start's palm error
  (no model): where the palm error stops saying how good the samples are.

    python scripts/diagnose_samples.py --data DIR --checkpoint FILE [--k 32] [--groups 40]
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

from seededgrasp import grippers as grippers_pkg
from seededgrasp.dataset import grasp_source
from seededgrasp.errors import SeededGraspError
from seededgrasp.io import write_json
from seededgrasp.model.checkpoint import checkpoint_config, load_checkpoint, sampler_from
from seededgrasp.representation.vector import canonical_grasp
from seededgrasp.train.validate import palm_error_floor


def lowest_z(hand, palm: np.ndarray, rot: np.ndarray, joints: np.ndarray) -> np.ndarray:
    """(K,) lowest surface point height of K hands (palm (K, 3), rot (K, 3, 3), joints)."""
    pts = hand.surface_points(joints, 256) - hand.palm_point  # (K, n, 3) palm frame
    world = np.einsum("kij,knj->kni", rot, pts) + palm[:, None]
    return world[..., 2].min(axis=1)


def diagnose(data: Path, checkpoint: Path, split: str, k: int, groups: int) -> dict:
    ckpt = load_checkpoint(checkpoint)
    sampler = sampler_from(ckpt, checkpoint)
    radius = checkpoint_config(ckpt).seed_radius  # training's targets
    source = grasp_source(data, split)
    out: dict[str, dict] = {}
    for g in source.grippers():
        hand = grippers_pkg.load(g)
        spec = sampler.specs[g]
        rows: dict[str, list] = {
            k_: []
            for k_ in (
                "palm_err_mm",
                "rot_err_deg",
                "pose_err_mm",
                "approach_err_deg",
                "approach_vs_normal_deg",
                "gt_approach_vs_normal_deg",
                "depth_mm",
                "closure",
                "z",
                "z_gt_joints",
                "z_gt_pose",
                "z_gt",
            )
        }
        n = 0
        per_group: dict[str, list[float]] = {"err": [], "floor": [], "canonical": [], "m": []}
        for scene in source.scenes(g):
            for obj in source.objects(g, scene):
                if n == groups:
                    break
                n += 1
                b = source.grasps(g, scene, obj)
                s = sampler.sample(
                    b.scene_points,
                    b.scene_normals,
                    b.scene_curvature,
                    int(b.seed_indices[0, 0]),
                    g,
                    k=k,
                    seed=n,
                )
                d = np.linalg.norm(s.palm_position[:, None] - b.palm_positions[None], axis=-1)
                near = d.argmin(axis=1)  # (K,)
                seed = int(b.seed_indices[0, 0])
                start = canonical_grasp(
                    b.scene_points[seed], b.scene_normals[seed], spec, sampler.flow.standoff
                )[0]
                per_group["err"].append(1000 * d.min(axis=1).mean())
                per_group["floor"].append(1000 * palm_error_floor(b, seed, radius))
                per_group["m"].append(len(b))
                per_group["canonical"].append(
                    1000 * np.linalg.norm(b.palm_positions - start, axis=-1).min()
                )
                gt_palm, gt_rot, gt_q = (
                    b.palm_positions[near],
                    b.hand_rotations[near],
                    b.joints[near],
                )
                approach = np.einsum("kij,j->ki", gt_rot, spec.approach_axis)  # (K, 3)
                rows["palm_err_mm"] += list(1000 * d.min(axis=1))
                rel = np.einsum("kji,gjl->kgil", s.hand_rotation, b.hand_rotations)  # (K, G, 3, 3)
                ang = np.arccos(np.clip((np.trace(rel, axis1=-2, axis2=-1) - 1) / 2, -1, 1))
                rows["rot_err_deg"] += list(np.degrees(ang[np.arange(len(near)), near]))
                # nearest ground truth in a pose metric: palm mm + 1 mm per degree
                rows["pose_err_mm"] += list((1000 * d + np.degrees(ang)).min(axis=1))
                # approach directions (blind to the symmetric roll of a parallel gripper)
                ap_s = np.einsum("kij,j->ki", s.hand_rotation, spec.approach_axis)
                ap_g = np.einsum("gij,j->gi", b.hand_rotations, spec.approach_axis)
                cos = np.clip(ap_s @ ap_g.T, -1, 1)
                rows["approach_err_deg"] += list(np.degrees(np.arccos(cos.max(axis=1))))
                nrm = b.scene_normals[int(b.seed_indices[0, 0])]
                rows["approach_vs_normal_deg"] += list(
                    np.degrees(np.arccos(np.clip(-ap_s @ nrm, -1, 1)))
                )
                rows["gt_approach_vs_normal_deg"] += list(
                    np.degrees(np.arccos(np.clip(-ap_g[:1] @ nrm, -1, 1)))
                )
                rows["depth_mm"] += list(1000 * ((s.palm_position - gt_palm) * approach).sum(-1))
                span = gt_q - spec.open_joints
                c = ((s.joints - spec.open_joints) * span).sum(-1) / np.maximum(
                    (span * span).sum(-1), 1e-12
                )
                rows["closure"] += list(c)
                rows["z"] += list(1000 * lowest_z(hand, s.palm_position, s.hand_rotation, s.joints))
                rows["z_gt_joints"] += list(
                    1000 * lowest_z(hand, s.palm_position, s.hand_rotation, gt_q)
                )
                rows["z_gt_pose"] += list(1000 * lowest_z(hand, gt_palm, gt_rot, s.joints))
                rows["z_gt"] += list(1000 * lowest_z(hand, gt_palm, gt_rot, gt_q))
            if n == groups:
                break
        summary = {"groups": n, "samples": len(rows["closure"])}
        for key, v in rows.items():
            a = np.asarray(v)
            summary[key] = {
                "median": float(np.median(a)),
                "p10": float(np.percentile(a, 10)),
                "p90": float(np.percentile(a, 90)),
            }
        for key in ("z", "z_gt_joints", "z_gt_pose", "z_gt"):
            summary[f"below_table_{key}"] = float(np.mean(np.asarray(rows[key]) < 0))
        pg = {k_: np.asarray(v) for k_, v in per_group.items()}
        multi = np.isfinite(pg["floor"])  # groups with two ground truths or more
        summary["floor"] = {
            "groups": int(multi.sum()),
            "grasps_per_group_median": float(np.median(pg["m"][multi])) if multi.any() else 0.0,
            "palm_err_mm": float(pg["err"][multi].mean()) if multi.any() else None,
            "floor_mm": float(pg["floor"][multi].mean()) if multi.any() else None,
            "canonical_mm": float(pg["canonical"][multi].mean()) if multi.any() else None,
            "palm_err_all_groups_mm": float(pg["err"].mean()),
        }
        out[g] = summary
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--data", type=Path, required=True)
    ap.add_argument("--checkpoint", type=Path, required=True)
    ap.add_argument("--split", default="eval")
    ap.add_argument("--k", type=int, default=32)
    ap.add_argument("--groups", type=int, default=40)
    ap.add_argument("--out", type=Path, default=None)
    a = ap.parse_args()
    try:
        res = diagnose(a.data, a.checkpoint, a.split, a.k, a.groups)
    except SeededGraspError as e:  # a user mistake: one line, exit 2, as the CLI does
        print(f"error: {e}", file=sys.stderr)
        raise SystemExit(2) from None
    if a.out:  # what made it, then one summary per gripper (scripts/results.py --diagnose)
        a.out.parent.mkdir(parents=True, exist_ok=True)
        made = {"checkpoint": str(a.checkpoint), "split": a.split, "k": a.k, "groups": a.groups}
        write_json(a.out, {**made, "grippers": res})
    for g, r in res.items():
        print(
            f"{g}: palm err {r['palm_err_mm']['median']:.1f} mm, rot err "
            f"{r['rot_err_deg']['median']:.0f} deg, pose err {r['pose_err_mm']['median']:.1f}, "
            f"approach err {r['approach_err_deg']['median']:.0f} deg (vs normal: sample "
            f"{r['approach_vs_normal_deg']['median']:.0f}, GT {r['gt_approach_vs_normal_deg']['median']:.0f}), depth {r['depth_mm']['median']:+.1f} mm, "
            f"closure {r['closure']['median']:.2f} (p10 {r['closure']['p10']:.2f}, p90 "
            f"{r['closure']['p90']:.2f}); below table: sample {r['below_table_z']:.0%}, "
            f"sample pose + GT joints {r['below_table_z_gt_joints']:.0%}, GT pose + sample "
            f"joints {r['below_table_z_gt_pose']:.0%}, GT {r['below_table_z_gt']:.0%}"
        )
        f = r["floor"]
        if f["groups"]:
            print(
                f"  palm err {f['palm_err_mm']:.1f} mm against its floor {f['floor_mm']:.1f} "
                f"(canonical start {f['canonical_mm']:.1f}) over {f['groups']} groups"
            )


if __name__ == "__main__":
    main()
