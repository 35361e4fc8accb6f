"""What the runner shows while it trains: status lines and a progress bar, through rich.

rich draws in a terminal (on stderr) and, in Jupyter, as a live output cell (with ipywidgets, the
`notebook` extra; without it rich warns and prints the final state).
"""

from __future__ import annotations

import contextlib


class Say:
    """Status lines on stderr unless quiet."""

    def __init__(self, quiet: bool):
        self.quiet = quiet

    def __call__(self, message: str) -> None:
        if not self.quiet:
            from rich.console import Console

            Console(stderr=True, highlight=False).print(message, markup=False, soft_wrap=True)


@contextlib.contextmanager
def progress_bar(enabled: bool, title: str, total: int, completed: int):
    """A rich progress bar on stderr counting the episodes (of every run at once) with ETA; yields advance(k)."""
    if not enabled:
        yield lambda k: None
        return
    from rich.console import Console
    from rich.progress import (
        BarColumn,
        MofNCompleteColumn,
        Progress,
        TextColumn,
        TimeElapsedColumn,
        TimeRemainingColumn,
    )

    columns = (TextColumn("{task.description}"), BarColumn(), MofNCompleteColumn(), TextColumn("episodes"),
               TimeElapsedColumn(), TextColumn("ETA"), TimeRemainingColumn())
    with Progress(*columns, console=Console(stderr=True), transient=False) as bar:
        task = bar.add_task(title, total=total, completed=completed)
        yield lambda k: bar.advance(task, k)
