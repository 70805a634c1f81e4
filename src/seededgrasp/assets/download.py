"""Fill an asset root from the published sources (or a mirror), checking every file's SHA-256.

pooch does the HTTP work: it streams into a temporary file beside the target, checks the known
hash and only then renames, so a mismatch or a broken connection leaves nothing under a final
name. Files already present with the right hash are skipped, so a rerun resumes.
"""

from __future__ import annotations

import contextlib
import dataclasses
import os
import re
import tarfile
import tempfile
from collections.abc import Iterator, Sequence
from pathlib import Path
from urllib.parse import quote

import pooch
from tqdm.auto import tqdm

from seededgrasp.assets import manifest as mf
from seededgrasp.assets.location import cache_dir
from seededgrasp.errors import SeededGraspError
from seededgrasp.io import sha256_file, write_bytes, write_text

URL_ENV = "SEEDEDGRASP_ASSETS_URL"
TIMEOUT_S = 60.0
CHUNK = 1 << 16


@dataclasses.dataclass
class DownloadReport:
    """What a download run did, by relative path."""

    dest: Path
    fetched: list[str] = dataclasses.field(default_factory=list)
    skipped: list[str] = dataclasses.field(default_factory=list)
    derived: list[str] = dataclasses.field(default_factory=list)

    def summary(self) -> str:
        return (
            f"{self.dest}: {len(self.fetched)} fetched, {len(self.derived)} derived locally, "
            f"{len(self.skipped)} already present"
        )


def mirror_url(base_url: str | None = None) -> str | None:
    """The mirror to use: ``base_url`` if given, else ``$SEEDEDGRASP_ASSETS_URL``, else None."""
    url = base_url or os.environ.get(URL_ENV) or None
    return url.rstrip("/") if url else None


def download(
    dest: str | os.PathLike[str] | None = None,
    *,
    base_url: str | None = None,
    only: Sequence[str] = (),
    manifest: mf.Manifest | None = None,
    progress: bool = True,
    timeout: float = TIMEOUT_S,
) -> DownloadReport:
    """Download the manifest's files (or those matching ``only``) into ``dest``.

    With a mirror (``base_url`` or ``$SEEDEDGRASP_ASSETS_URL``) every file comes from
    ``<mirror>/<path>``; without one each comes from its published source, the YCB catalog
    from this package and ``collision_vhacd.obj`` is computed locally (V-HACD).
    """
    man = manifest or mf.load()
    dest = Path(dest) if dest is not None else cache_dir()
    mirror = mirror_url(base_url)
    entries = man.select(only)
    if mirror is None:
        entries = _with_derivation_sources(entries, man)
    dest.mkdir(parents=True, exist_ok=True)
    report = DownloadReport(dest)
    todo = []
    for e in entries:
        if _present(dest / e.path, e):
            report.skipped.append(e.path)
        else:
            (dest / e.path).unlink(missing_ok=True)  # a wrong copy never stays under the name
            todo.append(e)
    fetcher = _Fetcher(dest, timeout)
    bar = tqdm(
        total=sum(e.size for e in todo),
        unit="B",
        unit_scale=True,
        desc="assets",
        disable=not progress or not todo,
        leave=False,
    )
    with bar:
        if mirror is not None:
            for e in todo:
                fetcher.url(f"{mirror}/{quote(e.path)}", e)
                _done(report.fetched, e, bar)
        else:
            _fetch_published(fetcher, todo, report, bar, progress)
    _usual_mode(dest, [*report.fetched, *report.derived])
    return report


def _usual_mode(dest: Path, rels: list[str]) -> None:
    """Temp files are created 0600; give the installed files the umask's usual mode."""
    umask = os.umask(0)
    os.umask(umask)
    for rel in rels:
        (dest / rel).chmod(0o666 & ~umask)


def _present(path: Path, e: mf.Entry) -> bool:
    if not path.is_file():
        return False
    if e.kind == "derived":  # computed locally: any non-empty result counts
        return path.stat().st_size > 0
    return path.stat().st_size == e.size and sha256_file(path) == e.sha256


def _with_derivation_sources(entries: list[mf.Entry], man: mf.Manifest) -> list[mf.Entry]:
    """Add the files that selected derived entries are computed from."""
    chosen = {e.path for e in entries}
    index = man.by_path()
    extra = [
        index[e.source["from"]]
        for e in entries
        if e.kind == "derived" and e.source["from"] not in chosen
    ]
    return sorted({e.path: e for e in [*entries, *extra]}.values(), key=lambda e: e.path)


def _done(bucket: list[str], e: mf.Entry, bar: tqdm) -> None:
    bucket.append(e.path)
    bar.update(e.size)


def _fetch_published(
    fetcher: _Fetcher, todo: list[mf.Entry], report: DownloadReport, bar: tqdm, progress: bool
) -> None:
    archives: dict[str, list[mf.Entry]] = {}
    for e in todo:
        if e.kind == "url":
            fetcher.url(e.source["url"], e)
            _done(report.fetched, e, bar)
        elif e.kind == "packaged":
            data = mf.packaged_bytes(e.source["resource"])
            _check_bytes(data, e, f"package resource seededgrasp.assets/{e.source['resource']}")
            write_bytes(fetcher.dest / e.path, data)
            _done(report.fetched, e, bar)
        elif e.kind == "tgz":
            archives.setdefault(e.source["url"], []).append(e)
    for url, members in archives.items():
        fetcher.tgz(url, members, progress)
        for e in members:
            _done(report.fetched, e, bar)
    for e in todo:  # last: their inputs are in place now
        if e.kind == "derived":
            derive_vhacd(fetcher.dest / e.source["from"], fetcher.dest / e.path)
            _done(report.derived, e, bar)


class _Fetcher:
    """pooch downloads into ``dest`` with errors turned into one-line SeededGraspErrors."""

    def __init__(self, dest: Path, timeout: float) -> None:
        self.dest = dest
        self.timeout = timeout
        pooch.get_logger().setLevel("WARNING")

    def url(self, url: str, e: mf.Entry) -> None:
        target = self.dest / e.path
        self._retrieve(url, f"sha256:{e.sha256}", target, e.path, progressbar=False)

    def tgz(self, url: str, members: list[mf.Entry], progress: bool) -> None:
        with tempfile.TemporaryDirectory(prefix=".download-", dir=self.dest) as tmp:
            archive = Path(tmp) / "archive.tgz"
            known = members[0].source.get("archive_sha256")
            bar = (
                tqdm(unit="B", unit_scale=True, leave=False, desc=Path(url).name)
                if progress
                else False
            )
            self._retrieve(
                url, f"sha256:{known}" if known else None, archive, Path(url).name, progressbar=bar
            )
            try:
                with tarfile.open(archive, "r:gz") as tar:
                    for e in members:
                        data = _read_member(tar, e.source["member"], url)
                        if e.source.get("transform") == mf.STRIP_MTL:
                            data = mf.strip_mtl(data)
                        _check_bytes(data, e, f"{url} member {e.source['member']}")
                        write_bytes(self.dest / e.path, data)
            except (tarfile.TarError, EOFError, OSError) as exc:
                raise SeededGraspError(
                    f"archive {url} is not a readable .tgz ({exc}); nothing from it was kept; "
                    "run the command again or use a mirror (--base-url)"
                ) from exc

    def _retrieve(
        self, url: str, known_hash: str | None, target: Path, label: str, progressbar: object
    ) -> None:
        import requests.exceptions

        downloader = pooch.HTTPDownloader(
            progressbar=progressbar, chunk_size=CHUNK, timeout=self.timeout
        )
        try:
            pooch.retrieve(
                url,
                known_hash,
                fname=target.name,
                path=target.parent,
                downloader=downloader,
                progressbar=False,
            )
        except ValueError as exc:
            got = re.search(r"but got ([0-9a-fA-F]+)", str(exc))
            if not got:
                raise
            raise _mismatch(
                label, url, (known_hash or "").removeprefix("sha256:"), got[1]
            ) from None
        except requests.exceptions.RequestException as exc:
            raise SeededGraspError(
                f"download of {url} failed ({_reason(exc)}); nothing partial was kept under "
                f"{self.dest}; check the connection or the mirror (--base-url) and run the "
                "command again (files already verified are skipped)"
            ) from None


def _read_member(tar: tarfile.TarFile, name: str, url: str) -> bytes:
    try:
        f = tar.extractfile(name)
    except KeyError:
        f = None
    if f is None:
        raise SeededGraspError(
            f"archive {url} has no file {name}; the published archive changed: use a mirror "
            "(--base-url) or update the manifest"
        )
    with contextlib.closing(f):
        return f.read()


def _check_bytes(data: bytes, e: mf.Entry, where: str) -> None:
    got = mf.sha256_bytes(data)
    if got != e.sha256:
        raise _mismatch(e.path, where, e.sha256, got)


def _mismatch(path: str, where: str, expected: str, got: str) -> SeededGraspError:
    return SeededGraspError(
        f"checksum mismatch for {path} from {where}: expected sha256 {expected}, got {got}; "
        "the file was not kept; the source no longer matches the pinned copy: run again, use "
        "a mirror with the pinned files (--base-url or $SEEDEDGRASP_ASSETS_URL), or regenerate "
        "the manifest if the change is intended"
    )


def _reason(exc: BaseException) -> str:
    import requests.exceptions as rex

    text = str(exc)
    if isinstance(exc, rex.HTTPError) and exc.response is not None:
        return f"HTTP {exc.response.status_code}"
    if isinstance(exc, rex.Timeout):
        return "timed out"
    if isinstance(exc, rex.ChunkedEncodingError) or "IncompleteRead" in text:
        return "connection closed mid-transfer"
    if "refused" in text.lower():
        return "connection refused"
    if isinstance(exc, rex.ConnectionError):
        return "connection failed"
    return type(exc).__name__


# ---------------------------------------------------------------- derived files


def derive_vhacd(src: Path, out: Path) -> Path:
    """Write a V-HACD convex decomposition of the mesh at ``src`` as one OBJ of ``o`` blocks."""
    import numpy as np
    import trimesh

    if not src.is_file():
        raise SeededGraspError(f"cannot compute {out}: its source mesh {src} is missing")
    mesh = trimesh.load(src, force="mesh")
    try:
        parts = trimesh.decomposition.convex_decomposition(mesh)
    except ImportError as exc:
        raise SeededGraspError(
            f"computing {out} needs the vhacdx package: pip install vhacdx "
            "(or fetch the reference copy from a mirror with --base-url)"
        ) from exc
    if isinstance(parts, dict) or hasattr(parts, "vertices"):
        parts = [parts]
    lines = [f"# convex decomposition of {src.name}: {len(parts)} hulls, {mf.VHACD_TOOL}"]
    offset = 1
    for i, part in enumerate(_iter_parts(parts)):
        verts, faces = part
        lines.append(f"o convex_{i}")
        lines += [f"v {x:.6f} {y:.6f} {z:.6f}" for x, y, z in verts]
        lines += [f"f {a} {b} {c}" for a, b, c in (np.asarray(faces) + offset).tolist()]
        offset += len(verts)
    return write_text(out, "\n".join(lines) + "\n")


def _iter_parts(parts: object) -> Iterator[tuple[object, object]]:
    import numpy as np

    for part in parts:  # type: ignore[attr-defined]
        if isinstance(part, dict):
            yield np.asarray(part["vertices"]), np.asarray(part["faces"])
        else:
            yield np.asarray(part.vertices), np.asarray(part.faces)
