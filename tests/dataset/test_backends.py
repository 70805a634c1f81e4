"""Where build tasks run: a cluster address is checked before anything is written."""

from __future__ import annotations

import socket

import pytest

from seededgrasp.dataset.backends import make_backend, probe
from seededgrasp.errors import SeededGraspError


def test_an_address_that_accepts_connections_passes_and_one_that_does_not_is_named():
    with socket.socket() as server:
        server.bind(("127.0.0.1", 0))
        server.listen()
        port = server.getsockname()[1]
        probe(f"127.0.0.1:{port}")
        probe(f"ray://127.0.0.1:{port}")
    probe("auto")  # Ray finds the cluster itself
    with socket.socket() as closed:  # a port nobody listens on: bound, then released
        closed.bind(("127.0.0.1", 0))
        port = closed.getsockname()[1]
    with pytest.raises(SeededGraspError, match=f"no Ray cluster answers at 127.0.0.1:{port} "):
        probe(f"127.0.0.1:{port}", seconds=2)


def test_a_cluster_address_for_the_local_backend_is_refused_not_ignored():
    with pytest.raises(SeededGraspError, match="--ray-address is for --backend ray"):
        make_backend("local", 2, "10.0.0.1:6379")
