"""The one error type gymlab raises for bad input (missing folders, corrupted files, bad options).

The CLI prints it as `error: <message>` and exits non-zero, without a traceback.
"""

from __future__ import annotations


class GymlabError(Exception):
    """A problem with the user's input or files, reported in one line."""
