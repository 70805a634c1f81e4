"""The one exception type for user mistakes: the CLI prints it as one line and exits 2."""


class SeededGraspError(Exception):
    """A problem the user can fix (bad input, missing file, unknown name).

    The message says what is wrong and how to fix it; the CLI prints it without a traceback.
    """


def check(condition: bool, message: str) -> None:
    """Raise :class:`SeededGraspError` with ``message`` unless ``condition`` holds."""
    if not condition:
        raise SeededGraspError(message)
