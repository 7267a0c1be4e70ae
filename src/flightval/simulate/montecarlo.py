"""Monte Carlo sweeps of closed-loop runs through a ``concurrent.futures.Executor``.

Cases (envelope points x gust seeds x parameter perturbations) go out in batches; each worker
process builds its CasADi models, compiled loops and JSBSim FDM once, in its worker session
(``flightval.models.session.worker_session``, made by the pool initializer ``warm_worker`` and
kept for the worker's lifetime), and returns plain records (``MonteCarloRecord``). Run in this
process (``workers=0``), the sweep uses the ``session`` passed in. A case that fails is
reported with its error; the others are kept. Every case carries its own ``SeedSequence``, so
results do not depend on the number of workers or on scheduling.

Records are streamed as batches complete: each goes to the records file (JSON lines,
``records_path``), into the statistics (``flightval.simulate.mc_statistics``, which see the
values in case-index order whatever the order of arrival) and, only when asked
(``keep_records``), into the result; a sweep of 1e5 runs holds none of them.

Executors: a ``ProcessPoolExecutor`` with the 'spawn' context by default, its workers started
with one BLAS thread each (``flightval.executors.process_pool``; a sweep in this process runs
under ``blas_threads(1)`` likewise); any ``concurrent.futures.Executor`` passed in; or a Dask
cluster via ``scheduler='tcp://HOST:PORT'`` (``distributed.Client(address).get_executor()``).

Layout: cases, records and results in ``mc_records``; running cases in ``mc_worker``;
statistics in ``mc_statistics``; executors and stopping here (the names are re-exported).
"""

from __future__ import annotations

import math
import os
import sys
import time
import uuid
from collections.abc import Iterable, Sequence
from concurrent.futures import Executor, ProcessPoolExecutor, as_completed
from contextlib import ExitStack
from pathlib import Path

from flightval.abort import RunAborted, abort_requested
from flightval.executors import blas_threads, dask_client, process_pool
from flightval.models.session import ModelSession
from flightval.simulate.mc_records import ControllerFactory as ControllerFactory
from flightval.simulate.mc_records import (
    MonteCarloCase,
    MonteCarloRecord,
    MonteCarloResult,
    RecordsWriter,
    iter_records,
    make_cases,
    read_records,
)
from flightval.simulate.mc_statistics import MetricLimit, StatisticsAccumulator
from flightval.simulate.mc_worker import (
    run_batch,
    run_batch_until,
    run_case,
    warm_worker,
    worker_batch,
)

#: Batches per worker by default: few enough that per-task costs (pickling, IPC) stay small,
#: enough that the workers finish together (the last batch idles the others for its length).
TASKS_PER_WORKER: int = 8

#: Seconds a stopped pool's workers get to finish the log they write before they are killed.
WORKER_STOP_GRACE_S: float = 2.0


def _stop_pool(executor: ProcessPoolExecutor, futures) -> None:
    """Stop a process pool now: cancel the queued batches, SIGTERM the workers (each finishes
    an MCAP log it is writing and exits), SIGKILL those still alive after the grace time."""
    procs = list((getattr(executor, "_processes", None) or {}).values())
    for f in futures:
        f.cancel()
    executor.shutdown(wait=False, cancel_futures=True)
    for proc in procs:
        if proc.is_alive():
            proc.terminate()
    deadline = time.monotonic() + WORKER_STOP_GRACE_S
    for proc in procs:
        proc.join(max(0.0, deadline - time.monotonic()))
    for proc in procs:
        if proc.is_alive():
            proc.kill()
            proc.join(1.0)


def _stop_dask(executor, futures, stop_event) -> None:
    """Stop a sweep on a Dask cluster: set its stop event (running batches end after their
    current case, queued ones at once), give them the grace time, cancel the rest."""
    import concurrent.futures

    try:
        stop_event.set()
    except Exception:  # a cluster gone away runs nothing more
        pass
    concurrent.futures.wait(list(futures), timeout=WORKER_STOP_GRACE_S)
    _stop_executor(executor, futures)


def _stop_executor(executor, futures) -> None:
    """Cancel the queued work of a given executor or of a Dask cluster, without waiting
    (Dask's ``ClientExecutor.shutdown(wait=False)`` cancels its futures on the cluster; a task
    already running on a Dask worker runs to its end there and its result is dropped)."""
    for f in futures:
        f.cancel()
    try:
        executor.shutdown(wait=False, cancel_futures=True)
    except TypeError:  # an executor without cancel_futures (Dask's)
        executor.shutdown(wait=False)


class _Sink:
    """Where a sweep's records go as they arrive: the records file, the statistics, and the
    records kept for the result (``keep``), each once per case (one byte per case marks it)."""

    def __init__(
        self, n: int, path: str | Path | None, limits: Iterable[MetricLimit], keep: bool
    ) -> None:
        self.writer = RecordsWriter(path) if path is not None else None
        self.stats = StatisticsAccumulator(limits)
        self.kept: dict[int, MonteCarloRecord] | None = {} if keep else None
        self.done = bytearray(n)
        self.n_done = 0

    def add(self, start: int, records: Iterable[MonteCarloRecord]) -> None:
        for i, rec in enumerate(records, start):
            if i >= len(self.done) or self.done[i]:
                continue
            self.done[i] = 1
            self.n_done += 1
            if self.writer is not None:
                self.writer.write(i, rec)
            self.stats.add(i, rec)
            if self.kept is not None:
                self.kept[i] = rec
        if self.writer is not None:
            self.writer.flush()

    def result(self, wall_time_s: float, kind: str, workers: int | None) -> MonteCarloResult:
        kept = () if self.kept is None else tuple(self.kept[i] for i in sorted(self.kept))
        path = None if self.writer is None else str(self.writer.path)
        return MonteCarloResult(kept, wall_time_s, kind, workers, self.stats.finish(), path)

    def close(self) -> None:
        if self.writer is not None:
            self.writer.close()


def _collect_stopped(futures: dict, sink: _Sink) -> None:
    """Best effort, after a stop: the records of batches that ended meanwhile, whole or in
    part (a stopped pool worker sends back the cases it finished with its RunAborted; a Dask
    batch stopped by the stop event returns the cases it ran)."""
    for fut, b in futures.items():
        if not fut.done() or fut.cancelled():
            continue
        try:
            exc = fut.exception(timeout=0)
            done = getattr(exc, "records", None) if exc is not None else fut.result(timeout=0)
        except Exception:  # cancelled or not available: nothing to collect
            continue
        sink.add(b.start, list(done or ())[: len(b)])


def _partial(sink: _Sink, n_cases: int, t0: float, kind: str, workers) -> dict:
    """The counts and statistics of the runs that finished before a sweep was stopped."""
    out = sink.result(time.perf_counter() - t0, kind, workers).to_dict()
    n_done = sink.n_done
    out["n_cases"] = n_cases
    out["n_finished"] = n_done
    out["n_not_run"] = n_cases - n_done
    out["aborted"] = True
    return out


def _batches(n: int, size: int) -> list[range]:
    return [range(i, min(i + size, n)) for i in range(0, n, size)]


def run_monte_carlo(
    cases: list[MonteCarloCase],
    executor: Executor | None = None,
    workers: int | None = None,
    scheduler: str | None = None,
    progress: bool = True,
    batch_size: int | None = None,
    *,
    session: ModelSession | None = None,
    records_path: str | Path | None = None,
    limits: Sequence[MetricLimit] = (),
    keep_records: bool | None = None,
) -> MonteCarloResult:
    """Run cases through an executor; stream one record per case to the records file and the
    statistics.

    Parameters
    ----------
    cases : the runs (``make_cases`` builds a grid)
    executor : a ``concurrent.futures.Executor`` to use (not shut down here)
    workers : processes of the default pool (default: CPU count); 0 runs in this process
    scheduler : Dask scheduler address (e.g. 'tcp://127.0.0.1:8786'): the sweep runs on that
        cluster through ``distributed.Client(address).get_executor()``
    progress : show a progress bar on stderr
    batch_size : cases per task (default: about eight tasks per worker, so that the last
        batches leave a worker idle for a short time only; a batch pickles each shared trim,
        controller and log metadata once)
    session : the session of cases run in this process (``workers=0``; None: a private one for
        this call). Worker processes use their own worker session.
    records_path : write every record here as it completes (JSON lines, ``read_records``);
        None: no file
    limits : requirement limits whose probability of exceedance the statistics estimate
    keep_records : keep the records in the result, in case order (default: when there is no
        records file)
    """
    cases = list(cases)
    keep = records_path is None if keep_records is None else keep_records
    t0 = time.perf_counter()
    client = stop_event = None
    pool: ProcessPoolExecutor | None = None  # the pool made (and shut down) here
    kind = "given"
    stack = ExitStack()
    sink = _Sink(len(cases), records_path, limits, keep)
    stack.callback(sink.close)
    if scheduler is not None:
        from distributed import Event

        client = dask_client(scheduler)
        executor = client.get_executor()
        stop_name = f"flightval-stop-{uuid.uuid4().hex}"
        stop_event = Event(stop_name, client=client)
        n_workers = max(len(client.scheduler_info().get("workers", {})), 1)
        kind = f"dask {scheduler}"
    elif executor is None and workers != 0:
        n_workers = workers or os.cpu_count() or 1
        executor = pool = process_pool(n_workers, warm_worker, (cases[0] if cases else None,))
        kind = "process pool (spawn)"
    else:
        n_workers = workers or 1
        kind = "in process" if executor is None else type(executor).__name__
    size = batch_size or max(1, math.ceil(len(cases) / (TASKS_PER_WORKER * n_workers)))
    batches = _batches(len(cases), size)
    bar = None
    futures: dict = {}
    stopped = False
    workers_out = None if executor is None and workers == 0 else n_workers
    try:
        if progress:
            from rich.console import Console
            from rich.progress import Progress

            bar = Progress(console=Console(file=sys.stderr), transient=False)
            bar.start()
            task = bar.add_task("Monte Carlo", total=len(cases))
        if executor is None:
            with ExitStack() as own:
                if session is None:
                    session = own.enter_context(ModelSession())
                own.enter_context(blas_threads(1))  # as in a worker process
                for b in batches:
                    sink.add(b.start, run_batch(cases[b.start : b.stop], session=session))
                    if bar:
                        bar.advance(task, len(b))
        else:
            if stop_event is not None:
                futures = {
                    executor.submit(run_batch_until, cases[b.start : b.stop], stop_name): b
                    for b in batches
                }
            else:
                futures = {
                    executor.submit(worker_batch, cases[b.start : b.stop]): b for b in batches
                }
            for fut in as_completed(futures):
                b = futures.pop(fut)  # its records are dropped once streamed
                try:
                    out = fut.result()
                except (Exception, RunAborted) as exc:  # the worker died or was stopped
                    stopped_by = abort_requested()
                    if stopped_by is not None:  # this process was signalled: not a failure
                        futures[fut] = b  # its finished cases are collected below
                        if isinstance(exc, RunAborted):
                            raise  # the handler ran in result()
                        raise RunAborted(stopped_by) from exc
                    out = [
                        MonteCarloRecord.failed(c, f"worker failed: {type(exc).__name__}: {exc}")
                        for c in cases[b.start : b.stop]
                    ]
                sink.add(b.start, out)
                del fut, out
                if bar:
                    bar.advance(task, len(b))
    except BaseException as exc:  # a signal (RunAborted, KeyboardInterrupt) or a crash here
        stopped = True
        if bar:
            bar.stop()
            bar = None
        if pool is not None:
            _stop_pool(pool, futures)
            _collect_stopped(futures, sink)
        elif client is not None:  # the Dask executor made here
            _stop_dask(executor, futures, stop_event)
            _collect_stopped(futures, sink)
        else:  # an executor given by the caller is not shut down here: its queued work is
            for f in futures:
                f.cancel()
        try:  # any exception carries the partial statistics out (read with getattr)
            setattr(exc, "monte_carlo", _partial(sink, len(cases), t0, kind, workers_out))  # noqa: B010
        except AttributeError:
            pass
        raise
    finally:
        if bar:
            bar.stop()
        if pool is not None and not stopped:
            pool.shutdown(wait=True)
        if client is not None:
            client.close()
        stack.close()
    return sink.result(time.perf_counter() - t0, kind, workers_out)


__all__ = [
    "ControllerFactory",
    "MetricLimit",
    "MonteCarloCase",
    "MonteCarloRecord",
    "MonteCarloResult",
    "iter_records",
    "make_cases",
    "read_records",
    "run_batch",
    "run_batch_until",
    "run_case",
    "run_monte_carlo",
    "warm_worker",
    "worker_batch",
]
