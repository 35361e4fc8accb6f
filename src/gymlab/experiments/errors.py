"""The experiments layer's errors: GymlabErrors whose message is a single line meant for the user."""

from __future__ import annotations

from gymlab.errors import GymlabError


class ExperimentError(GymlabError):
    """A problem with an experiment's input or its results folder; `str(e)` is one line."""


class TrainingInterrupted(ExperimentError):
    """Training stopped on Ctrl-C after saving every finished chunk; the message says how to resume."""


def first_line(e: BaseException) -> str:
    """The first line of an exception's message, or its type name when it has none."""
    text = str(e).strip()
    return text.splitlines()[0] if text else type(e).__name__
