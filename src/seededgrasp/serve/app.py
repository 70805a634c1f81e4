"""The grasp service: one loaded model behind HTTP (FastAPI), loopback by default.

``GET /health``, ``GET /metadata`` (grippers, joint names, frames, the model's checksum) and
``POST /predict`` (:mod:`seededgrasp.serve.protocol`); the OpenAPI schema is at
``/openapi.json``. A bad request gets one ``{"error": "..."}`` line with a 4xx status and
the server keeps serving; bodies over ``max_body_bytes`` are refused (413) before they are
read whole. Requests run one at a time on the model (one worker thread), so latency
under load is queueing, not contention. (No ``from __future__ import annotations`` here: FastAPI reads
the endpoint annotations at definition time.)
"""

import asyncio
import json
import time
from concurrent.futures import ThreadPoolExecutor
from typing import Any

from seededgrasp.errors import SeededGraspError

MAX_BODY_BYTES = 64 * 2**20
FRAMES = {
    "base": "the request's frame: the cloud's own (z up, metres) or, for a depth image, the "
    "extrinsics' base frame, else the RANSAC table frame (z up from the table)",
    "camera": "the depth camera's optical frame (OpenCV: x right, y down, z forward)",
    "T_root": "pose of the gripper's URDF root link in the output frame",
    "T_palm": "the same rotation at the palm point ('position')",
    "T_pregrasp": "T_root backed off pregrasp_m along 'approach'",
}


class BodyLimit:
    """ASGI middleware: refuse a request body over ``limit`` bytes with 413, by its
    Content-Length or, for a streamed body, as soon as it passes the limit (the body is
    read here, at most ``limit`` bytes, and handed on whole)."""

    def __init__(self, app, limit: int) -> None:
        self.app, self.limit = app, int(limit)

    async def __call__(self, scope, receive, send):
        if scope["type"] != "http":
            return await self.app(scope, receive, send)
        length = dict(scope.get("headers") or []).get(b"content-length")
        if length is not None and length.isdigit() and int(length) > self.limit:
            return await _reply(send, 413, self._message())
        chunks, seen, more = [], 0, True
        while more:
            msg = await receive()
            if msg["type"] != "http.request":  # the client went away
                return None
            chunks.append(msg.get("body", b""))
            seen += len(chunks[-1])
            if seen > self.limit:
                return await _reply(send, 413, self._message())
            more = msg.get("more_body", False)
        body, sent = b"".join(chunks), False

        async def replay():
            nonlocal sent
            if sent:
                return await receive()
            sent = True
            return {"type": "http.request", "body": body, "more_body": False}

        return await self.app(scope, replay, send)

    def _message(self) -> str:
        return f"the request body is over {self.limit} bytes; send a smaller cloud or image"


async def _reply(send, status: int, error: str) -> None:
    body = json.dumps({"error": error}).encode()
    await send(
        {
            "type": "http.response.start",
            "status": status,
            "headers": [
                (b"content-type", b"application/json"),
                (b"content-length", b"%d" % len(body)),
            ],
        }
    )
    await send({"type": "http.response.body", "body": body})


def model_sha256(checkpoint: str | None) -> str | None:
    """SHA-256 of the checkpoint file (the pin a client can compare), None if unknown."""
    from seededgrasp.model.checkpoint import checkpoint_file, checkpoint_sha256

    if checkpoint is None or not checkpoint_file(checkpoint).is_file():
        return None
    return checkpoint_sha256(checkpoint)


def metadata(model) -> dict[str, Any]:
    """What a client needs to use the answers: grippers with joints, frames, the model pin."""
    import seededgrasp
    from seededgrasp.predict.output import PREGRASP_M
    from seededgrasp.serve.protocol import DTYPES, MAX_K

    grippers = {}
    for name in model.grippers:
        hand = model.gripper(name)
        grippers[name] = {
            "joint_names": list(hand.joint_names),
            "open_joints": [float(v) for v in hand.open_joints],
            "joint_limits": hand.joint_limits.tolist(),
            "approach_axis": hand.approach_axis.tolist(),
            "palm_point": hand.palm_point.tolist(),
        }
    return {
        "service": "seededgrasp",
        "version": getattr(seededgrasp, "__version__", "unknown"),
        "grippers": grippers,
        "frames": FRAMES,
        "model": {"checkpoint": model.checkpoint, "sha256": model_sha256(model.checkpoint)},
        "defaults": {"k": 32, "top": 5, "pregrasp_m": PREGRASP_M, "frame": "base"},
        "limits": {"max_k": MAX_K, "array_dtypes": list(DTYPES)},
    }


def create_app(model, max_body_bytes: int = MAX_BODY_BYTES, seeder_options=None):
    """The FastAPI app serving ``model`` (a loaded :class:`~seededgrasp.predict.SeededGrasp`)."""
    try:
        from fastapi import FastAPI, Request
        from fastapi.responses import JSONResponse
    except ImportError:
        raise SeededGraspError(
            "the grasp service needs FastAPI and uvicorn: pip install 'seededgrasp[serve]'"
        ) from None
    from seededgrasp.serve.protocol import answer

    # one thread runs every model call: requests queue there (no contention on the model),
    # and memory stays that of one thread (no per-thread malloc arenas growing under load)
    worker = ThreadPoolExecutor(max_workers=1, thread_name_prefix="seededgrasp-model")
    stats = {"requests": 0, "errors": 0, "started": time.time()}
    meta = metadata(model)
    app = FastAPI(
        title="SeededGrasp grasp service",
        version=meta["version"],
        description="Language- or point-seeded grasps for a cloud or a depth image (docs/serve.md).",
    )

    def error(status: int, msg: str) -> JSONResponse:
        stats["errors"] += 1
        return JSONResponse({"error": msg}, status_code=status)

    @app.get("/health")
    def health() -> dict[str, Any]:
        """Liveness: ``ok`` and counters."""
        return {
            "status": "ok",
            "uptime_s": time.time() - stats["started"],
            "requests": stats["requests"],
            "errors": stats["errors"],
        }

    @app.get("/metadata")
    def get_metadata() -> dict[str, Any]:
        """Grippers (joint names, open joints, limits, approach axis), frames, model pin."""
        return meta

    @app.post(
        "/predict",
        openapi_extra={
            "requestBody": {
                "required": True,
                "content": {"application/json": {"schema": REQUEST_SCHEMA}},
            }
        },
    )
    async def predict(request: Request):
        """Ranked grasps for a cloud or depth image (docs/serve.md, "Requests")."""
        stats["requests"] += 1
        try:
            req = json.loads(await request.body())
        except (json.JSONDecodeError, UnicodeDecodeError) as exc:
            return error(400, f"the body is not JSON ({exc.msg if hasattr(exc, 'msg') else exc})")

        try:
            return await asyncio.get_running_loop().run_in_executor(
                worker, answer, model, req, seeder_options
            )
        except SeededGraspError as exc:
            return error(400, str(exc))
        except (ValueError, TypeError, KeyError, IndexError) as exc:  # a malformed field deep in
            return error(400, f"bad request: {type(exc).__name__}: {exc}")

    return app


_ARRAY = {
    "oneOf": [
        {"type": "array", "description": "nested list"},
        {
            "type": "object",
            "required": ["dtype", "shape", "b64"],
            "properties": {
                "dtype": {"type": "string"},
                "shape": {"type": "array", "items": {"type": "integer"}},
                "b64": {"type": "string", "description": "little-endian bytes, base64"},
            },
        },
    ]
}
REQUEST_SCHEMA = {
    "type": "object",
    "required": ["gripper"],
    "properties": {
        "gripper": {"type": "string"},
        "instruction": {"type": "string"},
        "seeder": {"type": "string", "description": "point:X,Y,Z | pixel:Y,X | vlm:PROVIDER"},
        "k": {"type": "integer", "minimum": 1},
        "top": {"type": "integer", "minimum": 1},
        "seed": {"type": "integer", "minimum": 0},
        "pregrasp_m": {"type": "number", "minimum": 0},
        "frame": {"type": "string", "enum": ["base", "camera"]},
        "table_z": {"type": "number"},
        "cloud": {**_ARRAY, "description": "(N, 3) metres, z up"},
        "depth": {**_ARRAY, "description": "(H, W) metres"},
        "intrinsics": {"type": "object", "description": "{fx, fy, cx, cy} or ROS camera_info"},
        "extrinsics": {**_ARRAY, "description": "4x4 base from camera"},
        "rgb": {**_ARRAY, "description": "(H, W, 3) uint8, registered to the depth"},
        "mask": {**_ARRAY, "description": "(H, W) segment ids"},
        "mask_id": {"type": "integer"},
    },
}
