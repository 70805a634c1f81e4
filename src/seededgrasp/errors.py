"""The one exception type for user mistakes: the CLI prints it as one line and exits 2."""


class SeededGraspError(Exception):
    """A problem the user can fix (bad input, missing file, unknown name).

    The message says what is wrong and how to fix it; the CLI prints it without a traceback.
    """


def check(condition: bool, message: str) -> None:
    """Raise :class:`SeededGraspError` with ``message`` unless ``condition`` holds."""
    if not condition:
        raise SeededGraspError(message)


def missing_path(path: object, want: str = "file") -> str:
    """Why ``path`` is not the ``want`` (``"file"`` or ``"folder"``) asked for, in words.

    ``"is a folder, not a file"`` / ``"is a file, not a folder"`` / ``"does not exist"`` /
    ``"lies under a file, not a folder"``: so a message never calls an existing folder
    missing.
    """
    import os
    from pathlib import Path

    p = Path(os.fspath(path))
    if p.is_dir():
        return "is a folder, not a file" if want == "file" else "is a folder"
    if p.exists():
        return "is a file, not a folder" if want == "folder" else "is not a regular file"
    for parent in p.parents:
        if parent.exists():
            if not parent.is_dir():
                return f"does not exist ({parent} is a file, not a folder)"
            break
    return "does not exist"
