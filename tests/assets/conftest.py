"""A local HTTP server on 127.0.0.1 (in a thread) that serves an asset tree; never the internet."""

from __future__ import annotations

import dataclasses
import functools
import http.server
import threading
from collections.abc import Callable, Iterator
from pathlib import Path

import pytest


class _Handler(http.server.SimpleHTTPRequestHandler):
    """Serves files; records every GET; ``truncate`` paths get a full Content-Length but only
    half the bytes before the connection closes."""

    requests: list[str]
    truncate: set[str]

    def do_GET(self) -> None:  # noqa: N802 (http.server naming)
        self.requests.append(self.path)
        if self.path.lstrip("/") in self.truncate:
            data = Path(self.translate_path(self.path)).read_bytes()
            self.send_response(200)
            self.send_header("Content-Length", str(len(data)))
            self.end_headers()
            self.wfile.write(data[: len(data) // 2])
            self.wfile.flush()
            self.close_connection = True
            return
        super().do_GET()

    def log_message(self, format: str, *args: object) -> None:  # noqa: A002
        pass


@dataclasses.dataclass
class Server:
    url: str
    requests: list[str]
    stop: Callable[[], None]


@pytest.fixture(scope="module")
def serve() -> Iterator[Callable[..., Server]]:
    """Factory: ``serve(directory, truncate=())`` -> running Server; all stopped at the end."""
    servers: list[http.server.ThreadingHTTPServer] = []

    def start(directory: Path, truncate: tuple[str, ...] = ()) -> Server:
        log: list[str] = []
        handler = type("H", (_Handler,), {"requests": log, "truncate": set(truncate)})
        httpd = http.server.ThreadingHTTPServer(
            ("127.0.0.1", 0), functools.partial(handler, directory=str(directory))
        )
        threading.Thread(target=httpd.serve_forever, args=(0.05,), daemon=True).start()
        servers.append(httpd)

        def stop() -> None:
            httpd.shutdown()
            httpd.server_close()

        return Server(f"http://127.0.0.1:{httpd.server_address[1]}", log, stop)

    yield start
    for httpd in servers:
        httpd.shutdown()
        httpd.server_close()
