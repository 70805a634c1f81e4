"""A Python client for the grasp service (standard library only: no extra to install).

from seededgrasp.serve import GraspClient
c = GraspClient("http://127.0.0.1:8642")
c.health(); c.metadata()
out = c.predict(gripper="franka_panda", depth=depth_m, intrinsics={"fx": ..., ...},
                extrinsics=T_base_cam, mask=seg, mask_id=3)
out["grasps"][0]["T_root"]  # 4x4 in the base frame
"""

from __future__ import annotations

import json
import urllib.error
import urllib.request
from typing import Any

import numpy as np

from seededgrasp.errors import SeededGraspError
from seededgrasp.serve.protocol import encode_array

ARRAY_FIELDS = ("cloud", "depth", "extrinsics", "rgb", "mask")


class GraspClient:
    """Talks to ``seededgrasp serve``; arrays are sent encoded (exact, compact). Errors from
    the server come back as :class:`SeededGraspError` with its one-line message."""

    def __init__(self, url: str = "http://127.0.0.1:8642", timeout_s: float = 60.0) -> None:
        self.url, self.timeout_s = url.rstrip("/"), float(timeout_s)

    def _call(self, path: str, body: dict | None = None) -> dict[str, Any]:
        data = None if body is None else json.dumps(body).encode()
        req = urllib.request.Request(
            self.url + path,
            data=data,
            method="GET" if body is None else "POST",
            headers={"content-type": "application/json"},
        )
        try:
            with urllib.request.urlopen(req, timeout=self.timeout_s) as r:
                return json.loads(r.read())
        except urllib.error.HTTPError as exc:
            try:
                msg = json.loads(exc.read()).get("error") or exc.reason
            except (json.JSONDecodeError, AttributeError):
                msg = exc.reason
            raise SeededGraspError(f"the grasp service answered {exc.code}: {msg}") from None
        except (urllib.error.URLError, TimeoutError, ConnectionError) as exc:
            reason = getattr(exc, "reason", exc)
            raise SeededGraspError(
                f"no grasp service at {self.url} ({reason}); start one with `seededgrasp serve`"
            ) from None

    def health(self) -> dict[str, Any]:
        """``{"status": "ok", ...}`` when the service is up."""
        return self._call("/health")

    def metadata(self) -> dict[str, Any]:
        """Grippers (joint names, limits), frames and the model's checksum."""
        return self._call("/metadata")

    def predict(self, gripper: str, **fields: Any) -> dict[str, Any]:
        """Ranked grasps: the same JSON as ``seededgrasp predict`` (docs/serve.md). Array
        fields (cloud, depth, extrinsics, rgb, mask) may be numpy arrays."""
        body: dict[str, Any] = {"gripper": gripper}
        for k, v in fields.items():
            if v is None:
                continue
            body[k] = encode_array(np.asarray(v)) if k in ARRAY_FIELDS else v
        return self._call("/predict", body)
