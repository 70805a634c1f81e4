"""VLM providers behind one interface: ``ProviderClient.complete(request) -> answer text``.

Two SDKs cover every provider: Gemini through ``google-genai``, and any OpenAI-compatible
chat endpoint (OpenAI, Qwen on DashScope, a local vLLM or Ollama server) through ``openai``
with a base URL. Both are the optional ``vlm`` extra and are imported only when used. Keys
and URLs come from options or the environment (never from code) and are scrubbed from every
message this module writes. One retry policy for all: the SDKs' own retries are off, and
429 / 5xx / timeouts / dropped connections are retried ``retries`` times with exponential
backoff; 401 / 403 (and Gemini's "API key not valid") fail at once.
"""

from __future__ import annotations

import logging
import math
import os
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass

from seededgrasp.errors import SeededGraspError
from seededgrasp.seeders.prompt import Request

log = logging.getLogger("seededgrasp.seeders")
INSTALL = "pip install 'seededgrasp[vlm]'"


@dataclass(frozen=True)
class ProviderInfo:
    """A provider's defaults: SDK, model, where its key / URL come from, coordinate
    convention (see :class:`~seededgrasp.seeders.prompt.Convention`) and structured-output
    mode (``schema``: the answer's JSON schema; ``json_object``; ``none``)."""

    name: str
    sdk: str  # "gemini" | "openai"
    model: str
    key_envs: tuple[str, ...]
    url_env: str | None
    default_url: str | None = None
    default_key: str | None = None  # local servers accept any key
    coords: str = "norm1000"
    structured: str = "schema"


PROVIDERS: dict[str, ProviderInfo] = {
    "gemini": ProviderInfo(
        "gemini",
        "gemini",
        "gemini-2.5-flash",
        ("GEMINI_API_KEY", "GOOGLE_API_KEY"),
        "GEMINI_BASE_URL",
    ),
    "openai": ProviderInfo("openai", "openai", "gpt-4o", ("OPENAI_API_KEY",), "OPENAI_BASE_URL"),
    "qwen": ProviderInfo(
        "qwen",
        "openai",
        "qwen2.5-vl-72b-instruct",
        ("DASHSCOPE_API_KEY",),
        "DASHSCOPE_BASE_URL",
        "https://dashscope-intl.aliyuncs.com/compatible-mode/v1",
        coords="qwen",
        structured="none",
    ),
    "vllm": ProviderInfo(
        "vllm",
        "openai",
        "Qwen/Qwen2.5-VL-7B-Instruct",
        ("VLLM_API_KEY",),
        "VLLM_BASE_URL",
        "http://localhost:8000/v1",
        "EMPTY",
        coords="qwen",
    ),
    "ollama": ProviderInfo(
        "ollama",
        "openai",
        "qwen2.5vl:7b",
        ("OLLAMA_API_KEY",),
        "OLLAMA_BASE_URL",
        "http://localhost:11434/v1",
        "ollama",
        coords="qwen",
    ),
}


def provider_info(name: str) -> ProviderInfo:
    if name not in PROVIDERS:
        raise SeededGraspError(
            f"unknown VLM provider {name!r}; valid: " + ", ".join(f"vlm:{n}" for n in PROVIDERS)
        )
    return PROVIDERS[name]


class _Deadline(Exception):
    """The whole request's ``timeout_s`` ran out."""


@dataclass
class Settings:
    """Per-call settings: ``timeout_s`` of wall-clock time for the whole request (every
    attempt and backoff included), ``retries`` after the first attempt, backoff
    ``backoff_s * 2**k`` capped at ``max_backoff_s``."""

    timeout_s: float = 60.0
    retries: int = 3
    backoff_s: float = 1.0
    max_backoff_s: float = 16.0
    temperature: float | None = None

    def __post_init__(self) -> None:
        if not (self.timeout_s > 0 and math.isfinite(self.timeout_s)):
            raise SeededGraspError(f"--timeout-s must be a number > 0 s, got {self.timeout_s}")
        if not 0 <= self.retries <= 10:
            raise SeededGraspError(f"retries must be in 0..10, got {self.retries}")
        if self.backoff_s < 0 or self.max_backoff_s < 0:
            raise SeededGraspError("backoff_s and max_backoff_s must be >= 0")


class ProviderClient:
    """Sends a :class:`Request`, returns the answer text; subclasses speak one SDK."""

    def __init__(
        self,
        info: ProviderInfo,
        model: str,
        api_key: str,
        base_url: str | None,
        settings: Settings,
        structured: str,
        sleep: Callable[[float], None] = time.sleep,
    ) -> None:
        if structured not in ("schema", "json_object", "none"):
            raise SeededGraspError(
                f"structured must be schema, json_object or none, got {structured!r}"
            )
        self.info, self.model, self.base_url = info, model, base_url
        self._key = api_key
        self.settings, self.structured, self._sleep = settings, structured, sleep
        self._client = None

    def scrub(self, text: str) -> str:
        """``text`` with the API key replaced by ``***``."""
        if self._key and len(self._key) >= 4:
            text = text.replace(self._key, "***")
        return text

    def complete(self, request: Request) -> str:
        """The answer text, within ``timeout_s`` of wall-clock time for the whole call:
        every attempt, the backoff between them and a server that trickles its answer
        byte by byte (which an SDK's read timeout never ends) all count against it."""
        s = self.settings
        tries = s.retries + 1
        where = f"vlm:{self.info.name}"
        deadline = time.monotonic() + s.timeout_s
        last = "no attempt finished"
        for attempt in range(1, tries + 1):
            log.info(
                "vlm:%s/%s: asking about %d scene(s), attempt %d/%d",
                self.info.name,
                self.model,
                len(request.images),
                attempt,
                tries,
            )
            try:
                text = self._call_by(request, deadline)
                return self.scrub(text or "")
            except SeededGraspError:
                raise
            except _Deadline:
                raise self._timed_out(attempt, tries, last) from None
            except Exception as exc:  # noqa: BLE001 - SDK errors, classified (and named) below
                kind, status, msg = self._classify(exc)
                msg = self.scrub(" ".join(str(msg).split())[:300])
                if kind == "auth":
                    raise SeededGraspError(
                        f"{where}: the API key was refused (HTTP {status}); set a valid key in "
                        f"{' or '.join(self.info.key_envs)} (in Python: api_key=)"
                    ) from None
                if kind == "fatal":
                    if status is None:  # no HTTP answer to quote: the client failed on it
                        raise SeededGraspError(
                            f"{where}: the request failed ({msg}); check that the base URL "
                            f"({self.base_url or 'the provider default'}) is the provider's API"
                        ) from None
                    raise SeededGraspError(
                        f"{where}: the server refused the request (HTTP {status}): {msg}"
                    ) from None
                last = f"HTTP {status}" if status else kind
                log.warning("%s: attempt %d/%d failed (%s)", where, attempt, tries, last)
                if attempt == tries:
                    if kind == "timeout":
                        raise self._timed_out(attempt, tries, last) from None
                    what = f"HTTP {status}: {msg}" if status else f"{kind}: {msg}"
                    raise SeededGraspError(
                        f"{where}: the request failed {tries} time(s) ({what}); try again later "
                        f"or check the base URL ({self.base_url or 'the provider default'})"
                    ) from None
                pause = min(s.max_backoff_s, s.backoff_s * 2 ** (attempt - 1))
                if time.monotonic() + pause >= deadline:
                    raise self._timed_out(attempt, tries, last) from None
                self._sleep(pause)
        raise AssertionError("unreachable")

    def _timed_out(self, attempt: int, tries: int, last: str) -> SeededGraspError:
        return SeededGraspError(
            f"vlm:{self.info.name}: no answer within timeout_s={self.settings.timeout_s:g} s "
            f"(the whole request, retries included; {attempt} of {tries} attempt(s) made, "
            f"last: {last}); raise --timeout-s or check the server "
            f"({self.base_url or 'the provider default'})"
        )

    def _call_by(self, request: Request, deadline: float) -> str | None:
        """``_call`` in a daemon thread, waited on until ``deadline`` (monotonic) at most.

        At the deadline the client is closed (dropping its connection) and forgotten; the
        thread, if still blocked, dies with the process and its result is ignored."""
        remaining = deadline - time.monotonic()
        if remaining <= 0:
            raise _Deadline
        box: dict[str, object] = {}

        def work() -> None:
            try:
                box["text"] = self._call(request)
            except BaseException as exc:  # noqa: BLE001 - handed to the caller's thread
                box["error"] = exc

        worker = threading.Thread(target=work, name=f"vlm-{self.info.name}", daemon=True)
        worker.start()
        worker.join(remaining)
        if worker.is_alive():
            self._abandon_client()
            raise _Deadline
        if "error" in box:
            raise box["error"]  # type: ignore[misc]
        return box.get("text")  # type: ignore[return-value]

    def _abandon_client(self) -> None:
        client, self._client = self._client, None
        close = getattr(client, "close", None)
        if close is None:
            return
        try:
            close()
        except Exception as exc:  # noqa: BLE001 - best effort: the client is dropped anyway
            log.debug("vlm:%s: closing the timed-out client failed: %r", self.info.name, exc)

    def _call(self, request: Request) -> str | None:
        raise NotImplementedError

    def _classify(self, exc: Exception) -> tuple[str, int | None, str]:
        """-> (``auth`` | ``retry`` | ``timeout`` | ``fatal``, HTTP status, message)."""
        raise NotImplementedError


def _by_status(status: int) -> str:
    if status in (401, 403):
        return "auth"
    if status in (408, 409, 429) or status >= 500:
        return "retry"
    return "fatal"


def _transport_kind(exc: Exception) -> str | None:
    names = {c.__name__ for c in type(exc).__mro__}
    if any("Timeout" in n for n in names) or isinstance(exc, TimeoutError):
        return "timeout"
    if any(
        n in ("ConnectError", "NetworkError", "RemoteProtocolError", "ReadError", "ConnectionError")
        for n in names
    ):
        return "retry"
    return None


class GeminiClient(ProviderClient):
    """Gemini ``generateContent`` through google-genai (y, x in 0..1000)."""

    def _client_(self):
        if self._client is None:
            try:
                from google import genai
                from google.genai import types
            except ImportError as exc:
                raise SeededGraspError(f"vlm:gemini needs the google-genai SDK: {INSTALL}") from exc
            opts: dict = {"timeout": int(self.settings.timeout_s * 1000), "api_version": "v1beta"}
            if self.base_url:
                opts["base_url"] = self.base_url
            if "retry_options" in types.HttpOptions.model_fields:
                opts["retry_options"] = types.HttpRetryOptions(attempts=1)
            self._client = genai.Client(
                api_key=self._key, vertexai=False, http_options=types.HttpOptions(**opts)
            )
        return self._client

    def _call(self, request: Request) -> str | None:
        from google.genai import types

        client = self._client_()
        contents = []
        for role, parts in request.turns:
            ps = [
                types.Part.from_text(text=p)
                if isinstance(p, str)
                else types.Part.from_bytes(data=p.data, mime_type=p.mime)
                for p in parts
            ]
            contents.append(types.Content(role="user" if role == "user" else "model", parts=ps))
        cfg: dict = {"system_instruction": request.system, "temperature": self.settings.temperature}
        if self.structured != "none":
            cfg["response_mime_type"] = "application/json"
        if self.structured == "schema":
            cfg["response_schema"] = gemini_schema(request.schema)
        resp = client.models.generate_content(
            model=self.model, contents=contents, config=types.GenerateContentConfig(**cfg)
        )
        return resp.text

    def _classify(self, exc: Exception) -> tuple[str, int | None, str]:
        from google.genai import errors

        if isinstance(exc, errors.APIError):
            status = int(exc.code or 0)
            text = str(exc)
            if status == 400 and ("API_KEY_INVALID" in text or "API key not valid" in text):
                return "auth", status, text
            return _by_status(status), status, text
        return _transport_kind(exc) or "fatal", None, f"{type(exc).__name__}: {exc}"


def gemini_schema(schema: dict):
    """A JSON schema (the subset :func:`answer_schema` uses) -> google-genai ``Schema``."""
    from google.genai import types

    kw: dict = {"type": schema["type"].upper()}
    if "properties" in schema:
        kw["properties"] = {k: gemini_schema(v) for k, v in schema["properties"].items()}
        kw["property_ordering"] = list(schema["properties"])
    if "required" in schema:
        kw["required"] = list(schema["required"])
    if "items" in schema:
        kw["items"] = gemini_schema(schema["items"])
    if "minItems" in schema:
        kw["min_items"] = schema["minItems"]
    if "maxItems" in schema:
        kw["max_items"] = schema["maxItems"]
    return types.Schema(**kw)


class OpenAIClient(ProviderClient):
    """Any OpenAI-compatible ``/chat/completions`` endpoint through the openai SDK."""

    def _client_(self):
        if self._client is None:
            try:
                import openai
            except ImportError as exc:
                raise SeededGraspError(
                    f"vlm:{self.info.name} needs the openai SDK: {INSTALL}"
                ) from exc
            self._client = openai.OpenAI(
                api_key=self._key,
                base_url=self.base_url,
                timeout=self.settings.timeout_s,
                max_retries=0,
            )
        return self._client

    def _call(self, request: Request) -> str | None:
        client = self._client_()
        messages: list[dict] = [{"role": "system", "content": request.system}]
        for role, parts in request.turns:
            if role == "assistant":
                messages.append({"role": "assistant", "content": "".join(parts)})
                continue
            content = [
                {"type": "text", "text": p}
                if isinstance(p, str)
                else {"type": "image_url", "image_url": {"url": p.data_url()}}
                for p in parts
            ]
            messages.append({"role": "user", "content": content})
        kw: dict = {}
        if self.structured == "schema":
            kw["response_format"] = {
                "type": "json_schema",
                "json_schema": {"name": "seed_points", "schema": request.schema},
            }
        elif self.structured == "json_object":
            kw["response_format"] = {"type": "json_object"}
        if self.settings.temperature is not None:
            kw["temperature"] = self.settings.temperature
        resp = client.chat.completions.create(model=self.model, messages=messages, **kw)
        if not resp.choices:
            return None
        return resp.choices[0].message.content

    def _classify(self, exc: Exception) -> tuple[str, int | None, str]:
        import openai

        if isinstance(exc, openai.APIStatusError):
            return _by_status(int(exc.status_code)), int(exc.status_code), str(exc)
        if isinstance(exc, openai.APITimeoutError):
            return "timeout", None, "timed out"
        if isinstance(exc, openai.APIConnectionError):
            return "retry", None, "connection failed"
        return _transport_kind(exc) or "fatal", None, f"{type(exc).__name__}: {exc}"


def make_client(
    provider: str,
    model: str | None = None,
    api_key: str | None = None,
    base_url: str | None = None,
    structured: str | None = None,
    settings: Settings | None = None,
    sleep: Callable[[float], None] = time.sleep,
) -> ProviderClient:
    """A client for ``provider``; the key from ``api_key`` or the provider's env variables
    (SeededGraspError naming them when there is none)."""
    info = provider_info(provider)
    key = api_key or next((os.environ[e] for e in info.key_envs if os.environ.get(e)), None)
    key = key or info.default_key
    if not key:
        raise SeededGraspError(
            f"vlm:{provider} needs an API key: set {' or '.join(info.key_envs)} (in Python: api_key=)"
        )
    url = base_url or (os.environ.get(info.url_env) if info.url_env else None) or info.default_url
    cls = GeminiClient if info.sdk == "gemini" else OpenAIClient
    return cls(
        info,
        model or info.model,
        key,
        url,
        settings or Settings(),
        structured or info.structured,
        sleep,
    )
