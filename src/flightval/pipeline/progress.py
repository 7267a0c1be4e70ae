"""Progress of a run on stderr (rich bars), and the abort check between steps."""

from __future__ import annotations

import sys
from collections.abc import Callable

__all__ = ["RunProgress"]


class RunProgress:
    """Progress on stderr: a rich bar per stage (quiet when disabled)."""

    def __init__(self, enabled: bool) -> None:
        self.enabled = enabled
        self._progress = None
        if enabled:
            from rich.console import Console
            from rich.progress import BarColumn, MofNCompleteColumn, Progress, TimeElapsedColumn

            self._progress = Progress(
                "[progress.description]{task.description}",
                BarColumn(),
                MofNCompleteColumn(),
                TimeElapsedColumn(),
                console=Console(stderr=True),
                transient=False,
            )

    def __enter__(self) -> RunProgress:
        if self._progress is not None:
            self._progress.__enter__()
        return self

    def __exit__(self, *exc) -> None:
        if self._progress is not None:
            self._progress.__exit__(*exc)

    def stage(self, name: str, total: int) -> Callable[[], None]:
        """A progress stage; its step function also stops the run when a signal came whose
        exception was lost (``flightval.abort.raise_if_aborted``)."""
        from flightval.abort import raise_if_aborted

        raise_if_aborted()
        if self._progress is None:
            return raise_if_aborted
        progress = self._progress
        task = progress.add_task(name, total=max(total, 1))
        if total == 0:
            progress.update(task, completed=1)

        def step() -> None:
            progress.advance(task)
            raise_if_aborted()

        return step

    def say(self, text: str) -> None:
        if self._progress is not None:
            self._progress.console.print(text)

    def warn(self, text: str) -> None:
        """A warning on stderr, shown with or without progress bars."""
        if self._progress is not None:
            self._progress.console.print(f"warning: {text}", markup=False)
        else:
            print(f"flightval: warning: {text}", file=sys.stderr)
