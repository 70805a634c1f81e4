"""The default-checkpoint resolver: env var > packaged file > user cache > pinned download
(a local HTTP server on 127.0.0.1), and the error when there is none."""

from __future__ import annotations

import hashlib
import http.server
import threading
from functools import partial
from pathlib import Path

import pytest

from seededgrasp.errors import SeededGraspError
from seededgrasp.pretrained import ENV_VAR, URL_ENV, NoDefaultModel, Pin, default_checkpoint
from seededgrasp.pretrained import default as dm


@pytest.fixture(autouse=True)
def _clean_env(monkeypatch, tmp_path):
    monkeypatch.delenv(ENV_VAR, raising=False)
    monkeypatch.delenv(URL_ENV, raising=False)
    monkeypatch.setattr(dm, "HERE", tmp_path / "pkg")  # no packaged model
    monkeypatch.setattr(dm, "cache_dir", lambda: tmp_path / "cache")
    (tmp_path / "pkg").mkdir()


def _pin(data: bytes, url: str | None = None) -> Pin:
    return Pin("test", "m.pt", len(data), hashlib.sha256(data).hexdigest(), url)


@pytest.fixture
def server(tmp_path):
    root = tmp_path / "www"
    root.mkdir()
    handler = partial(http.server.SimpleHTTPRequestHandler, directory=str(root))
    httpd = http.server.ThreadingHTTPServer(("127.0.0.1", 0), handler)
    handler.log_message = lambda *a: None
    t = threading.Thread(target=httpd.serve_forever, daemon=True)
    t.start()
    yield root, f"http://127.0.0.1:{httpd.server_address[1]}"
    httpd.shutdown()
    httpd.server_close()


def test_no_model_says_how_to_get_one():
    with pytest.raises(NoDefaultModel, match=r"seededgrasp train.*--checkpoint.*SEEDEDGRASP_MODEL"):
        default_checkpoint()
    from seededgrasp.predict import SeededGrasp

    with pytest.raises(SeededGraspError, match="--checkpoint"):
        SeededGrasp.load()


def test_env_var_wins_and_must_exist(monkeypatch, tmp_path):
    f = tmp_path / "mine.pt"
    f.write_bytes(b"x")
    (tmp_path / "pkg" / "m.pt").write_bytes(b"packaged")
    monkeypatch.setenv(ENV_VAR, str(f))
    assert default_checkpoint(pin=_pin(b"packaged")) == f
    monkeypatch.setenv(ENV_VAR, str(tmp_path / "missing.pt"))
    with pytest.raises(SeededGraspError, match="does not exist"):
        default_checkpoint()


def test_packaged_file_is_checked_against_the_pin(tmp_path):
    (tmp_path / "pkg" / "m.pt").write_bytes(b"packaged")
    assert default_checkpoint(pin=_pin(b"packaged")) == tmp_path / "pkg" / "m.pt"
    with pytest.raises(SeededGraspError, match="does not match"):
        default_checkpoint(pin=_pin(b"other bytes"))


def test_pinned_download_then_cache(server, tmp_path, monkeypatch):
    root, url = server
    data = b"weights" * 1000
    (root / "m.pt").write_bytes(data)
    got = default_checkpoint(pin=_pin(data, f"{url}/m.pt"))
    assert got == tmp_path / "cache" / "m.pt" and got.read_bytes() == data
    (root / "m.pt").unlink()  # the server no longer has it: the cached copy is used
    assert default_checkpoint(pin=_pin(data, f"{url}/m.pt")) == got
    monkeypatch.setenv(URL_ENV, url)  # a mirror replaces the pinned URL
    assert _pin(data, "https://example.invalid/m.pt").download_url() == f"{url}/m.pt"


def test_download_with_a_wrong_checksum_keeps_nothing(server, tmp_path):
    root, url = server
    (root / "m.pt").write_bytes(b"tampered")
    with pytest.raises(SeededGraspError, match="does not match its pinned SHA-256"):
        default_checkpoint(pin=_pin(b"the real weights", f"{url}/m.pt"))
    assert not (tmp_path / "cache" / "m.pt").exists()
    with pytest.raises(SeededGraspError, match="download of the default model"):
        default_checkpoint(pin=_pin(b"x", f"{url}/missing.pt"))


def test_load_without_path_uses_the_env_checkpoint(monkeypatch, tmp_path):
    from seededgrasp.predict import SeededGrasp
    from shared_helpers import tiny_checkpoint

    path: Path = tiny_checkpoint(tmp_path / "checkpoint.pt")
    monkeypatch.setenv(ENV_VAR, str(path))
    model = SeededGrasp.load()
    assert model.checkpoint == str(path) and "allegro" in model.grippers


def test_shipped_pin_is_well_formed():
    pin = dm.load_pin()
    assert pin.file.endswith(".pt") and pin.name == "cpu-small"
    assert (pin.sha256 is None) == (pin.size is None)
