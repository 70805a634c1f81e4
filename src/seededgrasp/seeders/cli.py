"""``seededgrasp seed list|run``: the seeders, and one seed for a scene and an instruction."""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path
from typing import Annotated

import tyro

from seededgrasp.errors import check


def list_() -> None:
    """Print the seeder specs and what each needs."""
    from seededgrasp.seeders.providers import PROVIDERS

    print("pixel:Y,X      a BEV pixel (y, x) in 0..1000")
    print("point:X,Y,Z    a world point (m), snapped to the nearest cloud point")
    print("label          the instruction matched to the scene's object names (MiniLM)")
    print(
        "oracle[:N]     a dataset grasp's ground-truth seed (--dataset; --sample or :N; --gripper)"
    )
    for p in PROVIDERS.values():
        url = (
            f", {p.url_env} (default {p.default_url})"
            if p.default_url
            else (f", {p.url_env}" if p.url_env else "")
        )
        print(f"vlm:{p.name:<10} {p.model} [{p.coords}]; key {' or '.join(p.key_envs)}{url}")


@dataclass
class RunArgs:
    """``seededgrasp seed run``: one seed for SCENE and PROMPT."""

    scene: Path
    """A scene file (``seededgrasp scenes generate``)."""
    prompt: str
    """The instruction, e.g. "the red mug"."""
    seeder: str = "label"
    """pixel:Y,X | point:X,Y,Z | label | oracle[:N] | vlm:PROVIDER[/MODEL] (``seed list``)."""
    model: str | None = None
    """VLM model (overrides the provider default and the spec's /MODEL)."""
    base_url: str | None = None
    """VLM endpoint (else the provider's env variable or default). Keys come from env only."""
    timeout_s: float = 60.0
    """VLM: wall-clock limit of the whole request, retries included (seconds)."""
    retries: int = 3
    """VLM: retries after the first attempt (429, 5xx, dropped connections), 0..10."""
    dataset: Path | None = None
    """oracle: the dataset folder."""
    sample: int | None = None
    """oracle: the grasp index in --split (among --gripper's grasps if given); = oracle:N."""
    split: str = "eval"
    """oracle: the dataset split (train | eval)."""
    gripper: str | None = None
    """oracle: --sample counts only this gripper's grasps (one of the dataset's grippers)."""
    seed: int = 0
    """Random seed (the oracle's pick)."""
    json: Annotated[bool, tyro.conf.arg(name="json")] = False
    """Print the seed as JSON."""

    def __post_init__(self) -> None:
        check(self.seed >= 0, f"--seed must be >= 0, got {self.seed}")
        check(self.sample is None or self.sample >= 0, f"--sample must be >= 0, got {self.sample}")
        from seededgrasp.seeders import KINDS

        kind = self.seeder.strip().partition(":")[0]
        if kind in KINDS and kind != "oracle":  # an unknown kind is named by seeders.get
            for flag, value in (
                ("--dataset", self.dataset),
                ("--sample", self.sample),
                ("--gripper", self.gripper),
            ):
                check(
                    value is None,
                    f"{flag} is for the oracle seeder; the {kind} seeder does not use it: drop it",
                )


def run(args: RunArgs) -> None:
    """Choose a seed point on SCENE for PROMPT with SEEDER and print it."""
    import numpy as np

    import seededgrasp.seeders as seeders
    from seededgrasp.scenes import load

    kind = args.seeder.strip().partition(":")[0]
    opts: dict = {}
    if kind == "vlm":
        opts = {"timeout_s": args.timeout_s, "retries": args.retries}
        if args.model:
            opts["model"] = args.model
        if args.base_url:
            opts["base_url"] = args.base_url
    elif kind == "oracle":
        opts = {
            "dataset": args.dataset,
            "sample": args.sample,
            "split": args.split,
            "gripper": args.gripper,
        }
    seeder = seeders.get(args.seeder, **opts)
    scene = load(args.scene)
    seed = seeder.seed(scene, args.prompt, args.gripper, np.random.default_rng(args.seed))
    if args.json:
        print(json.dumps(seed.to_json(), indent=2))
        return
    px = "none" if seed.pixel is None else f"({seed.pixel[0]:.1f}, {seed.pixel[1]:.1f})"
    print(
        f"seed by {seed.seeder}: object {seed.object_name or 'table'} ({seed.object}), "
        f"pixel {px}, point {np.round(seed.point, 4).tolist()} (cloud index {seed.index})"
    )
    if seed.explanation:
        print(f"  {seed.explanation}")


COMMANDS = {"list": list_, "run": run}
