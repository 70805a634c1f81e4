"""Seed points from language: ``get(spec, **options).seed(scene, instruction) -> Seed``.

Specs: ``pixel:Y,X`` (BEV pixel in 0..1000), ``point:X,Y,Z`` (world metres, snapped to the
cloud), ``label`` (instruction matched to the scene's objects by a text-embedding model),
``oracle`` (a dataset grasp's ground-truth seed), ``vlm:<provider>[/<model>]`` with provider
gemini, openai, qwen, vllm or ollama. See docs/seeders.md.
"""

from __future__ import annotations

from seededgrasp.errors import SeededGraspError
from seededgrasp.registry import OptionError, Registry, check_options
from seededgrasp.seeders.base import OFF_OBJECT, Seed, Seeder

__all__ = ["OFF_OBJECT", "Seed", "Seeder", "SPECS", "VLMAnswerError", "get", "names"]

SPECS = (
    "pixel:Y,X",
    "point:X,Y,Z",
    "label",
    "oracle",
    "vlm:gemini",
    "vlm:openai",
    "vlm:qwen",
    "vlm:vllm",
    "vlm:ollama",
)


def _pixel(arg, **o):
    from seededgrasp.seeders.simple import PixelSeeder

    check_options(PixelSeeder.from_spec, o, 1)
    return PixelSeeder.from_spec(arg, **o)


def _point(arg, **o):
    from seededgrasp.seeders.simple import PointSeeder

    check_options(PointSeeder.from_spec, o, 1)
    return PointSeeder.from_spec(arg, **o)


def _label(arg, **o):
    from seededgrasp.seeders.label import LabelSeeder

    if arg:
        raise SeededGraspError(f"the label seeder takes no argument, got 'label:{arg}'")
    check_options(LabelSeeder, o)
    return LabelSeeder(**o)


def _oracle(arg, **o):
    from seededgrasp.seeders.simple import OracleSeeder

    check_options(OracleSeeder, o)
    return OracleSeeder.from_spec(arg, **o)


def _vlm(arg, **o):
    from seededgrasp.seeders.vlm import VLMSeeder

    if not arg:
        raise SeededGraspError("name the VLM provider: " + ", ".join(SPECS[4:]))
    provider, _, model = arg.partition("/")
    if model:
        o.setdefault("model", model)
    check_options(VLMSeeder, o, 1)
    return VLMSeeder(provider, **o)


KINDS: Registry = Registry("seeder")
for _name, _make in (
    ("pixel", _pixel),
    ("point", _point),
    ("label", _label),
    ("oracle", _oracle),
    ("vlm", _vlm),
):
    KINDS.register(_name, _make)


def names() -> list[str]:
    """The seeder specs ``get`` accepts."""
    return list(SPECS)


def get(spec: str, **options) -> Seeder:
    """The seeder for ``spec`` (see the module docstring); ``options`` go to its constructor."""
    kind, _, arg = str(spec).strip().partition(":")
    if kind not in KINDS:
        raise SeededGraspError(f"unknown seeder {spec!r}; valid: {', '.join(SPECS)}")
    try:
        return KINDS.get(kind, arg or None, **options)
    except OptionError as exc:  # an option the seeder does not take
        raise SeededGraspError(f"seeder {spec!r}: {exc}") from None


def __getattr__(name: str):
    if name == "VLMAnswerError":
        from seededgrasp.seeders.vlm import VLMAnswerError

        return VLMAnswerError
    raise AttributeError(name)
