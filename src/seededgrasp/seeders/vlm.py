"""``vlm:<provider>[/<model>]``: ask a vision-language model for the seed pixel.

The request is the method's prompt (:mod:`seededgrasp.seeders.prompt`), one or several
scenes in one user message. The answer is read and checked (:mod:`seededgrasp.seeders.answer`);
when a scene's entry is unusable the model is asked once more with the problems stated,
and if it still fails a :class:`VLMAnswerError` says why and keeps the raw answers.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence

import numpy as np

from seededgrasp.errors import SeededGraspError
from seededgrasp.seeders.answer import AnswerProblem, Entry, extract_json, project_entry, read_entry
from seededgrasp.seeders.base import Seed, Seeder, _check_batch, make_seed
from seededgrasp.seeders.prompt import Convention, Request, build_request, reask_text
from seededgrasp.seeders.providers import Settings, make_client, provider_info


class VLMAnswerError(SeededGraspError):
    """The VLM's answer was unusable after the re-ask; ``raw`` holds every answer text."""

    def __init__(self, message: str, raw: list[str]) -> None:
        super().__init__(message)
        self.raw = raw


class VLMSeeder(Seeder):
    """A VLM provider (``gemini``, ``openai``, ``qwen``, ``vllm``, ``ollama``) behind the
    method's prompt. Options: ``model``, ``api_key``, ``base_url``, ``timeout_s``,
    ``retries``, ``backoff_s``, ``max_backoff_s``, ``temperature``, ``structured``
    (schema / json_object / none), ``coords`` (norm1000 / qwen), ``image_format``
    (png / jpeg), ``max_snap_m`` (how far a pixel may land from the object's cloud), ``reask``."""

    def __init__(
        self,
        provider: str = "gemini",
        model: str | None = None,
        api_key: str | None = None,
        base_url: str | None = None,
        timeout_s: float = 60.0,
        retries: int = 3,
        backoff_s: float = 1.0,
        max_backoff_s: float = 16.0,
        temperature: float | None = None,
        structured: str | None = None,
        coords: str | None = None,
        image_format: str | None = None,
        max_snap_m: float = 0.02,
        reask: bool = True,
        sleep: Callable[[float], None] | None = None,
    ) -> None:
        info = provider_info(provider)
        settings = Settings(timeout_s, retries, backoff_s, max_backoff_s, temperature)
        extra = {"sleep": sleep} if sleep is not None else {}
        self.client = make_client(provider, model, api_key, base_url, structured, settings, **extra)
        self.convention = Convention(coords or info.coords)
        self.image_format, self.max_snap_m, self.reask = image_format, float(max_snap_m), reask
        self.name = f"vlm:{provider}/{self.client.model}"

    def seed(
        self,
        scene,
        instruction: str,
        gripper: str | None = None,
        rng: np.random.Generator | None = None,
    ) -> Seed:
        return self.seed_many([scene], [instruction], gripper, rng)[0]

    def seed_many(
        self,
        scenes: Sequence,
        instructions: Sequence[str],
        gripper: str | None = None,
        rng: np.random.Generator | None = None,
    ) -> list[Seed]:
        """All scenes in ONE request (numbered 1..n); at most one re-ask for the bad ones."""
        _check_batch(scenes, instructions)
        request = build_request(
            [s.bev_rgb for s in scenes], list(instructions), self.convention, self.image_format
        )
        raws = [self.client.complete(request)]
        todo = list(range(1, len(scenes) + 1))
        seeds: dict[int, Seed] = {}
        problems = self._read(raws[-1], scenes, request, todo, seeds)
        if problems and self.reask:
            request.turns.append(("assistant", [raws[-1]]))
            request.turns.append(("user", [reask_text(list(problems.values()))]))
            raws.append(self.client.complete(request))
            problems = self._read(raws[-1], scenes, request, sorted(problems), seeds)
        if problems:
            tail = " after one re-ask" if self.reask else ""
            raise VLMAnswerError(
                f"{self.name} gave no usable seed{tail}: " + "; ".join(problems.values()), raws
            )
        return [seeds[i] for i in range(1, len(scenes) + 1)]

    def _read(
        self,
        raw: str,
        scenes: Sequence,
        request: Request,
        numbers: list[int],
        seeds: dict[int, Seed],
    ) -> dict[int, str]:
        """Fill ``seeds`` for the usable entries among ``numbers``; return the problems."""
        try:
            answer = extract_json(raw)
        except AnswerProblem as exc:
            return dict.fromkeys(numbers, str(exc))
        problems: dict[int, str] = {}
        for n in numbers:
            try:
                entry = read_entry(answer, n, len(scenes), self.convention, request.images[n - 1])
                hit = project_entry(scenes[n - 1], entry, n, self.max_snap_m)
            except AnswerProblem as exc:
                problems[n] = str(exc)
                continue
            seeds[n] = make_seed(
                scenes[n - 1],
                hit.index,
                self.name,
                pixel=(entry.y, entry.x),
                raw=raw,
                explanation=_explain(entry),
                distance=hit.distance,
            )
        return problems


def _explain(entry: Entry) -> str:
    return f"{entry.object}: {entry.explanation}" if entry.object else entry.explanation
