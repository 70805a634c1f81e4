"""``seededgrasp serve``: the grasp service on loopback (docs/serve.md).

seededgrasp serve [--checkpoint C] [--port 8642] [--no-refine] [--max-body-mb 64]
"""

from __future__ import annotations

import ipaddress
from dataclasses import dataclass, field
from pathlib import Path

from seededgrasp.errors import SeededGraspError
from seededgrasp.predict.refine import RefineConfig
from seededgrasp.predict.verify import Precision


@dataclass
class ServeConfig:
    """Serve grasps over HTTP: one model loaded once, requests answered one at a time."""

    checkpoint: Path | None = None
    """Run folder or checkpoint.pt; default: the shipped model."""
    host: str = "127.0.0.1"
    """Address to listen on; loopback unless --allow-remote."""
    port: int = 8642
    """TCP port (0 picks a free one and prints it)."""
    allow_remote: bool = False
    """Listen on a non-loopback address (no authentication: put it behind your own network
    controls)."""
    max_body_mb: float = 64.0
    """Largest request body accepted (MiB); larger ones get 413."""
    refine: bool = True
    """Refine every sample against the cloud and table before ranking (as predict;
    `--no-refine` to turn it off)."""
    refinement: RefineConfig = field(default_factory=RefineConfig)
    """The refinement's settings (as predict --refinement.*)."""
    verifier: str = "auto"
    """auto | none | a verifier.pt: rank by the learned verifier (as predict --verifier)."""
    verifier_precision: Precision = "auto"
    """auto | float32 | bfloat16: how the verifier's nets compute (as predict
    --verifier-precision)."""
    device: str = "cpu"
    """Torch device of the model."""
    threads: int | None = None
    """Torch CPU threads (default: torch's choice)."""
    base_url: str | None = None
    """VLM endpoint for vlm:... seeders (keys come from the environment, never a request)."""

    def __post_init__(self) -> None:
        if not 0 <= self.port <= 65535:
            raise SeededGraspError(f"--port must be in 0..65535, got {self.port}")
        if not self.max_body_mb > 0:
            raise SeededGraspError(f"--max-body-mb must be > 0, got {self.max_body_mb}")
        if self.threads is not None and self.threads < 1:
            raise SeededGraspError(f"--threads must be >= 1, got {self.threads}")
        if not self.allow_remote and not is_loopback(self.host):
            raise SeededGraspError(
                f"--host {self.host} is not a loopback address; the service has no "
                "authentication: add --allow-remote to listen there anyway"
            )


def is_loopback(host: str) -> bool:
    """True for localhost and 127.0.0.0/8 / ::1."""
    if host == "localhost":
        return True
    try:
        return ipaddress.ip_address(host).is_loopback
    except ValueError:
        return False


def build(cfg: ServeConfig):
    """The model loaded once and its ASGI app (size limit outermost)."""
    from seededgrasp.predict.pipeline import SeededGrasp
    from seededgrasp.serve.app import BodyLimit, create_app

    if cfg.threads is not None:
        import torch

        torch.set_num_threads(cfg.threads)
    model = SeededGrasp.load(
        cfg.checkpoint,
        cfg.device,
        refine=cfg.refinement if cfg.refine else None,
        verifier=cfg.verifier,
        verifier_precision=cfg.verifier_precision,
    )
    options = {"base_url": cfg.base_url} if cfg.base_url else None
    app = create_app(model, int(cfg.max_body_mb * 2**20), options)
    return BodyLimit(app, int(cfg.max_body_mb * 2**20))


def listen(host: str, port: int):
    """A TCP socket bound to ``host:port`` (0: a free port, read back with getsockname);
    a port in use or a host this machine does not have is a one-line error."""
    import socket

    family = socket.AF_INET6 if ":" in host else socket.AF_INET
    sock = socket.socket(family, socket.SOCK_STREAM)
    sock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
    try:
        sock.bind((host, port))
    except OSError as exc:
        sock.close()
        raise SeededGraspError(
            f"cannot listen on {host}:{port} ({exc.strerror or exc}); give another --port "
            "(0 picks a free one) or --host"
        ) from None
    return sock


def main(cfg: ServeConfig) -> None:
    """Serve grasps over HTTP: /health, /metadata, /predict (docs/serve.md)."""
    try:
        import uvicorn
    except ImportError:
        raise SeededGraspError(
            "the grasp service needs FastAPI and uvicorn: pip install 'seededgrasp[serve]'"
        ) from None
    sock = listen(cfg.host, cfg.port)  # before the model loads: a busy port fails at once
    app = build(cfg)
    port = sock.getsockname()[1]
    print(f"seededgrasp serve: http://{cfg.host}:{port} (Ctrl-C stops)", flush=True)
    server = uvicorn.Server(uvicorn.Config(app, log_level="warning", access_log=False))
    server.run(sockets=[sock])
