"""Where parallel work runs: one choice of ``concurrent.futures.Executor`` for every stage.

The schedule (design at the envelope nodes, neighbour pair checks, model-form checks) and the
Monte Carlo sweeps send their tasks to the same kinds of executor:

* ``workers=1`` and no scheduler: nothing is made (``None``); the caller runs the tasks in
  its own process;
* ``workers=N > 1``: a ``ProcessPoolExecutor`` with the 'spawn' context (:func:`process_pool`);
  each worker process first limits the BLAS / OpenMP thread pools to one thread
  (:func:`limit_blas_threads`: the tasks are small-matrix work, and N processes each running a
  multi-threaded OpenBLAS oversubscribe the cores), then runs the caller's initializer, which
  builds the model backends once in the worker session
  (``flightval.models.session.worker_session``). Tasks run in the calling process run under
  :func:`blas_threads` (1) likewise, so that results do not depend on where a task ran;
* ``scheduler='tcp://HOST:PORT'``: a Dask cluster, ``distributed.Client(address)
  .get_executor()`` (:func:`dask_client`). Dask workers build their backends on first use in
  their own worker session (the same lazily made per-process session) and start with one BLAS
  thread already (Dask's nanny sets ``OMP_NUM_THREADS`` / ``OPENBLAS_NUM_THREADS`` /
  ``MKL_NUM_THREADS`` = 1, config ``distributed.nanny.pre-spawn-environ``).

:func:`open_executor` makes that choice and closes what it made. A bad scheduler address is
refused before any work (:func:`check_scheduler_address`, ``InputError``: exit status 2 in the
CLI).
"""

from __future__ import annotations

import ctypes
import multiprocessing
import os
import re
from collections.abc import Callable, Iterator
from concurrent.futures import Executor, ProcessPoolExecutor
from contextlib import contextmanager
from dataclasses import dataclass
from typing import Any

from flightval.errors import InputError

__all__ = [
    "BLAS_THREAD_VARIABLES",
    "ExecutorChoice",
    "blas_threads",
    "check_scheduler_address",
    "dask_client",
    "init_process",
    "limit_blas_threads",
    "open_executor",
    "process_pool",
    "scheduler_host_port",
]

#: Environment variables read by OpenBLAS, MKL, OpenMP (and numexpr) when they load.
BLAS_THREAD_VARIABLES = (
    "OMP_NUM_THREADS",
    "OPENBLAS_NUM_THREADS",
    "MKL_NUM_THREADS",
    "NUMEXPR_NUM_THREADS",
)

#: (setter, getter) of the thread count in the BLAS builds numpy and scipy ship (OpenBLAS, its
#: scipy-openblas builds with their symbol suffixes, MKL).
_BLAS_SYMBOLS = (
    ("scipy_openblas_set_num_threads64_", "scipy_openblas_get_num_threads64_"),
    ("scipy_openblas_set_num_threads", "scipy_openblas_get_num_threads"),
    ("openblas_set_num_threads64_", "openblas_get_num_threads64_"),
    ("openblas_set_num_threads", "openblas_get_num_threads"),
    ("MKL_Set_Num_Threads", "MKL_Get_Max_Threads"),
)

_ALLOWED_SCHEDULER = (
    "the address of a running Dask scheduler, tcp://HOST:PORT (the 'dask scheduler' command "
    "prints it), or no --scheduler for local worker processes"
)


def limit_blas_threads(n: int = 1) -> int:
    """Limit this process's BLAS / OpenMP thread pools to ``n`` threads, for its lifetime (a
    worker process: its initializer calls this).

    Sets the variables of :data:`BLAS_THREAD_VARIABLES` (for libraries loaded later) and the
    thread count of every BLAS library already loaded (:func:`_loaded_blas`).

    Parameters
    ----------
    n : threads per pool [-]

    Returns
    -------
    int
        The number of loaded libraries whose thread count was set.
    """
    for var in BLAS_THREAD_VARIABLES:
        os.environ[var] = str(int(n))
    libs = _loaded_blas()
    for lib, setter, _ in libs:
        getattr(lib, setter)(ctypes.c_int(int(n)))
    return len(libs)


@contextmanager
def blas_threads(n: int = 1) -> Iterator[None]:
    """The loaded BLAS libraries limited to ``n`` threads for the block, their own counts back
    afterwards.

    Tasks run in this process (``workers=1``) run under ``blas_threads(1)``, as they do in a
    worker process: a multi-threaded BLAS splits some products differently, which moves results
    at the 1e-13 level, and results must not depend on where a task ran.

    Parameters
    ----------
    n : threads per library [-]
    """
    saved = []
    for lib, setter, getter in _loaded_blas():
        saved.append((lib, setter, int(getattr(lib, getter)())))
        getattr(lib, setter)(ctypes.c_int(int(n)))
    try:
        yield
    finally:
        for lib, setter, count in saved:
            getattr(lib, setter)(ctypes.c_int(count))


def _loaded_blas() -> list[tuple[ctypes.CDLL, str, str]]:
    """The BLAS libraries mapped into this process (Linux ``/proc/self/maps``; [] elsewhere),
    with the names of their thread-count setter and getter."""
    try:
        with open("/proc/self/maps", encoding="utf-8", errors="replace") as fh:
            text = fh.read()
    except OSError:
        return []
    found = re.findall(r"(/\S*(?:openblas|mkl_rt)\S*\.so[.\d]*)\s*$", text, flags=re.M)
    out = []
    for path in sorted(set(found)):
        try:
            lib = ctypes.CDLL(path)
        except OSError:
            continue
        for setter, getter in _BLAS_SYMBOLS:
            if hasattr(lib, setter) and hasattr(lib, getter):
                out.append((lib, setter, getter))
                break
    return out


def init_process(
    initializer: Callable[..., Any] | None = None, initargs: tuple[Any, ...] = ()
) -> None:
    """Initializer of every local worker process: one BLAS thread, then ``initializer``."""
    limit_blas_threads(1)
    if initializer is not None:
        initializer(*initargs)


def process_pool(
    workers: int,
    initializer: Callable[..., Any] | None = None,
    initargs: tuple[Any, ...] = (),
) -> ProcessPoolExecutor:
    """A spawn ``ProcessPoolExecutor`` whose workers run with one BLAS thread each.

    Parameters
    ----------
    workers : worker processes [-], at least 1
    initializer : called once in each worker process after the BLAS limit (e.g. to build the
        model backends in the worker session); an importable module-level function
    initargs : its arguments (picklable)
    """
    if int(workers) < 1:
        raise InputError(f"--workers {workers}: allowed an integer >= 1")
    return ProcessPoolExecutor(
        max_workers=int(workers),
        mp_context=multiprocessing.get_context("spawn"),
        initializer=init_process,
        initargs=(initializer, tuple(initargs)),
    )


def scheduler_host_port(address: str) -> tuple[str, int] | None:
    """(host, port) of a ``tcp://`` or ``tls://`` scheduler address (a bare ``HOST:PORT`` is
    taken as tcp), or None for another scheme (e.g. ``inproc://``), checked by the client.

    Raises
    ------
    InputError
        ``--scheduler ADDRESS: not a HOST:PORT address`` for a malformed tcp/tls address.
    """
    from urllib.parse import urlsplit

    text = address.strip()
    parts = urlsplit(text if "://" in text else f"tcp://{text}")
    if parts.scheme not in ("tcp", "tls"):
        return None
    try:
        host, port = parts.hostname, parts.port
    except ValueError:
        host, port = None, None
    if not host or port is None:
        raise InputError(
            f"--scheduler {address!r}: not a HOST:PORT address; allowed: {_ALLOWED_SCHEDULER}"
        )
    return host, port


def check_scheduler_address(address: str, timeout_s: float = 5.0) -> None:
    """Contact the Dask scheduler at ``address`` before any work: a TCP connect, then a
    ``distributed.Client`` handshake, each within ``timeout_s`` [s], then closed.

    Raises
    ------
    InputError
        ``--scheduler ADDRESS: ...`` (with the allowed values) when the address is malformed,
        nothing answers there, or the ``distributed`` package is missing.
    """
    hp = scheduler_host_port(address)
    if hp is not None:
        import socket

        try:
            socket.create_connection(hp, timeout=timeout_s).close()
        except OSError as exc:
            raise InputError(
                f"--scheduler {address!r}: cannot reach {hp[0]}:{hp[1]} within {timeout_s:g} s "
                f"({exc}); allowed: {_ALLOWED_SCHEDULER}"
            ) from None
    try:
        dask_client(address, timeout_s).close()
    except InputError:
        raise
    except Exception as exc:  # any failure to connect is a bad address
        raise InputError(
            f"--scheduler {address!r}: no Dask scheduler answered within {timeout_s:g} s "
            f"({type(exc).__name__}: {str(exc)[:100]}); allowed: {_ALLOWED_SCHEDULER}"
        ) from None


def dask_client(address: str, timeout_s: float | None = None) -> Any:
    """A ``distributed.Client`` connected to the scheduler at ``address`` (the caller closes it).

    Parameters
    ----------
    address : scheduler address, e.g. 'tcp://127.0.0.1:8786'
    timeout_s : connection timeout [s] (None: Dask's default)

    Raises
    ------
    InputError
        When the ``distributed`` package is not installed.
    """
    try:
        from distributed import Client
    except ImportError:
        raise InputError(
            f"--scheduler {address!r}: needs the 'distributed' package (pip install distributed)"
            f"; allowed: {_ALLOWED_SCHEDULER}"
        ) from None
    text = address.strip()
    if timeout_s is None:
        return Client(text)
    return Client(text, timeout=timeout_s)


@dataclass(frozen=True)
class ExecutorChoice:
    """The executor :func:`open_executor` chose.

    Attributes
    ----------
    executor : the executor, or None to run the tasks in this process
    kind : 'in process', 'process pool (spawn)' or 'dask <address>'
    n_workers : worker processes (Dask: workers of the cluster when it was contacted) [-]
    client : the ``distributed.Client`` of a Dask executor, else None
    """

    executor: Executor | None
    kind: str
    n_workers: int
    client: Any = None


@contextmanager
def open_executor(
    workers: int = 1,
    scheduler: str | None = None,
    initializer: Callable[..., Any] | None = None,
    initargs: tuple[Any, ...] = (),
) -> Iterator[ExecutorChoice]:
    """The executor for ``--workers`` / ``--scheduler``, shut down (or disconnected) on exit.

    Parameters
    ----------
    workers : local worker processes [-] (1: none, the tasks run in this process); not used
        with a scheduler
    scheduler : Dask scheduler address, or None for local processes
    initializer, initargs : run once in each local worker process (:func:`process_pool`);
        Dask workers build what they need on first use

    Yields
    ------
    ExecutorChoice
    """
    if scheduler is not None:
        scheduler_host_port(scheduler)
        client = dask_client(scheduler)
        try:
            n = max(len(client.scheduler_info().get("workers", {})), 1)
            executor = client.get_executor()
            try:
                yield ExecutorChoice(executor, f"dask {scheduler}", n, client)
            finally:
                executor.shutdown(wait=False)
        finally:
            client.close()
        return
    if int(workers) < 1:
        raise InputError(f"--workers {workers}: allowed an integer >= 1")
    if int(workers) == 1:
        yield ExecutorChoice(None, "in process", 1)
        return
    pool = process_pool(workers, initializer, initargs)
    try:
        yield ExecutorChoice(pool, "process pool (spawn)", int(workers))
    finally:
        pool.shutdown(wait=True, cancel_futures=True)
