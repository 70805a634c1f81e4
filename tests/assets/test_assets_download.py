"""Download against a local HTTP server: a good run, resume, checksum mismatch, broken
connection, the YCB .tgz path with a locally derived convex decomposition."""

from __future__ import annotations

import io
import os
import shutil
import tarfile
from pathlib import Path

import numpy as np
import pytest
import trimesh
from assets_helpers import SHARED, files_under, redirect

from seededgrasp.assets import download as dl
from seededgrasp.assets import manifest as mf
from seededgrasp.errors import SeededGraspError
from seededgrasp.io import sha256_file

PANDA = "grippers/franka_panda"


def _assert_only_good_files(dest: Path, man: mf.Manifest) -> None:
    """Everything under dest is a manifest file with the manifest's hash (no temp, no partial)."""
    index = man.by_path()
    for rel in files_under(dest):
        assert rel in index, f"stray file {rel}"
        if index[rel].kind != "derived":
            assert sha256_file(dest / rel) == index[rel].sha256, rel


@pytest.fixture(scope="module")
def full(serve, tmp_path_factory):
    """One complete download of the reference tree over loopback (~100 MB, done once)."""
    server = serve(SHARED)
    dest = tmp_path_factory.mktemp("cache")
    report = dl.download(dest, base_url=server.url, progress=False)
    return server, dest, report


def test_good_run_installs_everything_and_verifies(full):
    server, dest, report = full
    man = mf.load()
    assert sorted(report.fetched) == sorted(e.path for e in man.entries)
    assert report.skipped == [] and report.derived == []
    result = mf.verify(dest)
    assert result.problems == [] and result.derived == []
    assert len(result.ok) == len(man.entries)
    assert files_under(dest) == {e.path for e in man.entries}
    assert len(server.requests) == len(man.entries)
    umask = os.umask(0)
    os.umask(umask)
    modes = {(dest / e.path).stat().st_mode & 0o777 for e in man.entries}
    assert modes == {0o666 & ~umask}  # not the 0600 of the temporary files


def test_rerun_skips_verified_files_and_refetches_a_bad_one(full):
    server, dest, _ = full
    before = len(server.requests)
    report = dl.download(dest, base_url=server.url, only=[PANDA], progress=False)
    assert report.fetched == [] and len(report.skipped) == len(mf.load().select([PANDA]))
    assert len(server.requests) == before
    urdf = dest / PANDA / "franka_panda.urdf"
    urdf.write_bytes(urdf.read_bytes()[:-10])
    report = dl.download(dest, base_url=server.url, only=[PANDA], progress=False)
    assert report.fetched == [f"{PANDA}/franka_panda.urdf"]
    assert mf.verify(dest, only=[PANDA]).problems == []


def test_checksum_mismatch_is_clear_and_keeps_nothing_wrong(serve, tmp_path):
    mirror = tmp_path / "mirror"
    shutil.copytree(SHARED / PANDA, mirror / PANDA)
    bad = mirror / PANDA / "meshes" / "visual" / "hand.obj"
    data = bytearray(bad.read_bytes())
    data[100] ^= 0x01  # same size, different content
    bad.write_bytes(bytes(data))
    server = serve(mirror)
    dest = tmp_path / "dest"
    man = mf.load()
    with pytest.raises(SeededGraspError) as err:
        dl.download(dest, base_url=server.url, only=[PANDA], progress=False)
    msg = str(err.value)
    rel = f"{PANDA}/meshes/visual/hand.obj"
    assert "checksum mismatch" in msg and rel in msg and "\n" not in msg
    assert man.by_path()[rel].sha256 in msg and sha256_file(bad) in msg
    assert not (dest / rel).exists()
    _assert_only_good_files(dest, man)


def test_broken_connection_is_clear_and_keeps_no_partial(serve, tmp_path):
    rel = f"{PANDA}/meshes/visual/hand.obj"
    server = serve(SHARED, truncate=(rel,))
    dest = tmp_path / "dest"
    with pytest.raises(SeededGraspError) as err:
        dl.download(dest, base_url=server.url, only=[PANDA], progress=False)
    msg = str(err.value)
    assert f"{server.url}/{rel}" in msg and "mid-transfer" in msg and "nothing partial" in msg
    assert not (dest / rel).exists()
    _assert_only_good_files(dest, mf.load())


def test_stopped_server_is_clear_and_keeps_nothing(serve, tmp_path):
    server = serve(SHARED)
    server.stop()
    dest = tmp_path / "dest"
    with pytest.raises(SeededGraspError) as err:
        dl.download(dest, base_url=server.url, only=[PANDA], progress=False)
    assert "connection refused" in str(err.value) and server.url in str(err.value)
    assert files_under(dest) == set()


def test_published_sources_without_mirror(serve, tmp_path):
    """GitHub URLs (redirected to loopback) and the packaged catalog, with no mirror."""
    server = serve(SHARED)
    man = mf.load()
    github = f"https://raw.githubusercontent.com/{mf.MGG_REPO}/{mf.MGG_COMMIT}/"
    local = redirect(man, github, server.url + "/")
    dest = tmp_path / "dest"
    only = [PANDA, "objects/ycb/catalog.json"]
    report = dl.download(dest, only=only, manifest=local, progress=False)
    assert len(report.fetched) == len(man.select(only))
    assert mf.verify(dest, only=only).problems == []
    assert all(r.startswith(f"/{PANDA}/") for r in server.requests)


# ---------------------------------------------------------------- YCB .tgz + derived hulls

OBJ = "018_plum"


def _tgz(path: Path, members: dict[str, bytes]) -> Path:
    with tarfile.open(path, "w:gz") as tar:
        for name, data in members.items():
            info = tarfile.TarInfo(name)
            info.size = len(data)
            tar.addfile(info, io.BytesIO(data))
    return path


@pytest.fixture
def ycb_site(tmp_path, serve):
    """A local stand-in for the YCB site holding one google_16k archive (with the material
    lines the published OBJ carries) and the manifest pointed at it."""
    site = tmp_path / "site"
    site.mkdir()
    obj = (SHARED / "objects" / "ycb" / OBJ / "textured.obj").read_bytes()
    head, rest = obj.split(b"\n", 1)
    published = head + b"\nmtllib textured.mtl\nusemtl material_0\n" + rest
    _tgz(
        site / f"{OBJ}_google_16k.tgz",
        {
            f"{OBJ}/google_16k/textured.obj": published,
            f"{OBJ}/google_16k/texture_map.png": b"not shipped",
        },
    )
    server = serve(site)
    prefix = mf.YCB_URL.split("{id}")[0]
    return site, server, redirect(mf.load(), prefix, server.url + "/")


def test_ycb_tgz_member_and_local_vhacd(ycb_site, tmp_path):
    _, _, man = ycb_site
    dest = tmp_path / "dest"
    folder = f"objects/ycb/{OBJ}"
    report = dl.download(dest, only=[folder], manifest=man, progress=False)
    assert report.fetched == [f"{folder}/textured.obj"]
    assert report.derived == [f"{folder}/collision_vhacd.obj"]
    result = mf.verify(dest, only=[folder])
    assert result.problems == [] and f"{folder}/textured.obj" in result.ok
    assert len(result.ok) + len(result.derived) == 2
    # The derived file: one `o` block per hull, each closed and convex (up to the 1 um
    # rounding of the OBJ), inside the object, together about its volume.
    surface = trimesh.load(dest / folder / "textured.obj", force="mesh")
    hulls = _hulls(dest / folder / "collision_vhacd.obj")
    assert len(hulls) >= 1
    lo, hi = surface.bounds
    span = hi - lo
    for hull in hulls:
        assert hull.is_watertight and hull.volume > 0
        assert hull.volume == pytest.approx(hull.convex_hull.volume, rel=1e-3)  # convex
        assert np.all(hull.vertices >= lo - 0.05 * span) and np.all(
            hull.vertices <= hi + 0.05 * span
        )
    total = sum(h.volume for h in hulls)
    assert 0.5 * surface.convex_hull.volume < total < 1.5 * surface.convex_hull.volume
    assert not any(p.name.startswith(".download-") for p in dest.iterdir())


def _hulls(path: Path) -> list[trimesh.Trimesh]:
    """Split an OBJ of `o` blocks (global vertex indices) into meshes."""
    verts: list[list[float]] = []
    blocks: list[list[list[int]]] = []
    for line in path.read_text().splitlines():
        if line.startswith("o "):
            blocks.append([])
        elif line.startswith("v "):
            verts.append([float(x) for x in line.split()[1:4]])
        elif line.startswith("f "):
            blocks[-1].append([int(t.split("/")[0]) - 1 for t in line.split()[1:4]])
    v = np.asarray(verts)
    out = []
    for faces in blocks:
        f = np.asarray(faces)
        used = np.unique(f)
        remap = np.full(len(v), -1)
        remap[used] = np.arange(len(used))
        out.append(trimesh.Trimesh(v[used], remap[f], process=True))
    return out


def test_ycb_tampered_member_keeps_nothing(ycb_site, tmp_path):
    site, _, man = ycb_site
    _tgz(site / f"{OBJ}_google_16k.tgz", {f"{OBJ}/google_16k/textured.obj": b"v 0 0 0\n"})
    dest = tmp_path / "dest"
    with pytest.raises(SeededGraspError, match="checksum mismatch for objects/ycb/018_plum"):
        dl.download(dest, only=[f"objects/ycb/{OBJ}"], manifest=man, progress=False)
    assert files_under(dest) == set()


def test_ycb_archive_without_member_is_clear(ycb_site, tmp_path):
    site, _, man = ycb_site
    _tgz(site / f"{OBJ}_google_16k.tgz", {f"{OBJ}/google_16k/other.obj": b"v 0 0 0\n"})
    dest = tmp_path / "dest"
    with pytest.raises(SeededGraspError, match="has no file 018_plum/google_16k/textured.obj"):
        dl.download(dest, only=[f"objects/ycb/{OBJ}"], manifest=man, progress=False)
    assert files_under(dest) == set()
