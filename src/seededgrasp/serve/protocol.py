"""The grasp service's wire format: JSON requests with arrays, answered by predict's JSON.

An array is a nested list or ``{"dtype": "float32", "shape": [H, W], "b64": "..."}`` (raw
little-endian bytes, base64; no pickle). A predict request (docs/serve.md) carries either
a ``cloud`` (N, 3) in a z-up frame in metres, or a ``depth`` image (H, W) in metres with
``intrinsics`` (``{fx, fy, cx, cy}`` or a ROS camera_info mapping) and optional
``extrinsics`` (4x4 base-from-camera), ``rgb`` (H, W, 3) uint8 and ``mask`` (H, W) with
``mask_id``; the ``gripper``; an ``instruction`` and/or a ``seeder`` spec; ``k``, ``top``,
``seed``, ``pregrasp_m``, ``frame`` (``base`` or ``camera``) and, for a cloud, ``units``. :func:`answer` runs it on a
loaded :class:`~seededgrasp.predict.pipeline.SeededGrasp` through the same code as
``seededgrasp predict``.
"""

from __future__ import annotations

import base64
import binascii
from typing import Any

import numpy as np

from seededgrasp.errors import SeededGraspError, check

DTYPES = ("float32", "float64", "uint8", "uint16", "int32", "int64", "bool")
"""Array dtypes a request may use (little-endian)."""
FIELDS = {
    "gripper", "instruction", "seeder", "k", "top", "seed", "pregrasp_m", "frame", "cloud",
    "depth", "intrinsics", "extrinsics", "rgb", "mask", "mask_id", "table_z", "units",
}  # fmt: skip
MAX_K = 1024


def encode_array(a: np.ndarray) -> dict[str, Any]:
    """An array as the wire's ``{"dtype", "shape", "b64"}`` mapping."""
    a = np.asarray(a)
    if a.dtype.name not in DTYPES:
        a = a.astype(np.float64 if a.dtype.kind == "f" else np.int64)
    le = a.astype(a.dtype.newbyteorder("<"), copy=False)
    return {
        "dtype": a.dtype.name,
        "shape": list(a.shape),
        "b64": base64.b64encode(le.tobytes()).decode(),
    }


def decode_array(v: Any, name: str) -> np.ndarray:
    """An array from a nested list or an encoded mapping; one-line errors name the field."""
    if isinstance(v, dict):
        missing = [k for k in ("dtype", "shape", "b64") if k not in v]
        check(not missing, f"{name}: an encoded array needs {', '.join(missing)}")
        check(
            v["dtype"] in DTYPES, f"{name}: dtype {v['dtype']!r} is not one of {', '.join(DTYPES)}"
        )
        shape = v["shape"]
        check(
            isinstance(shape, list) and all(isinstance(s, int) and s >= 0 for s in shape),
            f"{name}: shape must be a list of non-negative integers",
        )
        try:
            raw = base64.b64decode(v["b64"], validate=True)
        except (binascii.Error, TypeError, ValueError):
            raise SeededGraspError(f"{name}: b64 is not valid base64") from None
        dt = np.dtype(v["dtype"]).newbyteorder("<")
        n = int(np.prod(shape, dtype=np.int64))
        check(
            len(raw) == n * dt.itemsize,
            f"{name}: {len(raw)} bytes do not make a {v['dtype']} array of shape {shape}",
        )
        return np.frombuffer(raw, dtype=dt).reshape(shape).astype(dt.newbyteorder("="))
    if isinstance(v, list):
        try:
            a = np.asarray(v, dtype=np.float64)
        except (TypeError, ValueError):
            raise SeededGraspError(
                f"{name}: a list array must be rectangular and numeric"
            ) from None
        return a
    raise SeededGraspError(
        f"{name}: give a nested list or {{dtype, shape, b64}}, got {type(v).__name__}"
    )


def _int(req: dict, key: str, default: int, lo: int, hi: int | None = None) -> int:
    v = req.get(key, default)
    check(isinstance(v, int) and not isinstance(v, bool), f"{key} must be an integer, got {v!r}")
    check(v >= lo and (hi is None or v <= hi), f"{key} must be in [{lo}, {hi or 'inf'}], got {v}")
    return v


def parse(req: Any) -> dict[str, Any]:
    """Check a predict request and decode its arrays; one-line errors for every mistake."""
    check(isinstance(req, dict), "the request body must be a JSON object")
    unknown = sorted(set(req) - FIELDS)
    check(not unknown, f"unknown field(s) {', '.join(unknown)}; valid: {', '.join(sorted(FIELDS))}")
    check(isinstance(req.get("gripper"), str), 'give the gripper (e.g. "franka_panda")')
    check(
        ("cloud" in req) != ("depth" in req),
        "give either a cloud (N, 3) or a depth image (H, W) with intrinsics",
    )
    out: dict[str, Any] = {
        "gripper": req["gripper"],
        "instruction": req.get("instruction", ""),
        "seeder": req.get("seeder"),
        "k": _int(req, "k", 32, 1, MAX_K),
        "seed": _int(req, "seed", 0, 0),
        "frame": req.get("frame", "base"),
    }
    out["top"] = min(_int(req, "top", 5, 1), out["k"])  # capped at k, as predict's --top
    check(isinstance(out["instruction"], str), "instruction must be a string")
    check(
        out["seeder"] is not None or "mask" in req,
        "give a seeder (point:X,Y,Z, pixel:Y,X with rgb, vlm:PROVIDER with rgb) or a mask",
    )
    check(out["seeder"] is None or isinstance(out["seeder"], str), "seeder must be a string")
    check(out["frame"] in ("base", "camera"), f"frame must be base or camera, got {out['frame']!r}")
    pre = req.get("pregrasp_m", 0.10)
    check(isinstance(pre, int | float) and 0 <= pre <= 1, "pregrasp_m must be a number in [0, 1] m")
    out["pregrasp_m"] = float(pre)
    tz = req.get("table_z")
    check(tz is None or isinstance(tz, int | float), "table_z must be a number (m) or absent")
    out["table_z"] = tz
    out["units"] = req.get("units", "m")
    check(out["units"] in ("m", "cm", "mm"), f"units must be m, cm or mm, got {out['units']!r}")
    if "cloud" in req:
        extra = [k for k in ("intrinsics", "extrinsics", "rgb", "mask", "mask_id") if k in req]
        check(not extra, f"{extra[0] if extra else ''} goes with a depth image, not a cloud")
        check(out["frame"] == "base", "frame camera needs a depth image (a cloud has no camera)")
        out["cloud"] = decode_array(req["cloud"], "cloud")
        return out
    from seededgrasp.perception.depth import intrinsics_from_dict

    check("intrinsics" in req, "a depth image needs intrinsics {fx, fy, cx, cy}")
    out["depth"] = decode_array(req["depth"], "depth").astype(np.float64)
    out["intrinsics"] = intrinsics_from_dict(req["intrinsics"], "intrinsics")
    out["extrinsics"] = None
    if "extrinsics" in req:
        T = decode_array(req["extrinsics"], "extrinsics")
        check(T.shape == (4, 4), f"extrinsics must be 4x4, got {T.shape}")
        out["extrinsics"] = T.astype(np.float64)
    out["rgb"] = None
    if "rgb" in req:
        rgb = decode_array(req["rgb"], "rgb")
        check(rgb.ndim == 3 and rgb.shape[2] in (3, 4), f"rgb must be (H, W, 3), got {rgb.shape}")
        out["rgb"] = np.clip(rgb[..., :3], 0, 255).astype(np.uint8)
    out["mask"] = None
    if "mask" in req:
        m = decode_array(req["mask"], "mask")
        mid = req.get("mask_id")
        check(mid is None or isinstance(mid, int), "mask_id must be an integer")
        out["mask"] = m != 0 if mid is None else m == mid
        check(out["mask"].any(), "the mask selects no pixel" + (f" with id {mid}" if mid else ""))
    return out


def answer(model, req: Any, seeder_options: dict[str, Any] | None = None) -> dict[str, Any]:
    """Run one predict request on a loaded model: the same JSON as ``seededgrasp predict``.
    ``seeder_options`` (a VLM's base_url / api_key) come from the server, never the wire."""
    import dataclasses

    from seededgrasp.predict.cli import depth_output, seeder_in_base
    from seededgrasp.predict.cloud import prepare_cloud

    r = parse(req)
    model.gripper(r["gripper"])  # an unknown gripper is named before the cloud is read
    cfg = dataclasses.replace(model.cloud_cfg, table_z=r["table_z"], units=r["units"])
    seeder, depth = r["seeder"], None
    table = "request" if r["table_z"] is not None else "found-request"  # the fix's words
    if "cloud" in r:
        scene = prepare_cloud(r["cloud"], cfg, name="request cloud", table_source=table)
    else:
        from seededgrasp.predict.depth_input import depth_scene

        depth = depth_scene(
            r["depth"],
            r["intrinsics"],
            r["extrinsics"],
            r["rgb"],
            r["mask"],
            cfg,
            table_source=table,
        )
        scene = depth.scene
        seeder = seeder_in_base(seeder, depth.cloud.T_world_cam, r["frame"])
        if depth.mask_seed is not None:
            seeder = "point:" + ",".join(f"{v:.6f}" for v in depth.mask_seed)
    pred = model.predict(
        scene,
        r["instruction"],
        r["gripper"],
        k=r["k"],
        seeder=seeder,
        top=r["top"],
        seed=r["seed"],
        pregrasp_m=r["pregrasp_m"],
        seeder_options=seeder_options if str(seeder).startswith("vlm") else None,
    )
    out = pred.to_json()
    if depth is not None:
        out = depth_output(out, depth.cloud.frame, depth.cloud.T_world_cam, r["frame"])
    return out
