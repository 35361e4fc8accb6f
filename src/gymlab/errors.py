"""The errors gymlab raises for bad input (missing folders, corrupted files, bad options), in one line.

The CLI prints them as `error: <message>` and exits with status 2, without a traceback.
"""

from __future__ import annotations

from collections.abc import Sequence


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


def did_you_mean(name: str, known: Sequence[str], otherwise: str | None = None) -> str:
    """The end of an "unknown name" message: "; did you mean 'dqn'?" for the nearest of `known`, else
    "; " + `otherwise` (default: "known: a, b, c")."""
    import difflib

    near = difflib.get_close_matches(name, list(known), n=1, cutoff=0.6)
    if near:
        return f"; did you mean {near[0]!r}?"
    return f"; {otherwise if otherwise is not None else 'known: ' + ', '.join(known)}"
