"""A local stand-in for the providers' HTTP APIs (127.0.0.1 only), used through the real SDKs.

It speaks Gemini ``POST /v1beta/models/{model}:generateContent`` and OpenAI
``POST /v1/chat/completions``, records every request (path, headers, JSON body) and answers
from a script: each entry is an answer text, ``("status", code)``, ``("sleep", s, text)``,
``("raw", code, body bytes)`` (any body, e.g. an HTML page) or ``("trickle", interval_s,
n_bytes)`` (a 200 whose JSON body comes one byte per ``interval_s``, at most ``n_bytes``:
a server that never stalls long enough for a read timeout).
"""

from __future__ import annotations

import json
import threading
import time
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer


def gemini_body(text: str) -> dict:
    return {
        "candidates": [
            {
                "content": {"role": "model", "parts": [{"text": text}]},
                "finishReason": "STOP",
                "index": 0,
            }
        ],
        "usageMetadata": {"promptTokenCount": 10, "candidatesTokenCount": 5, "totalTokenCount": 15},
        "modelVersion": "fake",
    }


def openai_body(text: str) -> dict:
    return {
        "id": "chatcmpl-fake",
        "object": "chat.completion",
        "created": 0,
        "model": "fake",
        "choices": [
            {"index": 0, "message": {"role": "assistant", "content": text}, "finish_reason": "stop"}
        ],
        "usage": {"prompt_tokens": 10, "completion_tokens": 5, "total_tokens": 15},
    }


def error_body(api: str, code: int, echo: str = "") -> dict:
    msg = f"fake error {code}{(' for key ' + echo) if echo else ''}"
    if api == "gemini":
        return {"error": {"code": code, "message": msg, "status": "FAKE"}}
    return {"error": {"message": msg, "type": "fake", "code": code}}


class FakeVLM:
    """Start with ``with FakeVLM() as srv``; ``srv.script`` is consumed one entry per request."""

    def __init__(self) -> None:
        self.script: list = []
        self.requests: list[dict] = []
        fake = self

        class Handler(BaseHTTPRequestHandler):
            def log_message(self, *a):  # keep test output clean
                pass

            def do_POST(self):
                length = int(self.headers.get("content-length", 0))
                body = json.loads(self.rfile.read(length) or b"{}")
                api = "gemini" if ":generateContent" in self.path else "openai"
                fake.requests.append(
                    {
                        "path": self.path,
                        "headers": {k.lower(): v for k, v in self.headers.items()},
                        "body": body,
                        "api": api,
                    }
                )
                if api == "openai" and self.path != "/v1/chat/completions":
                    return self._send(404, error_body(api, 404))
                step = fake.script.pop(0) if fake.script else ("status", 500)
                if isinstance(step, tuple) and step[0] == "raw":
                    return self._send_bytes(step[1], step[2], "text/html")
                if isinstance(step, tuple) and step[0] == "trickle":
                    return self._trickle(step[1], step[2])
                if isinstance(step, tuple) and step[0] == "sleep":
                    time.sleep(step[1])
                    step = step[2]
                if isinstance(step, tuple) and step[0] == "status":
                    key = self.headers.get("x-goog-api-key") or (
                        self.headers.get("authorization") or ""
                    ).removeprefix("Bearer ")
                    return self._send(step[1], error_body(api, step[1], echo=key))
                self._send(200, gemini_body(step) if api == "gemini" else openai_body(step))

            def _trickle(self, interval: float, n: int) -> None:
                try:
                    self.send_response(200)
                    self.send_header("content-type", "application/json")
                    self.send_header("content-length", str(n + 1))
                    self.end_headers()
                    self.wfile.write(b"{")
                    self.wfile.flush()
                    for _ in range(n):  # bounded: the handler stops by itself
                        time.sleep(interval)
                        self.wfile.write(b" ")
                        self.wfile.flush()
                except (BrokenPipeError, ConnectionResetError):
                    pass  # the client hung up: what the deadline should make it do

            def _send(self, code: int, payload: dict) -> None:
                self._send_bytes(code, json.dumps(payload).encode(), "application/json")

            def _send_bytes(self, code: int, data: bytes, ctype: str) -> None:
                try:
                    self.send_response(code)
                    self.send_header("content-type", ctype)
                    self.send_header("content-length", str(len(data)))
                    self.end_headers()
                    self.wfile.write(data)
                except (BrokenPipeError, ConnectionResetError):
                    pass  # the client gave up (timeout tests)

        self.server = ThreadingHTTPServer(("127.0.0.1", 0), Handler)
        self.server.daemon_threads = True
        self.thread = threading.Thread(
            target=self.server.serve_forever, kwargs={"poll_interval": 0.05}, daemon=True
        )

    @property
    def url(self) -> str:
        return f"http://127.0.0.1:{self.server.server_address[1]}"

    def __enter__(self) -> FakeVLM:
        self.thread.start()
        return self

    def __exit__(self, *exc) -> None:
        self.server.shutdown()
        self.server.server_close()
