"""The ``seededgrasp`` command line.

Each command lives in its own module and is imported only when used (so ``seededgrasp
grippers list`` never imports torch). An entry names a module that exposes either
``COMMANDS`` (a dict of sub-command name -> function, for groups such as ``assets
download``) or ``main`` (a single command), or ``module:function`` for a single command. Functions take typed config dataclasses; tyro builds the flags from them.
User mistakes (:class:`SeededGraspError`) print one line and exit with code 2.
"""

from __future__ import annotations

import dataclasses
import importlib
import inspect
import logging
import signal
import sys
import threading
import typing
from collections.abc import Callable, Sequence
from typing import Annotated, Any

from seededgrasp.errors import SeededGraspError

# command -> (module, one-line help)
COMMANDS: dict[str, tuple[str, str]] = {
    "assets": ("seededgrasp.assets.cli", "find, download and verify the gripper and object assets"),
    "grippers": ("seededgrasp.grippers.cli", "list grippers, show joints and a picture"),
    "objects": ("seededgrasp.objects.cli", "list object sets"),
    "scenes": (
        "seededgrasp.scenes.cli",
        "make cluttered table scenes (drop, 4 RGB-D views + BEV, 2048-point cloud) and show one",
    ),
    "grasps": ("seededgrasp.grasps.cli", "mid-air grasps: synthesize, import/export MGG files"),
    "dataset": (
        "seededgrasp.dataset.cli",
        "build a grasp dataset, print its stats (Table 1), verify it",
    ),
    "seed": (
        "seededgrasp.seeders.cli",
        "seed points from an instruction: list the seeders, run one on a scene (pixel, point, label, oracle, VLMs)",
    ),
    "predict": (
        "seededgrasp.predict.cli",
        "ranked grasps for an instruction on a scene or your own point cloud",
    ),
    "serve": (
        "seededgrasp.serve.cli",
        "a grasp service on loopback (HTTP: /health, /metadata, /predict; Python client)",
    ),
    "train": (
        "seededgrasp.train.cli",
        "train the flow-matching grasp generator (DDP under torchrun)",
    ),
    "export-model": (
        "seededgrasp.pretrained.export:main",
        "a training checkpoint -> a small file to ship (no optimizer state), with its SHA-256 pin",
    ),
    "eval": (
        "seededgrasp.evaluation.cli:main_eval",
        "grasp success in simulation (lift/disturbance test) per gripper with 95% CIs; reference rows: ground-truth, canonical, retrieval, model",
    ),
    "eval-language": (
        "seededgrasp.evaluation.cli:main_language",
        "language test: seed recognition and grasp success per prompt kind (easy/difficult)",
    ),
    "eval-retest": (
        "seededgrasp.evaluation.cli:main_retest",
        "how repeatable the lift test is: an every-sample eval's samples tested again, as is and moved",
    ),
    "eval-offsets": (
        "seededgrasp.evaluation.cli:main_offsets",
        "is the generator's pose biased? an eval's grasps tested again, moved along and turned about their approach",
    ),
    "verifier": (
        "seededgrasp.verifier_cli",
        "the learned grasp verifier: train it on the generator's own lift-tested samples, evaluate, pin, combine",
    ),
    "demo": ("seededgrasp.demo", "run the main job on built-in defaults"),
}


def _unprefixed(fn: Callable[..., Any]) -> Callable[..., Any]:
    """Let ``fn(cfg: SomeConfig)`` take ``--field`` flags rather than ``--cfg.field``."""
    import tyro

    params = list(inspect.signature(fn).parameters.values())
    hints = typing.get_type_hints(fn)
    if len(params) != 1 or not dataclasses.is_dataclass(hints.get(params[0].name)):
        return fn
    config_type = hints[params[0].name]

    def call(cfg):  # noqa: ANN001 - annotated below for tyro
        return fn(cfg)

    call.__annotations__ = {"cfg": Annotated[config_type, tyro.conf.arg(name="")]}
    call.__doc__ = fn.__doc__ or config_type.__doc__
    call.__name__ = fn.__name__
    return call


def _usage() -> str:
    width = max(len(k) for k in COMMANDS)
    lines = ["usage: seededgrasp COMMAND [ARGS...]  |  seededgrasp --version", "", "commands:"]
    lines += [f"  {name:<{width}}  {help_}" for name, (_, help_) in COMMANDS.items()]
    lines += ["", "Run `seededgrasp COMMAND --help` for the flags of a command."]
    return "\n".join(lines)


def version_line() -> str:
    """This release and those of the packages whose release changes a result
    (:data:`seededgrasp.io.VERSIONED`), from the installed metadata (nothing imported),
    with Python's: the line a bug report starts with."""
    import platform
    from importlib.metadata import PackageNotFoundError, version

    from seededgrasp import __version__
    from seededgrasp.io import VERSIONED

    def installed(name: str) -> str:
        try:
            return version(name)
        except PackageNotFoundError:
            return "not installed"

    deps = ", ".join(f"{n} {installed(n)}" for n in VERSIONED if n != "seededgrasp")
    return f"seededgrasp {__version__} ({deps}, python {platform.python_version()})"


def run(argv: Sequence[str]) -> int:
    import tyro

    if not argv or argv[0] in ("-h", "--help"):
        print(_usage())
        return 0 if argv else 2
    if argv[0] in ("-V", "--version"):
        print(version_line())
        return 0
    name, rest = argv[0], list(argv[1:])
    if name not in COMMANDS:
        raise SeededGraspError(f"unknown command {name!r}; valid commands: {', '.join(COMMANDS)}")
    target = COMMANDS[name][0]
    module_name, _, attr = target.partition(":")
    module = importlib.import_module(module_name)
    prog = f"seededgrasp {name}"
    if attr:
        tyro.cli(_unprefixed(getattr(module, attr)), args=rest, prog=prog)
    elif hasattr(module, "COMMANDS"):
        commands = {k: _unprefixed(v) for k, v in module.COMMANDS.items()}
        tyro.extras.subcommand_cli_from_dict(commands, args=rest, prog=prog)
    else:
        tyro.cli(_unprefixed(module.main), args=rest, prog=prog)
    return 0


def _sigterm_as_interrupt(signum, frame) -> None:  # noqa: ARG001
    raise KeyboardInterrupt


def main(argv: Sequence[str] | None = None) -> None:
    argv = sys.argv[1:] if argv is None else argv
    if threading.current_thread() is threading.main_thread():
        # `kill PID` or a scheduler's preemption stops a command like Ctrl-C: pools end
        # their workers, training checkpoints, nothing half-written stays
        signal.signal(signal.SIGTERM, _sigterm_as_interrupt)
    try:
        code = run(argv)
    except SeededGraspError as exc:
        print(f"error: {exc}", file=sys.stderr)
        code = 2
    except KeyboardInterrupt:
        # an interrupted zarr read can leave an asyncio future whose (expected) error
        # nobody retrieves; asyncio would print its traceback at exit: the stop is clean
        logging.getLogger("asyncio").setLevel(logging.CRITICAL)
        # ... and an object the stop cut off mid-construction (a ZipFile inside an .npz
        # read) can fail in its __del__; Python would print that as a traceback at exit
        sys.unraisablehook = lambda _: None
        print("interrupted", file=sys.stderr)
        code = 130
    except BrokenPipeError:  # e.g. `seededgrasp ... | head`
        code = 0
    except OSError as exc:  # an output or input path the system refuses: name it
        print(f"error: {os_error_line(exc)}", file=sys.stderr)
        code = 2
    sys.exit(code)


def os_error_line(exc: OSError) -> str:
    """One line for an operating-system error: the path, the reason and what to check."""
    path = exc.filename if exc.filename is not None else "a file"
    reason = exc.strerror or type(exc).__name__
    hint = {
        IsADirectoryError: "give a file path, not a folder",
        NotADirectoryError: "a part of the path is a file, not a folder",
        FileExistsError: "a part of the path is a file, not a folder",
        PermissionError: "pick a path you may write to (or read)",
        FileNotFoundError: "check the path",
    }.get(type(exc), "check the path and free disk space")
    return f"{path}: {reason}; {hint}"


if __name__ == "__main__":
    main()
