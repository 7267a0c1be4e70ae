"""Where schedule tasks run: in this process (:class:`Serial`) or in a spawn process pool
(:func:`make_executor`) whose workers build the model backends once."""

from __future__ import annotations

import multiprocessing
from collections.abc import Callable, Iterable
from concurrent.futures import Executor, Future, ProcessPoolExecutor
from typing import Any

from flightval.schedule.nodes import init_worker

__all__ = ["Serial", "make_executor"]


class Serial:
    """In-process stand-in for an executor (workers=1): ``submit`` runs the task at once."""

    def submit(self, fn: Callable[..., Any], *args: Any) -> Future:
        """Run ``fn(*args)`` now; its result (or exception) is in the returned future."""
        fut: Future = Future()
        try:
            fut.set_result(fn(*args))
        except Exception as exc:  # re-raised by fut.result(), as an executor would
            fut.set_exception(exc)
        return fut


def make_executor(
    workers: int, aircraft: str = "f16", models: Iterable[str] = ("casadi",)
) -> Executor:
    """A spawn ``ProcessPoolExecutor`` whose workers build the model backends once.

    Parameters
    ----------
    workers : number of worker processes
    aircraft : bundled aircraft name or folder
    models : model backends each worker builds at start ('casadi', 'jsbsim')
    """
    ctx = multiprocessing.get_context("spawn")
    return ProcessPoolExecutor(
        max_workers=int(workers),
        mp_context=ctx,
        initializer=init_worker,
        initargs=(aircraft, tuple(models)),
    )
