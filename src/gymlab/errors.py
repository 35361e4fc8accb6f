"""The errors gymlab raises for bad input (missing folders, corrupted files, bad options), in one line.

The CLI prints them as `error: <message>` and exits with status 2, without a traceback.
"""

from __future__ import annotations


class GymlabError(Exception):
    """A problem with the user's input or files, reported in one line."""


class ExperimentError(GymlabError):
    """A problem with an experiment's input or its results folder; `str(e)` is one line."""


class TrainingInterrupted(ExperimentError):
    """Training stopped on Ctrl-C after saving every finished chunk; the message says how to resume."""


def first_line(e: BaseException) -> str:
    """The first line of an exception's message, or its type name when it has none."""
    text = str(e).strip()
    return text.splitlines()[0] if text else type(e).__name__
