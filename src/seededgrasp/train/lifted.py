"""Self-training targets: the generator's own samples that lifted, as a training split.

``seededgrasp eval --split train --every-sample`` lift-tests every one of the K grasps the
generator proposes at a seed (the verifier's labels, docs/verifier.md). The samples that
lifted are grasps the lift test confirms for that (scene, seed, gripper): :func:`lifted_split`
makes each trial one group of the :class:`~seededgrasp.train.tensors.TensorData` layout, its
lifting samples the targets and the trial's seed every row's seed. Fine-tuning a generator
on them (``seededgrasp train --init CKPT --lifted FOLDER ...``) is rejection-sampling
self-training: the flow is pulled toward the modes that hold (docs/model.md).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from seededgrasp.dataset.source import NUM_SEEDS
from seededgrasp.errors import check
from seededgrasp.representation.spec import GripperSpec
from seededgrasp.representation.vector import pose_to_vector
from seededgrasp.train.tensors import Group, TensorData, assemble
from seededgrasp.train.verifier import every_sample_config, labelled_trials, record_grasps


def _folder_data(folder: Path) -> Path:
    """The dataset an every-sample eval folder on train scenes was run on."""
    how = "label with `seededgrasp eval --split train --policy model --every-sample --out DIR`"
    cfg = every_sample_config(folder, how)
    check(
        cfg.get("split") == "train",
        f"{folder} holds {cfg.get('split')}-split trials: training on them would leak the test "
        "scenes; label train scenes (`seededgrasp eval --split train --every-sample`)",
    )
    return Path(cfg["data"])


def lifted_split(
    folders: list[str | Path],
    data: str | Path,
    specs: dict[str, GripperSpec],
    grippers: tuple[str, ...],
    knn: int,
    top: int = 0,
    verifier: str | Path | None = None,
) -> TensorData:
    """The lifting samples of every-sample eval folders on ``data``'s train scenes, one group
    per trial (grippers outside ``grippers`` are left out); with ``top``, only the ``top``
    of each trial that ``verifier`` scores highest."""
    from seededgrasp.scenes import load

    rank = None if not top else _Ranker(Path(verifier))
    check(bool(folders), "no --lifted folders given")
    scene_index: dict[str, int] = {}
    xyz, nrm, cur = [], [], []
    groups: list[Group] = []
    for folder in map(Path, folders):
        made_on = _folder_data(folder)
        check(
            made_on.resolve() == Path(data).resolve(),
            f"{folder} was labelled on {made_on}, not on {data}; train with --data {made_on}",
        )
        for rec, trials in labelled_trials(folder, grippers):
            for t in trials:
                ok = [s for s in t["samples"] if s["success"]]
                if not ok:
                    continue
                name = rec["scene"]
                if name not in scene_index:
                    scene = load(Path(data) / "scenes" / "train" / f"{name}.npz")
                    scene_index[name] = len(xyz)
                    xyz.append(scene.points.astype(np.float32))
                    nrm.append(scene.normals.astype(np.float32))
                    cur.append(scene.curvature.astype(np.float32))
                    if rank is not None:
                        rank.add_scene(name, scene)
                if rank is not None and len(ok) > top:
                    ok = rank.best(ok, top, rec["gripper"], name, int(t["seed"]["index"]))
                p = record_grasps(ok)
                spec = specs[rec["gripper"]]
                vec = pose_to_vector(
                    p.palm, p.rot, p.joints, np.zeros(3), spec
                )  # (M, 22) world palm
                seeds = np.full((len(ok), NUM_SEEDS), int(t["seed"]["index"]), np.int64)
                gid, sid = grippers.index(rec["gripper"]), scene_index[name]
                groups.append((gid, sid, len(groups), vec[:, :3], vec[:, 3:6], vec[:, 6:], seeds))
    check(
        bool(groups),
        f"no lifting samples of {', '.join(grippers)} in {', '.join(map(str, folders))}",
    )
    return assemble(groups, list(scene_index), xyz, nrm, cur, grippers, knn)


class _Ranker:
    """Scores a trial's lifting samples with a verifier; each scene's geometry (cloud,
    normals, table plane, k-d tree) is taken once from the scene the split loads."""

    def __init__(self, path: Path) -> None:
        from seededgrasp.predict.verify import Verifier

        self.verifier = Verifier.load(path)
        self.hands: dict = {}
        self.views: dict = {}

    def add_scene(self, name: str, scene) -> None:
        from seededgrasp.predict.view import SceneView

        self.views[name] = SceneView.of(scene)

    def best(
        self, samples: list[dict], top: int, gripper: str, scene: str, seed_index: int
    ) -> list[dict]:
        import seededgrasp.grippers as gr

        check(
            self.verifier.knows(gripper),
            f"--lifted-verifier has no net for {gripper}; give one trained on its grasps",
        )
        if gripper not in self.hands:
            self.hands[gripper] = gr.load(gripper)
        view = self.views[scene]
        seed = view.cloud[seed_index]
        p = self.verifier.score(self.hands[gripper], record_grasps(samples), view, seed)  # (M,)
        keep = np.sort(np.argsort(-p, kind="stable")[:top])
        return [samples[i] for i in keep]
