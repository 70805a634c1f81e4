"""``seededgrasp assets download|verify|ensure|where``: fetch, check and locate the assets."""

from __future__ import annotations

from pathlib import Path

from seededgrasp.assets import download as dl
from seededgrasp.assets import manifest as mf
from seededgrasp.assets.location import ENV_VAR, cache_dir, candidates, find_root
from seededgrasp.assets.location import root as resolve_root


def download(
    dest: Path | None = None,
    base_url: str | None = None,
    only: tuple[str, ...] = (),
    no_progress: bool = False,
) -> None:
    """Download the gripper and YCB assets into the user cache (or --dest), verifying SHA-256.

    Args:
        dest: Folder to fill (default: the per-user cache).
        base_url: Mirror serving the asset tree in the same layout (default: $SEEDEDGRASP_ASSETS_URL;
            without one, files come from GitHub and the YCB site).
        only: Restrict to paths matching these globs or folder prefixes (e.g. 'grippers/*').
        no_progress: Do not show progress bars.
    """
    report = dl.download(dest, base_url=base_url, only=only, progress=not no_progress)
    print(f"assets: {report.summary()}")
    result = mf.verify(report.dest, only=only)
    print(f"verify: {result.summary()}")
    result.raise_for_problems()


def verify(root: Path | None = None, only: tuple[str, ...] = ()) -> None:
    """Check an asset root against the manifest: missing files, wrong size or SHA-256.

    Args:
        root: Asset root to check (default: the resolved one, see `seededgrasp assets where`).
        only: Restrict to paths matching these globs or folder prefixes.
    """
    result = mf.verify(root if root is not None else resolve_root(), only=only)
    print(result.summary())
    for path in result.problems[:20]:
        print(f"  problem: {path}")
    if len(result.problems) > 20:
        print(f"  ... and {len(result.problems) - 20} more")
    result.raise_for_problems()


def ensure(only: tuple[str, ...] = (), base_url: str | None = None) -> None:
    """Print the asset root if one is found; otherwise download into the user cache.

    A root beside the project or named by $SEEDEDGRASP_ASSETS is used as it is. The user
    cache is completed (files already verified are skipped), and so is a $SEEDEDGRASP_ASSETS
    folder without grippers/.

    Args:
        only: Download only paths matching these globs or folder prefixes.
        base_url: Mirror to download from (default: $SEEDEDGRASP_ASSETS_URL).
    """
    found, rule = resolve()
    if found is not None and rule not in (CACHE_RULE, EMPTY_ENV_RULE):
        print(found)
        return
    target = found if found is not None else cache_dir()
    report = dl.download(target, base_url=base_url, only=only)
    print(f"assets: {report.summary()}")
    mf.verify(target, only=only).raise_for_problems()
    print(target)


CACHE_RULE = "user cache"
EMPTY_ENV_RULE = f"${ENV_VAR} (no grippers/ yet)"


def resolve() -> tuple[Path | None, str]:
    """The asset root and the rule that gave it (an env folder without grippers/ included)."""
    for rule, path in candidates():
        has = (path / "grippers").is_dir()
        if rule.startswith("$"):
            return path.resolve(), (rule if has else EMPTY_ENV_RULE)
        if has:
            return path.resolve(), rule
    return None, "none"


def where() -> None:
    """Print the resolved asset root and every place looked at, in order; exits 2 (after
    the list) when there is no usable root, as every command that needs one would."""
    found = find_root()
    usable = found is not None and found.is_dir()
    print(f"asset root: {found if usable else 'none usable'}")
    print("looked at, in order:")
    marked = False
    for rule, path in candidates():
        state = (
            "has grippers/"
            if (path / "grippers").is_dir()
            else ("exists, no grippers/" if path.is_dir() else "missing")
        )
        chosen = not marked and found is not None and path.expanduser().resolve() == found
        marked = marked or chosen
        mark = "*" if chosen else " "
        print(f" {mark} {rule}: {path} ({state})")
    mirror = dl.mirror_url()
    print(f"download mirror (${dl.URL_ENV}): {mirror or 'not set; GitHub + YCB site'}")
    print(f"user cache: {cache_dir()}")
    if not usable:
        resolve_root()  # the one-line error those commands give


COMMANDS = {"download": download, "verify": verify, "ensure": ensure, "where": where}
