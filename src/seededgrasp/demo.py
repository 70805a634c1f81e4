"""``seededgrasp demo``: the main job on built-in defaults.

Today it loads the three grippers and a few objects, drops the objects on the table in
MuJoCo, holds each gripper (open) above one of them, and writes a picture and a summary.
Later stages (language seed -> predicted grasp -> lift test) grow from here.
"""

from __future__ import annotations

import json
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import tyro
from tqdm import tqdm

from seededgrasp.errors import check
from seededgrasp.io import save_config, write_json


@dataclass
class DemoConfig:
    """Settings of the demo (all have working defaults)."""

    out: Path = Path("demo_out")
    """Output folder."""
    objects: str = "auto"
    """Object set: 'auto' (YCB when the assets have it, else procedural), a set name or folder."""
    num_objects: int = 5
    """Objects dropped on the table (1-10)."""
    grippers: tuple[str, ...] = ("franka_panda", "robotiq_3finger", "allegro")
    seed: int = 0
    width: int = 640
    height: int = 480
    extra: dict = field(default_factory=dict)

    def __post_init__(self) -> None:
        check(1 <= self.num_objects <= 10, f"num_objects must be 1..10, got {self.num_objects}")
        check(self.width >= 64 and self.height >= 64, "width and height must be >= 64 pixels")


def _object_set(name: str):
    from seededgrasp import objects

    if name != "auto":
        return objects.load_set(name)
    try:
        return objects.load_set("ycb-train")
    except Exception:
        return objects.load_set("procedural")


def run_demo(cfg: DemoConfig) -> dict:
    """Build the world, drop the objects, place the grippers, render, and write outputs."""
    import mujoco

    from seededgrasp import grippers, objects, sim
    from seededgrasp.grippers.render import save_png
    from seededgrasp.grippers.sim import attach_floating
    from seededgrasp.rng import rng_for

    cfg.out.mkdir(parents=True, exist_ok=True)
    save_config(cfg, cfg.out)
    timings: dict[str, float] = {}
    steps = tqdm(total=4, desc="demo", unit="step")
    t0 = time.perf_counter()
    rng = rng_for("demo", cfg.seed)
    oset = _object_set(cfg.objects)
    picked = [oset.get(oset.ids[i]) for i in rng.choice(len(oset), cfg.num_objects, replace=False)]
    hands = [grippers.load(n) for n in cfg.grippers]
    timings["load_s"] = time.perf_counter() - t0
    steps.update()

    t0 = time.perf_counter()
    spec = sim.new_world()
    for i, obj in enumerate(picked):
        ang = 2 * np.pi * i / len(picked)
        xy = 0.2 * np.array([np.cos(ang), np.sin(ang)]) if len(picked) > 1 else np.zeros(2)
        q = rng.normal(size=4)
        objects.add_object(spec, obj, f"obj{i}", pos=[*xy, 0.08 + 0.06 * i], quat=q / np.linalg.norm(q))
    model = spec.compile()
    data = mujoco.MjData(model)
    rested = sim.settle(model, data, max_time=4.0)
    poses = [sim.body_pose(model, data, f"obj{i}") for i in range(len(picked))]
    timings["drop_s"] = time.perf_counter() - t0
    steps.update()

    # grippers hover above the objects, approach axis pointing down
    t0 = time.perf_counter()
    spec2 = sim.new_world()
    for i, obj in enumerate(picked):
        objects.add_object(spec2, obj, f"obj{i}", pos=poses[i][:3, 3],
                           quat=_quat(poses[i][:3, :3]), free=False)
    for j, hand in enumerate(hands):
        target = poses[j % len(poses)][:3, 3]
        R = _down_rotation(hand.approach_axis)
        pos = target + np.array([0, 0, 0.14]) - R @ hand.palm_point
        h = attach_floating(hand, spec2, prefix=f"{hand.name}/", pos=pos, quat=_quat(R))
        h.gripper = hand
    spec2.visual.global_.offwidth = max(cfg.width, 640)
    spec2.visual.global_.offheight = max(cfg.height, 480)
    model2 = spec2.compile()
    data2 = mujoco.MjData(model2)
    for hand in hands:
        q = model2.jnt_qposadr[[model2.joint(f"{hand.name}/{n}").id for n in hand.joint_names]]
        data2.qpos[q] = hand.open_joints
    mujoco.mj_forward(model2, data2)
    image = _render(model2, data2, cfg.width, cfg.height)
    png = save_png(image, cfg.out / "scene.png")
    timings["render_s"] = time.perf_counter() - t0
    steps.update()

    summary = {
        "objects": [
            {"id": o.id, "name": o.name, "description": o.description,
             "position": poses[i][:3, 3].round(4).tolist()}
            for i, o in enumerate(picked)
        ],
        "grippers": [{"name": h.name, "joints": h.num_joints} for h in hands],
        "settled": rested,
        "picture": str(png),
        "timings_s": {k: round(v, 3) for k, v in timings.items()},
    }
    write_json(cfg.out / "summary.json", summary)
    steps.update()
    steps.close()
    return summary


def _quat(R: np.ndarray) -> list[float]:
    from scipy.spatial.transform import Rotation

    x, y, z, w = Rotation.from_matrix(R).as_quat()
    return [w, x, y, z]


def _down_rotation(axis: np.ndarray) -> np.ndarray:
    """A rotation taking the hand's approach ``axis`` to world -z."""
    from scipy.spatial.transform import Rotation

    R, _ = Rotation.align_vectors([[0.0, 0.0, -1.0]], [axis])
    return R.as_matrix()


def _render(model, data, width: int, height: int) -> np.ndarray:
    import mujoco

    from seededgrasp.objects.mjcf import COLLISION_GROUP

    option = mujoco.MjvOption()
    option.geomgroup[COLLISION_GROUP] = 0
    cam = mujoco.MjvCamera()
    cam.lookat[:] = [0.0, 0.0, 0.08]
    cam.distance, cam.azimuth, cam.elevation = 1.2, 120.0, -30.0
    with mujoco.Renderer(model, height=height, width=width) as renderer:
        renderer.update_scene(data, cam, option)
        renderer.scene.flags[mujoco.mjtRndFlag.mjRND_SHADOW] = False
        return renderer.render().copy()


def main(cfg: DemoConfig) -> None:
    summary = run_demo(cfg)
    names = ", ".join(o["name"] for o in summary["objects"])
    print(f"dropped {len(summary['objects'])} objects ({names}); settled: {summary['settled']}")
    print(f"grippers: {', '.join(g['name'] for g in summary['grippers'])}")
    print(f"wrote {summary['picture']} and {cfg.out / 'summary.json'}")
    print(json.dumps(summary["timings_s"]))


if __name__ == "__main__":
    tyro.cli(main)
