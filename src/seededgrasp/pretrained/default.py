"""Resolve the default checkpoint, with the assets' fallback rules.

1. ``$SEEDEDGRASP_MODEL`` (a checkpoint file or run folder): used as is, an error if missing.
2. The file packaged beside ``default.json`` (``cpu-small.pt``, at most 25 MB).
3. The user cache (``~/.cache/seededgrasp/models/<file>``) when its SHA-256 matches the pin.
4. A pinned download (``url`` of the pin, or ``$SEEDEDGRASP_MODEL_URL/<file>`` for a mirror)
   into the cache, checked against the pin's SHA-256 by pooch (nothing kept on a mismatch).

No candidate -> :class:`NoDefaultModel` saying how to get or train one.
"""

from __future__ import annotations

import json
import os
from dataclasses import dataclass
from pathlib import Path

from seededgrasp.errors import SeededGraspError
from seededgrasp.io import sha256_file

ENV_VAR = "SEEDEDGRASP_MODEL"
URL_ENV = "SEEDEDGRASP_MODEL_URL"
HERE = Path(__file__).resolve().parent
PIN_FILE = HERE / "default.json"
MAX_PACKAGED_BYTES = 25 * 1024 * 1024
TIMEOUT_S = 60.0
HOW_TO = (
    "train one (`seededgrasp train --data data/default --config cpu-small --out "
    "runs/default`) and pass --checkpoint runs/default, or set SEEDEDGRASP_MODEL to a "
    "checkpoint"
)


class NoDefaultModel(SeededGraspError):
    """No default checkpoint is available (none packaged, cached or pinned for download)."""


@dataclass(frozen=True)
class Pin:
    """What the default model is: file name, size and SHA-256, and where to download it."""

    name: str
    file: str
    size: int | None = None
    sha256: str | None = None
    url: str | None = None

    def download_url(self) -> str | None:
        mirror = os.environ.get(URL_ENV)
        if mirror:
            return f"{mirror.rstrip('/')}/{self.file}"
        return self.url


def load_pin(path: str | os.PathLike[str] | None = None) -> Pin:
    """The pin in ``default.json`` (or ``path``)."""
    d = json.loads(Path(path or PIN_FILE).read_text())
    return Pin(d["name"], d["file"], d.get("size"), d.get("sha256"), d.get("url"))


def cache_dir() -> Path:
    """Where downloaded models live (the assets' user cache, ``models/``)."""
    from seededgrasp.assets.location import cache_dir as assets_cache

    return assets_cache() / "models"


def _matches(path: Path, pin: Pin) -> bool:
    if not path.is_file():
        return False
    if pin.size is not None and path.stat().st_size != pin.size:
        return False
    return pin.sha256 is None or sha256_file(path) == pin.sha256


def find_default(
    pin: Pin | None = None, packaged_dir: Path | None = None, cache: Path | None = None
) -> tuple[str, Path] | None:
    """``(rule, path)`` of a default checkpoint already on disk, or None (no download)."""
    env = os.environ.get(ENV_VAR)
    if env:
        path = Path(env).expanduser()
        if not path.exists():
            raise SeededGraspError(
                f"{ENV_VAR}={env} does not exist; point it at a checkpoint "
                "file or run folder, or unset it"
            )
        return f"${ENV_VAR}", path
    pin = pin or load_pin()
    packaged = (packaged_dir or HERE) / pin.file
    if packaged.is_file():
        if packaged.stat().st_size > MAX_PACKAGED_BYTES:
            raise SeededGraspError(
                f"packaged model {packaged} is over 25 MB; ship it as a pinned download instead"
            )
        if not _matches(packaged, pin):
            raise SeededGraspError(
                f"packaged model {packaged} does not match the SHA-256/size "
                f"in {PIN_FILE.name}; reinstall the package"
            )
        return "packaged", packaged
    cached = (cache or cache_dir()) / pin.file
    if pin.sha256 and _matches(cached, pin):
        return "user cache", cached
    return None


def download_default(
    pin: Pin | None = None, cache: Path | None = None, timeout: float = TIMEOUT_S
) -> Path:
    """Fetch the pinned model into the cache (SHA-256 checked; nothing kept on a mismatch)."""
    import pooch
    import requests.exceptions

    pin = pin or load_pin()
    url = pin.download_url()
    if not url or not pin.sha256:
        raise NoDefaultModel(f"no default model is pinned for download yet; {HOW_TO}")
    dest = cache or cache_dir()
    dest.mkdir(parents=True, exist_ok=True)
    pooch.get_logger().setLevel("WARNING")
    try:
        path = pooch.retrieve(
            url,
            f"sha256:{pin.sha256}",
            fname=pin.file,
            path=dest,
            downloader=pooch.HTTPDownloader(progressbar=False, timeout=timeout),
        )
    except ValueError as exc:
        if "hash" not in str(exc).lower():
            raise
        raise SeededGraspError(
            f"the model at {url} does not match its pinned SHA-256 "
            f"{pin.sha256[:12]}...; nothing was kept; use another mirror "
            f"(${URL_ENV}) or {HOW_TO}"
        ) from None
    except requests.exceptions.RequestException as exc:
        raise SeededGraspError(
            f"download of the default model from {url} failed "
            f"({type(exc).__name__}); nothing partial was kept; check the "
            f"connection or set ${URL_ENV} to a mirror, or {HOW_TO}"
        ) from None
    return Path(path)


def default_checkpoint(
    download: bool = True,
    pin: Pin | None = None,
    packaged_dir: Path | None = None,
    cache: Path | None = None,
) -> Path:
    """The default checkpoint's path: env var > packaged > cache > pinned download."""
    pin = pin or load_pin()
    found = find_default(pin, packaged_dir, cache)
    if found is not None:
        return found[1]
    if download and pin.download_url() and pin.sha256:
        return download_default(pin, cache)
    where = [str((packaged_dir or HERE) / pin.file), str((cache or cache_dir()) / pin.file)]
    raise NoDefaultModel(
        f"no default model found (looked at ${ENV_VAR}, {where[0]}, "
        f"{where[1]}; none pinned for download yet); {HOW_TO}"
    )
