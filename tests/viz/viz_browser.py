"""Open an HTML file in headless Debian chromium: screenshot, DOM, console messages
(uniquely named helper module for tests/viz)."""

from __future__ import annotations

import re
import shutil
import subprocess
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from PIL import Image

FLAGS = [
    "--headless",
    "--no-sandbox",
    "--disable-gpu",
    "--enable-unsafe-swiftshader",
    "--disable-quic",
    "--no-first-run",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--enable-logging=stderr",
    "--v=0",
    "--host-resolver-rules=MAP * ~NOTFOUND",  # no network at all: a CDN would fail
    "--virtual-time-budget=8000",
    "--window-size=800,600",
]
CONSOLE = re.compile(r":INFO:CONSOLE[^\]]*\] \"(.*)\", source: (\S*)")


@dataclass
class PageLoad:
    returncode: int
    screenshot: np.ndarray  # (H, W, 3) uint8
    dom: str
    console: list[str]  # messages the page logged
    errors: list[str]  # uncaught errors and failed loads among them


def chromium() -> str:
    exe = shutil.which("chromium") or shutil.which("chromium-browser")
    assert exe, "Debian chromium is needed for the HTML tests: apt-get install -y chromium"
    return exe


def load_page(html: Path, tmp: Path, timeout: float = 120.0) -> PageLoad:
    """Load ``html`` once: screenshot + dumped DOM + console log."""
    shot = tmp / "shot.png"
    cmd = [
        chromium(),
        *FLAGS,
        f"--user-data-dir={tmp / 'profile'}",
        f"--screenshot={shot}",
        "--dump-dom",
        html.resolve().as_uri(),
    ]
    res = subprocess.run(cmd, capture_output=True, text=True, timeout=timeout)
    console = [m.group(1) for m in CONSOLE.finditer(res.stderr)]
    errors = [
        c
        for c in console
        if re.search(
            r"Uncaught|ERR_|Failed to load|ReferenceError|"
            r"TypeError|SyntaxError",
            c,
        )
    ]
    errors += [ln for ln in res.stderr.splitlines() if "ERR_NAME_NOT_RESOLVED" in ln]
    img = np.asarray(Image.open(shot).convert("RGB")) if shot.is_file() else np.zeros((1, 1, 3))
    return PageLoad(res.returncode, img.astype(np.uint8), res.stdout, console, errors)
