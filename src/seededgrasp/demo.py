"""``seededgrasp demo``: the main job on built-in defaults.

Today: load the three grippers, generate one cluttered scene (objects dropped on the table in
MuJoCo, four RGB-D views and the bird's-eye image fused into a 2048-point cloud), hold each
gripper open above one of the objects, and write pictures and a summary. Later stages
(language seed -> predicted grasp -> lift test) grow from here.
"""

from __future__ import annotations

import json
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from tqdm import tqdm

from seededgrasp.errors import check
from seededgrasp.io import save_config, write_json


@dataclass
class DemoConfig:
    """Settings of the demo (all have working defaults)."""

    out: Path = Path("demo_out")
    """Output folder."""
    objects: str = "auto"
    """Object set: 'auto' (ycb-train when the assets have it, else procedural), a set or folder."""
    num_objects: int = 5
    """Objects dropped on the table (1-10)."""
    grippers: tuple[str, ...] = ("franka_panda", "robotiq_3finger", "allegro")
    seed: int = 0
    width: int = 640
    height: int = 480

    def __post_init__(self) -> None:
        check(1 <= self.num_objects <= 10, f"num_objects must be 1..10, got {self.num_objects}")
        check(self.width >= 64 and self.height >= 64, "width and height must be >= 64 pixels")


def _object_set_name(name: str) -> str:
    from seededgrasp import objects

    if name != "auto":
        return name
    try:
        objects.load_set("ycb-train")
        return "ycb-train"
    except Exception:
        return "procedural"


def run_demo(cfg: DemoConfig, progress: bool = True) -> dict:
    """Generate a scene, place the grippers over it, render, and write the outputs."""
    import mujoco

    from seededgrasp import grippers, scenes
    from seededgrasp.grippers.render import save_png
    from seededgrasp.grippers.sim import attach_floating
    from seededgrasp.scenes.drop import DropConfig
    from seededgrasp.scenes.generate import GenerateConfig, SceneConfig, generate
    from seededgrasp.scenes.show import render_figure

    cfg.out.mkdir(parents=True, exist_ok=True)
    save_config(cfg, cfg.out)
    timings: dict[str, float] = {}
    bar = tqdm(total=4, desc="demo", unit="step", disable=not progress)

    t0 = time.perf_counter()
    hands = [grippers.load(n) for n in cfg.grippers]
    set_name = _object_set_name(cfg.objects)
    timings["load_s"] = time.perf_counter() - t0
    bar.update()

    t0 = time.perf_counter()
    drop = DropConfig(min_objects=cfg.num_objects, max_objects=cfg.num_objects)
    gen = GenerateConfig(out=cfg.out / "scenes", count=1, objects=set_name, seed=cfg.seed,
                         scene=SceneConfig(drop=drop))
    run = generate(gen, progress=False)
    paths = scenes.list_dir(gen.out)
    check(bool(paths), f"the demo scene could not be made: {run.get('dropped')}")
    scene = scenes.load(paths[0])
    figure = render_figure(scene, cfg.out / "scene.png")
    timings["scene_s"] = time.perf_counter() - t0
    bar.update()

    # each gripper hovers above one object, approach axis pointing down
    t0 = time.perf_counter()
    spec = scene.build_world()
    for j, hand in enumerate(hands):
        target = scene.objects[j % len(scene.objects)].pos
        R = _down_rotation(hand.approach_axis)
        pos = np.asarray(target) + np.array([0.0, 0.0, 0.15]) - R @ hand.palm_point
        attach_floating(hand, spec, prefix=f"{hand.name}/", pos=pos, quat=_quat(R))
    spec.visual.global_.offwidth = max(cfg.width, 640)
    spec.visual.global_.offheight = max(cfg.height, 480)
    model = spec.compile()
    data = mujoco.MjData(model)
    for hand in hands:
        qadr = model.jnt_qposadr[[model.joint(f"{hand.name}/{n}").id for n in hand.joint_names]]
        data.qpos[qadr] = hand.open_joints
    mujoco.mj_forward(model, data)
    picture = save_png(_render(model, data, cfg.width, cfg.height), cfg.out / "grippers.png")
    timings["render_s"] = time.perf_counter() - t0
    bar.update()

    on_table = float(np.mean(scene.labels < 0))
    summary = {
        "scene": str(paths[0]),
        "object_set": set_name,
        "objects": [{"id": o.id, "name": o.name, "description": o.description,
                     "position": np.round(o.pos, 4).tolist()} for o in scene.objects],
        "cloud": {"points": int(len(scene.points)), "fraction_on_table": round(on_table, 3)},
        "grippers": [{"name": h.name, "joints": h.num_joints} for h in hands],
        "pictures": {"scene": str(figure), "grippers": str(picture)},
        "timings_s": {k: round(v, 3) for k, v in timings.items()},
    }
    write_json(cfg.out / "summary.json", summary)
    bar.update()
    bar.close()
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
    cam.distance, cam.azimuth, cam.elevation = 1.0, 120.0, -35.0
    with mujoco.Renderer(model, height=height, width=width) as renderer:
        renderer.update_scene(data, cam, option)
        renderer.scene.flags[mujoco.mjtRndFlag.mjRND_SHADOW] = False
        return renderer.render().copy()


def main(cfg: DemoConfig) -> None:
    """Run the demo and print a summary."""
    summary = run_demo(cfg)
    names = ", ".join(o["name"] for o in summary["objects"])
    print(f"scene: {len(summary['objects'])} objects ({names}) from {summary['object_set']}; "
          f"cloud {summary['cloud']['points']} points, "
          f"{summary['cloud']['fraction_on_table']:.0%} on the table")
    print(f"grippers: {', '.join(g['name'] for g in summary['grippers'])}")
    print(f"wrote {summary['pictures']['scene']}, {summary['pictures']['grippers']} and "
          f"{cfg.out / 'summary.json'}")
    print(json.dumps(summary["timings_s"]))
