"""Load test of the grasp service on loopback: N concurrent clients for a bounded time.

The server (``seededgrasp serve``'s app under uvicorn, in this process, a `cpu-small` model
with untrained weights: the cost does not depend on them) answers ``/predict`` requests
with a generated scene's 2048-point cloud, a ``point:`` seed and K = 32, sent by
``--clients`` threads with the package's :class:`~seededgrasp.serve.GraspClient` for
``--seconds``. Written: p50 / p99 latency, requests/s, errors, and the server's resident
memory after the warm-up, half way and at the end, traced once a second (flat from half
way on = no leak; the first seconds of concurrency allocate the thread pool's buffers). Requests run one at a time on the model,
so with N clients the latency is about N x the single-request time (queueing).

    python benchmarks/bench_serve.py [--clients 4] [--seconds 30] [--threads 2] [--out DIR]
"""

from __future__ import annotations

import argparse
import socket
import sys
import tempfile
import threading
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).parent))
from _common import write_result  # noqa: E402
from bench_predict import make_checkpoint, make_scene  # noqa: E402


def rss_mb() -> float:
    """Resident memory of this process (MB), from /proc."""
    with open("/proc/self/status") as f:
        for line in f:
            if line.startswith("VmRSS:"):
                return int(line.split()[1]) / 1024
    return float("nan")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--clients", type=int, default=4)
    ap.add_argument("--seconds", type=float, default=30.0)
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--k", type=int, default=32)
    ap.add_argument("--out", type=Path, default=None)
    a = ap.parse_args()

    import torch
    import uvicorn

    from seededgrasp.serve import GraspClient
    from seededgrasp.serve.cli import ServeConfig, build

    torch.set_num_threads(a.threads)
    tmp = Path(tempfile.mkdtemp(prefix="bench_serve_"))
    ckpt = make_checkpoint(tmp)
    scene = make_scene(tmp / "scene")
    target = scene.points[np.flatnonzero(scene.labels == 0)[0]]
    seeder = "point:" + ",".join(f"{v:.6f}" for v in target)

    sock = socket.socket()
    sock.bind(("127.0.0.1", 0))
    url = f"http://127.0.0.1:{sock.getsockname()[1]}"
    srv = uvicorn.Server(uvicorn.Config(build(ServeConfig(checkpoint=ckpt)), log_level="error"))
    threading.Thread(target=srv.run, kwargs={"sockets": [sock]}, daemon=True).start()
    while not srv.started:
        time.sleep(0.05)

    def ask(c: GraspClient) -> None:
        c.predict("franka_panda", cloud=scene.points, seeder=seeder, k=a.k, top=5)

    warm = GraspClient(url)
    for _ in range(3):
        ask(warm)
    rss0 = rss_mb()
    lat: list[float] = []
    errors: list[str] = []
    stop = time.perf_counter() + a.seconds
    lock = threading.Lock()

    def client() -> None:
        c = GraspClient(url, timeout_s=120)
        while time.perf_counter() < stop:
            t0 = time.perf_counter()
            try:
                ask(c)
            except Exception as exc:  # noqa: BLE001 - every failure is counted, not raised
                with lock:
                    errors.append(f"{type(exc).__name__}: {exc}")
                continue
            with lock:
                lat.append(1e3 * (time.perf_counter() - t0))

    t0 = time.perf_counter()
    workers = [threading.Thread(target=client) for _ in range(a.clients)]
    for w in workers:
        w.start()
    rss_trace = []  # (s, MB) once a second: flat in the second half = no leak
    while any(w.is_alive() for w in workers):
        rss_trace.append((time.perf_counter() - t0, rss_mb()))
        time.sleep(1.0)
    for w in workers:
        w.join()
    wall = time.perf_counter() - t0
    rss1 = rss_mb()
    srv.should_exit = True
    ms = np.asarray(lat)
    res = {
        "clients": a.clients,
        "seconds": a.seconds,
        "threads": a.threads,
        "k": a.k,
        "requests": len(lat),
        "errors": len(errors),
        "error_examples": errors[:3],
        "requests_per_s": len(lat) / wall,
        "p50_ms": float(np.percentile(ms, 50)) if len(ms) else None,
        "p99_ms": float(np.percentile(ms, 99)) if len(ms) else None,
        "rss_start_mb": rss0,
        "rss_end_mb": rss1,
        "rss_half_mb": rss_trace[len(rss_trace) // 2][1] if rss_trace else None,
        "rss_trace_mb": [round(m, 1) for _, m in rss_trace],
    }
    path = write_result("serve", res, a.out)
    print(
        f"{a.clients} clients x {a.seconds:.0f} s: {len(lat)} requests, {len(errors)} errors, "
        f"p50 {res['p50_ms']:.0f} ms, p99 {res['p99_ms']:.0f} ms, "
        f"{res['requests_per_s']:.1f} req/s, RSS {rss0:.0f} -> {res['rss_half_mb']:.0f} (half "
        f"way) -> {rss1:.0f} MB; wrote {path}"
    )


if __name__ == "__main__":
    main()
