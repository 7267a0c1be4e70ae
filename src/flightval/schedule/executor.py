"""Where schedule tasks run: in this process (:class:`Serial`), in a spawn process pool
(:func:`make_executor`) whose workers build the model backends once, or on a Dask cluster
(:func:`schedule_executor` with a scheduler address): the one executor choice of
:mod:`flightval.executors`, shared with the Monte Carlo sweeps."""

from __future__ import annotations

from collections.abc import Callable, Iterable, Iterator
from concurrent.futures import Executor, Future
from contextlib import contextmanager
from typing import Any

from flightval.executors import ExecutorChoice, open_executor, process_pool
from flightval.schedule.nodes import init_worker

__all__ = ["Serial", "make_executor", "schedule_executor"]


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
    """A spawn ``ProcessPoolExecutor`` whose workers run one BLAS thread each and build the
    model backends once (``flightval.executors.process_pool``); the caller shuts it down.

    Parameters
    ----------
    workers : number of worker processes [-]
    aircraft : bundled aircraft name or folder
    models : model backends each worker builds at start ('casadi', 'jsbsim')
    """
    return process_pool(int(workers), init_worker, (aircraft, tuple(models)))


@contextmanager
def schedule_executor(
    workers: int = 1,
    scheduler: str | None = None,
    aircraft: str = "f16",
    models: Iterable[str] = ("casadi",),
) -> Iterator[ExecutorChoice]:
    """The executor of ``--workers N`` / ``--scheduler ADDRESS`` for schedule tasks, closed on
    exit (``flightval.executors.open_executor``; ``choice.executor`` is None for workers=1).

    Parameters
    ----------
    workers : local worker processes [-] (1: in this process; ignored with a scheduler)
    scheduler : Dask scheduler address (e.g. 'tcp://127.0.0.1:8786'), or None
    aircraft : bundled aircraft name or folder the local workers build
    models : model backends each local worker builds at start ('casadi', 'jsbsim'); Dask
        workers build them on first use
    """
    with open_executor(workers, scheduler, init_worker, (aircraft, tuple(models))) as choice:
        yield choice
