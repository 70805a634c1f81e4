"""Where tasks run: a local spawn process pool, a Ray cluster, or in-process (debugging).

Every backend runs the same top-level function on the same arguments and yields
``(index, result)`` pairs as they finish; a worker that dies yields ``(index, None)`` for
each task it took down (the runner reports them as interrupted; a rerun does them).
"""

from __future__ import annotations

import os
import sys
from collections.abc import Callable, Iterator, Sequence
from concurrent.futures import as_completed
from concurrent.futures.process import BrokenProcessPool
from typing import Any

from seededgrasp.errors import SeededGraspError

BACKENDS = ("local", "ray", "inline")


class _Backend:
    """Backends are context managers: a build opens one for all its stages."""

    def __enter__(self):
        return self

    def __exit__(self, *exc: object) -> None:
        return None


class LocalBackend(_Backend):
    """A pool of ``workers`` spawned processes (``seededgrasp.parallel.process_pool``)."""

    name = "local"

    def __init__(self, workers: int = 1) -> None:
        if workers < 1:
            raise SeededGraspError(f"--workers must be >= 1, got {workers}")
        self.workers = workers

    def map(self, fn: Callable[..., Any], calls: Sequence[tuple]) -> Iterator[tuple[int, Any]]:
        if not calls:
            return
        from seededgrasp.parallel import process_pool

        broken: list[int] = []
        with process_pool(min(self.workers, len(calls))) as pool:
            futures = {pool.submit(fn, *args): i for i, args in enumerate(calls)}
            for fut in as_completed(futures):
                try:
                    yield futures[fut], fut.result()
                except BrokenProcessPool:
                    broken.append(futures[fut])
        # only once every worker has stopped, so a shard still being renamed is on disk
        # (or not) when the caller looks
        for i in broken:
            yield i, None


class InlineBackend(_Backend):
    """Runs tasks one by one in this process (no isolation: for debugging and quick tests)."""

    name = "inline"

    def map(self, fn: Callable[..., Any], calls: Sequence[tuple]) -> Iterator[tuple[int, Any]]:
        for i, args in enumerate(calls):
            yield i, fn(*args)


PROBE_SECONDS = 5.0
"""How long a ``--ray-address host:port`` may take to accept a connection."""


def probe(address: str, seconds: float = PROBE_SECONDS) -> None:
    """Refuse a Ray cluster address that accepts no connection (``ray.init`` would retry it
    for minutes, after the dataset folder was written). ``auto`` and other schemes pass."""
    import socket

    hostport = address.removeprefix("ray://")
    host, sep, port = hostport.rpartition(":")
    if not sep or not port.isdigit():
        return  # "auto", or a form Ray resolves itself
    try:
        socket.create_connection((host, int(port)), timeout=seconds).close()
    except OSError as exc:
        raise SeededGraspError(
            f"no Ray cluster answers at {address} ({exc.strerror or type(exc).__name__} "
            f"within {seconds:g} s); start one (`ray start --head`) or check the address, or "
            "leave --ray-address out to start a local instance"
        ) from None


class RayBackend(_Backend):
    """The same tasks on a Ray cluster: ``address=None`` starts a local instance.

    Ray is an optional extra (``pip install 'seededgrasp[ray]'``). Workers write shards
    straight into the dataset folder, so on a multi-node cluster it must be on a shared
    file system. If Ray is already initialised in this process, that instance is used.
    """

    name = "ray"

    def __init__(self, workers: int = 1, address: str | None = None) -> None:
        try:
            import ray  # noqa: F401
        except ImportError:
            raise SeededGraspError(
                "the ray backend needs Ray: pip install 'seededgrasp[ray]' (or pip install ray), "
                "or use --backend local"
            ) from None
        if workers < 1:
            raise SeededGraspError(f"--workers must be >= 1, got {workers}")
        if address:
            probe(address)
        self.workers = workers
        self.address = address

    def map(self, fn: Callable[..., Any], calls: Sequence[tuple]) -> Iterator[tuple[int, Any]]:
        if not calls:
            return
        import ray

        remote = ray.remote(num_cpus=1, max_retries=0)(fn)
        refs = {remote.remote(*args): i for i, args in enumerate(calls)}
        pending = list(refs)
        while pending:
            done, pending = ray.wait(pending, num_returns=1)
            for ref in done:
                try:
                    yield refs[ref], ray.get(ref)
                except ray.exceptions.RayError:
                    yield refs[ref], None

    def __enter__(self):
        import ray

        self._started = False
        if not ray.is_initialized():
            env = {"PYTHONPATH": os.pathsep.join(p for p in sys.path if p)}
            kwargs: dict[str, Any] = {
                "runtime_env": {"env_vars": env},
                "include_dashboard": False,
                "log_to_driver": False,
            }
            if self.address:
                ray.init(address=self.address, **kwargs)
            else:
                ray.init(num_cpus=self.workers, **kwargs)
            self._started = True
        return self

    def __exit__(self, *exc: object) -> None:
        import ray

        if self._started:
            ray.shutdown()


def make_backend(name: str, workers: int = 1, address: str | None = None):
    """A backend by name (``local``, ``ray``, ``inline``)."""
    if address and name != "ray":
        raise SeededGraspError(f"--ray-address is for --backend ray (given --backend {name})")
    if name == "local":
        return LocalBackend(workers)
    if name == "ray":
        return RayBackend(workers, address)
    if name == "inline":
        return InlineBackend()
    raise SeededGraspError(f"unknown backend {name!r}; valid backends: {', '.join(BACKENDS)}")
