"""Named, overridable settings of the simulated grasp tests (the method's lift test and the
six-direction disturbance test). Every report carries the resolved values.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

from seededgrasp.errors import check
from seededgrasp.predict.refine import RefineConfig
from seededgrasp.predict.verify import Precision, resolve_precision

PREGRASP_CHOICES = ("grasp", "open")


def verifier_ranks(cfg) -> bool:
    """Whether a verifier may rank an eval's (or language test's) samples: a model's K > 1,
    without --verifier none."""
    return cfg.policy == "model" and cfg.samples > 1 and cfg.verifier != "none"


def ranking_precision(cfg) -> str:
    """The precision an eval's (or language test's) verifier ranks in, ``auto`` made concrete
    for this CPU; float32 where no verifier ranks (another policy, one sample, none)."""
    return resolve_precision(cfg.verifier_precision if verifier_ranks(cfg) else "float32")


def _filter():
    from seededgrasp.grasps.filter import FilterConfig

    return FilterConfig()


@dataclass(frozen=True)
class LiftConfig:
    """The method's lift test: place, reject penetration, close until contact, lift, hold."""

    max_penetration: float = 0.010
    """A grasp fails at once (``initial_penetration``) if the placed hand is deeper than this
    (m) inside any object or the table (MuJoCo contact depth, hand vs. everything else). The
    transfer filter's limit (10 mm) is the default, so the two agree on what 'significant' is."""
    object_solref: tuple[float, float] = field(default_factory=lambda: _filter().object_solref)
    """Contact solref of the scene objects during the test: the mid-air filter's stiff contact
    (default), so a squeezing hand sinks ~1 mm as it did when the grasp was filtered instead of
    the 1-2 cm MuJoCo's soft default gives (that mismatch made filtered grasps slip here)."""
    object_solimp: tuple[float, float, float] = field(
        default_factory=lambda: _filter().object_solimp
    )
    """Contact solimp of the scene objects during the test (see ``object_solref``)."""
    pregrasp: str = "grasp"
    """Joint values the hand is placed with: ``grasp`` = the grasp's own joints as pre-shape
    (MGG's protocol), ``open`` = the gripper's open joints."""
    close_speed: float = 1.0
    """Finger target speed in joint ranges per second times |transfer_close_dir| (the mid-air filter's value)."""
    close_time: float = 0.5
    """At most this many seconds of closing before the squeeze (the filter's settle time)."""
    squeeze_time: float = 0.2
    """Seconds of squeezing once the contact threshold is met (the filter's value)."""
    lift_height: float = 0.30
    """The mocap body rises this much (m) (the method: 30 cm)."""
    lift_time: float = 1.5
    """Seconds of the lift; a minimum-jerk profile (zero speed and acceleration at both ends)."""
    hold_time: float = 1.0
    """Seconds held at the top before the object is checked (a drop shows up here)."""
    height_tolerance: float = 0.02
    """The target must have risen at least ``lift_height - height_tolerance`` (m): the hand
    may let it slide this much (MGG's 2 cm tolerance)."""

    def __post_init__(self) -> None:
        check(
            self.max_penetration >= 0, f"max_penetration must be >= 0 m, got {self.max_penetration}"
        )
        check(
            len(self.object_solref) == 2 and self.object_solref[0] > 0,
            f"object_solref must be (timeconst > 0, dampratio), got {self.object_solref}",
        )
        check(
            len(self.object_solimp) == 3 and 0 < self.object_solimp[0] <= self.object_solimp[1] < 1,
            f"object_solimp must be (dmin, dmax, width) with 0 < dmin <= dmax < 1, got "
            f"{self.object_solimp}",
        )
        check(
            self.pregrasp in PREGRASP_CHOICES,
            f"pregrasp must be one of {', '.join(PREGRASP_CHOICES)}, got {self.pregrasp!r}",
        )
        check(self.close_speed > 0, f"close_speed must be > 0, got {self.close_speed}")
        check(self.close_time > 0, f"close_time must be > 0 s, got {self.close_time}")
        check(self.squeeze_time >= 0, f"squeeze_time must be >= 0 s, got {self.squeeze_time}")
        check(self.lift_height > 0, f"lift_height must be > 0 m, got {self.lift_height}")
        check(self.lift_time > 0, f"lift_time must be > 0 s, got {self.lift_time}")
        check(self.hold_time >= 0, f"hold_time must be >= 0 s, got {self.hold_time}")
        check(
            0 <= self.height_tolerance < self.lift_height,
            f"height_tolerance must be in [0, lift_height), got {self.height_tolerance}",
        )


@dataclass(frozen=True)
class DisturbanceConfig:
    """The six-direction test run after a successful lift (DRO-Grasp / MGG force test)."""

    force_fraction: float = 0.5
    """The force is this fraction of the object's weight (half its weight)."""
    force_time: float = 1.0
    """Seconds each of the six forces (+-x, +-y, +-z, world frame) is applied."""
    tolerance: float = 0.02
    """The object must stay within this distance (m) of where it sat in the hand (2 cm)."""
    check_every: float = 0.05
    """Seconds between displacement checks (a failed direction stops early)."""

    def __post_init__(self) -> None:
        check(self.force_fraction > 0, f"force_fraction must be > 0, got {self.force_fraction}")
        check(self.force_time > 0, f"force_time must be > 0 s, got {self.force_time}")
        check(self.tolerance > 0, f"tolerance must be > 0 m, got {self.tolerance}")
        check(self.check_every > 0, f"check_every must be > 0 s, got {self.check_every}")


PROTOCOL_NAMES = ("lift", "disturbance")
POLICY_NAMES = ("model", "ground-truth", "canonical", "retrieval")


@dataclass
class EvalConfig:
    """``seededgrasp eval``: success rates of a grasp policy on a dataset split (resumable)."""

    data: Path
    """Dataset folder (``seededgrasp dataset build``): its scenes and in-scene grasps."""
    out: Path
    """Output folder: records/, report.json, report.md, report.png, config.json."""
    policy: str = "ground-truth"
    """model | ground-truth | canonical | retrieval."""
    checkpoint: Path | None = None
    """Model checkpoint (file or folder) for ``--policy model``."""
    gripper: str = "all"
    """A gripper name, or ``all`` (every gripper of the dataset)."""
    seeder: str = "oracle"
    """oracle | label | vlm:... (see docs/seeders.md); ground-truth takes none (refused)."""
    trials_per_scene: int = 10
    """Trials per (scene, gripper); targets cycle over the objects with ground-truth grasps."""
    split: str = "eval"
    """Dataset split to evaluate on (retrieval needs seen objects: ``train``)."""
    protocol: str = "lift"
    """lift (the method's) | disturbance (six forces of half the weight after the lift)."""
    seed: int = 0
    """Root seed of every trial's random choices."""
    workers: int = 1
    """Processes (spawned); the results do not depend on it."""
    first_scene: int = 0
    """Skip the split's first N scenes (sorted by name). With --max-scenes it picks a window:
    windows run on several machines into one folder are shards of one eval (records do not
    depend on the window), and a run without them then only collects the report."""
    max_scenes: int | None = None
    """Evaluate only the first N scenes of the split (from --first-scene; quick looks)."""
    guidance: float | None = None
    """Model only: classifier-free guidance weight (default: the checkpoint's, 1.1)."""
    no_guidance: bool = False
    """Model only: sample without classifier-free guidance (weight 1.0)."""
    flow_step: float | None = None
    """Model only: Euler step of the sampler (default: the checkpoint's, 0.2 = the method's 5
    steps; 0.05 = 20 steps)."""
    x0_noise: float | None = None
    """Model only: std of the start's Gaussian spread around the canonical grasp, in
    normalised units (default: the checkpoint's, 0.1; 0 = the method's fixed canonical start
    for all K, so they are one grasp). Start 0 has no spread unless --spread-first."""
    spread_first: bool = False
    """Model only: give start 0 of K the spread too (the sampler before the exact first
    start: its raw sample began at a noisy start; for ablations)."""
    samples: int = 1
    """Model only: grasps sampled per trial. 1 tests the raw sample (the method's number);
    K > 1 tests the first of K by the predict ranking (the verifier's P(lift), or cloud
    penetration, table clearance and seed distance without one); with --refine that is
    exactly what `seededgrasp predict --k K` returns first."""
    refine: bool = False
    """Model only: refine every sample against the scene cloud and the table before
    ranking (open the pre-shape, back off along the approach until free;
    seededgrasp.predict.refine). Off here so --samples 1 stays the method's raw sample;
    predict refines by default, so give --refine to measure what it returns."""
    refinement: RefineConfig = field(default_factory=RefineConfig)
    """The refinement's settings with --refine (predict's defaults; e.g.
    --refinement.open-fraction 0.5); recorded in the report."""
    targets: str = "ground-truth"
    """Which objects are trial targets: ``ground-truth`` (those with in-scene grasps for the
    gripper: every policy meets the same pairs as the ground-truth row) or ``visible``
    (every object with at least 20 cloud points: for a dataset that lacks a gripper's
    in-scene grasps; needs a seeder other than oracle, e.g. label)."""
    objects: tuple[str, ...] = ()
    """Only these object ids (e.g. 050_medium_clamp) are trial targets; the rest stay in the
    scene as clutter. Scenes without them give no trials. Empty: every target. For labels on
    the shapes a verifier gets wrong, or a look at one object."""
    verifier: str = "auto"
    """Model only, K > 1: rank by a learned verifier's P(lift): ``auto`` (the shipped one
    when it was trained for --checkpoint, as predict does), ``none`` (geometric ranking) or
    a verifier.pt (refused unless trained for --checkpoint)."""
    verifier_precision: Precision = "auto"
    """Model only, K > 1, with a verifier: how its nets compute (as predict
    --verifier-precision); ``auto`` is saved as what it chose on this machine, and it is
    float32 where no verifier ranks."""
    every_sample: bool = False
    """Model only: lift-test every one of the K samples, not only the first: the report adds
    pass@k (at least one of k samples lifts) and the rate per rank; the records feed
    selection studies and the verifier's labels (`seededgrasp verifier train`)."""
    standoff: float | None = None
    """Canonical only: palm distance from the seed (default: the model's FlowConfig, 0.06 m)."""
    json: bool = False
    """Print the report JSON instead of the markdown table."""
    lift: LiftConfig = field(default_factory=LiftConfig)
    disturbance: DisturbanceConfig = field(default_factory=DisturbanceConfig)
    checkpoint_sha256: str | None = field(default=None, init=False)
    """Set by ``evaluate`` (not a flag): SHA-256 of the model's checkpoint file, so a resume
    refuses to add records of a model retrained or replaced at the same path."""

    def __post_init__(self) -> None:
        self.data, self.out = Path(self.data), Path(self.out)
        if self.checkpoint is not None:  # recorded absolute: the records name their generator
            self.checkpoint = Path(self.checkpoint).expanduser().absolute()
        check(
            self.policy in POLICY_NAMES,
            f"--policy must be one of {', '.join(POLICY_NAMES)}, got {self.policy!r}",
        )
        check(
            self.protocol in PROTOCOL_NAMES,
            f"--protocol must be one of {', '.join(PROTOCOL_NAMES)}, got {self.protocol!r}",
        )
        check(
            self.trials_per_scene >= 1,
            f"--trials-per-scene must be >= 1, got {self.trials_per_scene}",
        )
        check(self.workers >= 1, f"--workers must be >= 1, got {self.workers}")
        self.verifier_precision = ranking_precision(self)
        check(self.split in ("train", "eval"), f"--split must be train or eval, got {self.split!r}")
        check(
            self.max_scenes is None or self.max_scenes >= 1,
            f"--max-scenes must be >= 1, got {self.max_scenes}",
        )
        check(self.first_scene >= 0, f"--first-scene must be >= 0, got {self.first_scene}")
        check(
            self.policy != "model" or self.checkpoint is not None,
            "--policy model needs --checkpoint PATH (written by `seededgrasp train`)",
        )
        check(
            not (self.no_guidance and self.guidance is not None),
            "give either --guidance W or --no-guidance, not both",
        )
        check(bool(self.seeder), "--seeder must not be empty (e.g. oracle)")
        check(
            self.policy != "ground-truth" or self.seeder == "oracle",
            f"--seeder {self.seeder} is unused by --policy ground-truth (it lift-tests the "
            "dataset's own grasps, with no seed point): drop --seeder, or test a policy that "
            "grasps at a seed (model, canonical, retrieval)",
        )
        check(self.samples >= 1, f"--samples must be >= 1, got {self.samples}")
        if self.flow_step is not None:
            from seededgrasp.model.config import whole_steps  # here: the package loads torch

            check(
                whole_steps(self.flow_step),
                f"--flow-step must divide [0, 1] into whole steps (e.g. 0.2, 0.1), "
                f"got {self.flow_step}",
            )
        check(
            self.x0_noise is None or self.x0_noise >= 0,
            f"--x0-noise must be >= 0 (0 = the fixed canonical start), got {self.x0_noise}",
        )
        check(
            self.targets in ("ground-truth", "visible"),
            f"--targets must be ground-truth or visible, got {self.targets!r}",
        )
        check(
            self.targets == "ground-truth"
            or (self.seeder != "oracle" and self.policy != "ground-truth"),
            "--targets visible has no ground-truth grasps to draw from: use a seeder other "
            "than oracle (e.g. --seeder label) and a policy other than ground-truth",
        )
        check(
            not self.every_sample or self.policy == "model",
            "--every-sample is for --policy model (the other policies give one grasp)",
        )
        check(
            self.verifier in ("auto", "none") or self.policy == "model",
            f"--verifier {self.verifier} ranks a model's samples: use it with --policy model "
            f"(the {self.policy} policy gives one grasp)",
        )
        check(self.seed >= 0, f"--seed must be >= 0, got {self.seed}")
        check(
            self.standoff is None or self.standoff >= 0,
            f"--standoff must be >= 0 m, got {self.standoff}",
        )

    @property
    def guidance_weight(self) -> float | None:
        return 1.0 if self.no_guidance else self.guidance


@dataclass
class LanguageConfig:
    """``seededgrasp eval-language``: recognition and grasp success per prompt kind."""

    prompts: Path
    """JSON file: {"prompts": [{"target": id, "kind": "easy"|"difficult", "text": ...}]}."""
    out: Path
    """Output folder: scenes/, records/, language.json, language.md, config.json."""
    objects_dir: Path | None = None
    """Object folder (catalog.json + one folder per id); default: ``--objects``."""
    objects: str = "ycb"
    """Object set name when no --objects-dir is given (ycb, ycb-train, ycb-eval, procedural)."""
    scenes_per_prompt: int = 1
    """Cluttered scenes built per prompt (seeded), each holding the target."""
    distractors: tuple[int, int] = (3, 7)
    """Other objects per scene, drawn uniformly in this range (capped by the set size)."""
    seeder: str = "label"
    """label | vlm:... | oracle (a random point on the target: the grasp upper bound)."""
    gripper: str = "franka_panda"
    policy: str = "canonical"
    """Grasp policy at the seed: model (with --checkpoint) or canonical."""
    checkpoint: Path | None = None
    guidance: float | None = None
    samples: int = 1
    """Model only: grasps sampled per seed; the first of the predict ranking is tested
    (as `seededgrasp eval --samples`)."""
    refine: bool = False
    """Model only: refine every sample against the cloud and table before ranking."""
    refinement: RefineConfig = field(default_factory=RefineConfig)
    """The refinement's settings with --refine (as `seededgrasp eval --refinement.*`)."""
    verifier: str = "auto"
    """Model only: auto | none | a verifier.pt (as `seededgrasp eval --verifier`)."""
    verifier_precision: Precision = "auto"
    """Model only: how the verifier's nets compute (as `seededgrasp eval
    --verifier-precision`)."""
    seed: int = 0
    workers: int = 1
    json: bool = False
    lift: LiftConfig = field(default_factory=LiftConfig)
    checkpoint_sha256: str | None = field(default=None, init=False)
    """Set by ``evaluate_language`` (not a flag): SHA-256 of the model's checkpoint file."""
    objects_sha256: str | None = field(default=None, init=False)
    """Set by ``evaluate_language`` (not a flag): SHA-256 of ``objects_dir/catalog.json``."""

    def __post_init__(self) -> None:
        check(self.samples >= 1, f"--samples must be >= 1, got {self.samples}")
        self.verifier_precision = ranking_precision(self)
        if self.checkpoint is not None:  # recorded absolute, as eval's
            self.checkpoint = Path(self.checkpoint).expanduser().absolute()
        self.prompts, self.out = Path(self.prompts), Path(self.out)
        check(
            self.scenes_per_prompt >= 1,
            f"--scenes-per-prompt must be >= 1, got {self.scenes_per_prompt}",
        )
        lo, hi = self.distractors
        check(
            0 <= lo <= hi <= 9,
            f"--distractors must satisfy 0 <= low <= high <= 9, got {self.distractors}",
        )
        check(
            self.policy in ("model", "canonical"),
            f"--policy must be model or canonical for the language test, got {self.policy!r}",
        )
        check(
            self.policy != "model" or self.checkpoint is not None,
            "--policy model needs --checkpoint PATH",
        )
        check(
            self.verifier in ("auto", "none") or self.policy == "model",
            f"--verifier {self.verifier} ranks a model's samples: use it with --policy model "
            f"(the {self.policy} policy gives one grasp)",
        )
        check(self.workers >= 1, f"--workers must be >= 1, got {self.workers}")
        check(self.seed >= 0, f"--seed must be >= 0, got {self.seed}")
        if self.objects_dir is not None:  # recorded resolved: a resume names the folder
            folder = Path(self.objects_dir).expanduser()
            check(folder.is_dir(), f"--objects-dir {self.objects_dir} is not a folder")
            self.objects_dir = folder.resolve()
