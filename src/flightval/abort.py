"""Stopping a run on SIGINT / SIGTERM: a dedicated exception raised in the main thread.

``install_abort_handlers()`` (called by ``flightval run`` before any work) makes SIGINT and
SIGTERM raise :class:`RunAborted` in the main thread at the next Python bytecode. The exception
derives from ``BaseException``, so no ``except Exception`` on the way swallows it; the stages
that own resources (the Monte Carlo pool, MCAP writers, the JIT compiler process) clean up on
their way out and ``run_scenario`` writes ``results.json`` marked ``"aborted": "SIGINT"`` (or
``"SIGTERM"``).

Why a signal could be lost before: CasADi's shell JIT importer runs the C compiler through
``system()``, which ignores SIGINT in the calling process while the compiler runs (POSIX), so a
SIGINT sent to the process was discarded, and a terminal Ctrl-C (which also kills the compiler)
came back as a "JIT compilation failed" ``RuntimeError`` that the loop treated as a reason to
fall back to CasADi's virtual machine. ``flightval.simulate.casadi_loop`` now runs the compiler
as a child process it waits for in Python (interruptible, killed on abort).

Only the first signal raises; a second one while the run is stopping is reported and ignored
(the clean-up is bounded in time); a third one exits at once (``os._exit``) with the status.
"""

from __future__ import annotations

import contextlib
import os
import signal
import sys
import threading
from collections.abc import Callable, Iterator

#: Exit status of a run stopped by each signal (128 + signal number, as a shell reports it).
EXIT_CODES: dict[str, int] = {"SIGINT": 128 + signal.SIGINT, "SIGTERM": 128 + signal.SIGTERM}
HANDLED_SIGNALS: tuple[signal.Signals, ...] = (signal.SIGINT, signal.SIGTERM)


class RunAborted(BaseException):
    """The run was stopped by a signal; ``signal_name`` is 'SIGINT' or 'SIGTERM'.

    Attributes set on the way out (when known): ``results`` (the aborted results.json payload),
    ``run_dir``, ``monte_carlo`` (records of the Monte Carlo runs that finished).
    """

    def __init__(self, signal_name: str) -> None:
        super().__init__(signal_name)
        self.signal_name = signal_name
        self.results: dict | None = None
        self.run_dir = None
        self.monte_carlo: dict | None = None

    @property
    def exit_code(self) -> int:
        return EXIT_CODES.get(self.signal_name, 128 + int(getattr(signal, self.signal_name, 0)))

    def __str__(self) -> str:
        return self.signal_name


def abort_signal_name(exc: BaseException) -> str | None:
    """The signal behind an exception: RunAborted's, 'SIGINT' for a KeyboardInterrupt (Python's
    default SIGINT handler), else None."""
    if isinstance(exc, RunAborted):
        return exc.signal_name
    if isinstance(exc, KeyboardInterrupt):
        return "SIGINT"
    return None


_STATE: dict = {"received": None, "count": 0, "busy": False, "stopping": False}


def abort_requested() -> str | None:
    """The first signal received since the handlers were installed (None: none)."""
    return _STATE["received"]


def raise_if_aborted() -> None:
    """Raise :class:`RunAborted` when a signal was received but the run is not stopping yet.

    A handler's exception is lost when the signal lands while Python runs a weakref callback or
    a ``__del__`` ("Exception ignored in ..."): the run's loops call this at every step of
    progress, so such a signal still stops the run at the next one.
    """
    name = _STATE["received"]
    if name is not None and not _STATE["stopping"]:
        raise RunAborted(name)


def mark_stopping() -> None:
    """The run is stopping (its clean-up runs): further signals no longer raise."""
    _STATE["stopping"] = True


def _handler(signum: int, frame) -> None:
    name = signal.Signals(signum).name
    _STATE["count"] += 1
    if _STATE["received"] is None:
        _STATE["received"] = name
    if not _STATE["stopping"]:
        raise RunAborted(_STATE["received"])
    code = EXIT_CODES.get(_STATE["received"], 128 + signum)
    if _STATE["count"] >= 3:
        os._exit(code)
    try:
        os.write(2, f"flightval: {name} received, already stopping (again to force)\n".encode())
    except OSError:
        pass


def install_abort_handlers() -> Callable[[], None]:
    """Make SIGINT and SIGTERM raise :class:`RunAborted` in this (main) thread.

    Returns a function that restores the previous handlers. Outside the main thread (where
    Python cannot set handlers) nothing is changed.
    """
    if threading.current_thread() is not threading.main_thread():
        return lambda: None
    _STATE["received"], _STATE["count"], _STATE["stopping"] = None, 0, False
    previous = {s: signal.signal(s, _handler) for s in HANDLED_SIGNALS}

    def restore() -> None:
        for s, h in previous.items():
            signal.signal(s, h if h is not None else signal.SIG_DFL)

    return restore


def handlers_installed() -> bool:
    """Whether SIGINT and SIGTERM are (still) handled by :func:`install_abort_handlers`."""
    return all(signal.getsignal(s) is _handler for s in HANDLED_SIGNALS)


def _worker_handler(signum: int, frame) -> None:
    name = signal.Signals(signum).name
    if _STATE["received"] is None:
        _STATE["received"] = name
    if _STATE["busy"] and _STATE["count"] == 0:
        _STATE["count"] += 1
        raise RunAborted(name)
    if not _STATE["busy"]:  # idle (waiting for work): leave quietly
        raise SystemExit(128 + signum)


@contextlib.contextmanager
def worker_busy() -> Iterator[None]:
    """Context of a worker's unit of work: a SIGTERM inside raises RunAborted (a log being
    written is finished on the way out); outside, the idle worker exits quietly."""
    was = _STATE["busy"]
    _STATE["busy"] = True
    try:
        yield
    finally:
        _STATE["busy"] = was


def install_worker_handlers() -> None:
    """In a worker process of a pool: ignore SIGINT (a terminal Ctrl-C reaches the whole
    process group; the parent decides and stops the workers) and handle SIGTERM, which the
    parent sends to stop a worker: RunAborted inside :class:`worker_busy` (so that a log being
    written is finished), a quiet exit (status 143) when idle."""
    if threading.current_thread() is not threading.main_thread():
        return
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    _STATE["received"], _STATE["count"], _STATE["busy"] = None, 0, False
    signal.signal(signal.SIGTERM, _worker_handler)


def note(text: str) -> None:
    """One line on stderr (never stdout: ``--json`` keeps stdout for the JSON object)."""
    try:
        sys.stderr.write(f"flightval: {text}\n")
        sys.stderr.flush()
    except (OSError, ValueError):
        pass
