"""Monte Carlo sweeps of closed-loop runs through a ``concurrent.futures.Executor``.

Cases (envelope points x gust seeds x parameter perturbations) go out in batches; each worker
process builds its CasADi models, compiled loops and JSBSim FDM once (process-wide caches,
warmed by the pool initializer) and returns plain data. A case that fails is reported with its
error; the others are kept. Every case carries its own ``SeedSequence``, so results do not
depend on the number of workers or on scheduling.

Executors: a ``ProcessPoolExecutor`` with the 'spawn' context by default; any
``concurrent.futures.Executor`` passed in; or a Dask cluster via ``scheduler='tcp://HOST:PORT'``
(``distributed.Client(address).get_executor()``).
"""

from __future__ import annotations

import math
import multiprocessing
import os
import sys
import time
import traceback
import uuid
from collections.abc import Callable
from concurrent.futures import Executor, ProcessPoolExecutor, as_completed
from dataclasses import dataclass, field, replace
from typing import Any

from flightval.abort import RunAborted, abort_requested, install_worker_handlers, worker_busy
from flightval.design.controller import LinearController
from flightval.simulate.commands import Command
from flightval.simulate.config import SimConfig
from flightval.trim import FlightCondition, TrimResult
from flightval.turbulence import DrydenParameters, child_seed

_TRIMS: dict[tuple, object] = {}


#: A picklable ``(model, trim) -> LinearController`` design recipe (any model backend).
ControllerFactory = Callable[[Any, TrimResult], LinearController]


@dataclass(frozen=True)
class MonteCarloCase:
    """One run of a sweep (plain, picklable data).

    Attributes
    ----------
    case_id : label of the case (kept in its result)
    condition : flight condition (its xcg is the plant's centre of gravity)
    controller : a LinearController, or a picklable callable ``(model, trim) -> LinearController``
        (a module-level function, e.g. a design recipe), called in the worker
    seed : the run seed: int or ``numpy.random.SeedSequence`` (gust and noise are spawned from it)
    model : 'casadi' or 'jsbsim'
    overrides : CasADi model constant overrides (e.g. {'mass_slug': 670.0})
    turbulence : 'light' / 'moderate' / 'severe', DrydenParameters, or None (calm)
    commands : reference commands
    config : simulation settings
    log_path : write the run's MCAP log here (None: no log, the record only)
    log_metadata : MCAP metadata records of that log ({name: {key: str}})
    """

    case_id: str
    condition: FlightCondition
    controller: LinearController | ControllerFactory
    seed: object = 0
    model: str = "casadi"
    overrides: dict = field(default_factory=dict)
    turbulence: str | DrydenParameters | None = "moderate"
    commands: tuple[Command, ...] = ()
    config: SimConfig = field(default_factory=SimConfig)
    log_path: str | None = None
    log_metadata: dict = field(default_factory=dict)


@dataclass(frozen=True)
class MonteCarloResult:
    """Outcome of a sweep: one plain-data record per case, in case order."""

    records: tuple[dict, ...]
    wall_time_s: float
    executor: str
    workers: int | None

    @property
    def n_ok(self) -> int:
        return sum(1 for r in self.records if r["ok"])

    @property
    def failures(self) -> list[dict]:
        return [r for r in self.records if not r["ok"]]

    @property
    def runs_per_s(self) -> float:
        return len(self.records) / self.wall_time_s if self.wall_time_s > 0 else math.inf

    def to_dict(self) -> dict:
        return {
            "n_cases": len(self.records),
            "n_ok": self.n_ok,
            "n_failed": len(self.failures),
            "wall_time_s": self.wall_time_s,
            "runs_per_s": self.runs_per_s,
            "executor": self.executor,
            "workers": self.workers,
            "records": list(self.records),
        }


def make_cases(
    conditions: list[FlightCondition],
    controller,
    n_seeds: int,
    root_seed: int = 0,
    perturbations: list[dict] | None = None,
    **common,
) -> list[MonteCarloCase]:
    """Cases over conditions x seeds x perturbations, each with its own spawned seed.

    A perturbation is a dict with optional 'xcg' (replaces the condition's) and CasADi constant
    overrides (e.g. {'mass_slug': 670.0}).
    """
    perturbations = perturbations or [{}]
    n = len(conditions) * n_seeds * len(perturbations)
    seeds = [child_seed(root_seed, i) for i in range(n)]
    cases = []
    i = 0
    for ci, cond in enumerate(conditions):
        for pi, pert in enumerate(perturbations):
            pert = dict(pert)
            c = cond.with_(xcg=pert.pop("xcg")) if "xcg" in pert else cond
            for s in range(n_seeds):
                cases.append(
                    MonteCarloCase(
                        f"c{ci}-p{pi}-s{s}", c, controller, seeds[i], overrides=pert, **common
                    )
                )
                i += 1
    return cases


def _casadi_model(overrides: dict):
    from flightval.models import cached_model

    return cached_model("casadi", **overrides)


def _jsbsim_model(dt_s: float):
    from flightval.models import cached_model

    return cached_model("jsbsim", dt_s=dt_s)


def _trim(model, overrides: dict, condition: FlightCondition):
    key = (model.name, tuple(sorted(overrides.items())), condition)
    t = _TRIMS.get(key)
    if t is None:
        t = _TRIMS[key] = model.trim(condition)
    return t


def _controller(case: MonteCarloCase, model, trim) -> LinearController:
    c = case.controller
    return c if isinstance(c, LinearController) else c(model, trim)


def _summary(res, case: MonteCarloCase) -> dict:
    d = res.to_dict()
    d.pop("events", None)
    return {
        "case_id": case.case_id,
        "ok": True,
        "model": case.model,
        "condition": case.condition.to_dict(),
        "overrides": dict(case.overrides),
        "seed_spawn_key": list(getattr(case.seed, "spawn_key", ())),
        "departed": res.departed,
        "departure_reason": res.departure_reason,
        "departure_time_s": res.departure_time_s,
        "rms_deviation": d["rms_deviation"],
        "max_abs_surface_deg": d["max_abs_surface_deg"],
        "final_state": d["final_state"],
        "wall_time_s": res.wall_time_s,
    }


def run_case(case: MonteCarloCase) -> dict:
    """Run one case in this process; never raises (a failure is a record with ok=False)."""
    from flightval.simulate.runner import make_gust, simulate_casadi, simulate_jsbsim

    try:
        cfg = case.config
        cond = case.condition
        params = case.turbulence if isinstance(case.turbulence, DrydenParameters) else None
        intensity = case.turbulence if isinstance(case.turbulence, str) else None
        if case.model == "casadi":
            model = _casadi_model(case.overrides)
            trim = _trim(model, case.overrides, cond)
            if not trim.converged:
                raise RuntimeError(f"trim did not converge: {trim.message}")
            ctrl = _controller(case, model, trim)
            gust = None
            if case.turbulence is not None:
                gust = make_gust(trim.x[0], trim.x[11], cfg, case.seed, intensity, params)
            res = simulate_casadi(
                model, trim, ctrl, cfg, commands=case.commands, gust=gust, seed=case.seed
            )
        elif case.model == "jsbsim":
            if case.overrides:
                raise ValueError("constant overrides apply to the CasADi model only")
            jsb = _jsbsim_model(cfg.jsbsim_step_s)
            trim = _trim(jsb, {}, cond)
            if not trim.converged:
                raise RuntimeError(f"JSBSim trim did not converge: {trim.message}")
            design = case.controller
            if isinstance(design, LinearController):
                ctrl = design
            else:
                # designed on the CasADi model at the same condition, flown on JSBSim
                cas = _casadi_model({})
                ctrl = design(cas, _trim(cas, {}, cond))
            gust = None
            if case.turbulence is not None:
                gust = make_gust(cond.vt_fps, cond.alt_ft, cfg, case.seed, intensity, params)
            res = simulate_jsbsim(
                jsb, cond, ctrl, cfg, commands=case.commands, gust=gust, seed=case.seed, trim=trim
            )
        else:
            raise ValueError(f"model {case.model!r}: allowed casadi, jsbsim")
        record = _summary(res, case)
        if case.log_path is not None:
            from flightval.flightlog import write_run_log

            write_run_log(
                case.log_path,
                dt_s=cfg.dt_s,
                channels=res.channels(),
                events=res.events,
                metadata=case.log_metadata,
            )
            record["log_path"] = str(case.log_path)
        return record
    except Exception as exc:  # a single failed run must not lose the sweep
        return {
            "case_id": case.case_id,
            "ok": False,
            "model": case.model,
            "condition": case.condition.to_dict(),
            "overrides": dict(case.overrides),
            "error": f"{type(exc).__name__}: {exc}",
            "traceback": traceback.format_exc(limit=3),
        }


def run_batch(cases: list[MonteCarloCase]) -> list[dict]:
    """Run a batch of cases in this process (the unit of work sent to an executor).

    In a pool worker that was told to stop (SIGTERM: ``RunAborted``), every later batch is
    refused at once, so that the worker gets to its exit instead of starting queued runs.
    """
    out: list[dict] = []
    try:
        with worker_busy():
            for c in cases:
                stopped = abort_requested()
                if stopped is not None:
                    raise RunAborted(stopped)
                out.append(run_case(c))
    except RunAborted as exc:  # the records finished before the stop go back with it
        # an attribute of this module's own (not declared by RunAborted), read by
        # _collect_stopped with getattr
        setattr(exc, "records", out)  # noqa: B010
        raise
    return out


def run_batch_until(cases: list[MonteCarloCase], stop_event: str) -> list[dict]:
    """``run_batch`` on a Dask worker: stops before the next case once the cluster-wide
    ``distributed.Event`` named ``stop_event`` is set (a sweep stopped by a signal), so that a
    stopped sweep leaves no batch running on the cluster beyond its current case."""
    from distributed import Event

    stop = Event(stop_event)
    out = []
    for c in cases:
        if stop.is_set():
            break
        out.append(run_case(c))
    return out


def warm_worker(case: MonteCarloCase | None) -> None:
    """Pool initializer: the signal set-up of a worker (SIGINT ignored: the parent decides;
    SIGTERM, which the parent sends to stop it, finishes a log being written and stops), then
    the model, trim and compiled loop of a representative case."""
    os.environ.setdefault("JSBSIM_DEBUG", "0")
    install_worker_handlers()
    if case is None:
        return
    short = replace(
        case,
        seed=0,
        turbulence=None,
        commands=(),
        config=replace(case.config, duration_s=case.config.dt_s),
    )
    try:
        with worker_busy():
            run_case(short)
    except RunAborted:  # stopped while warming up: run_batch refuses the work that follows
        pass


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


def _collect_stopped(futures: dict, records: list) -> None:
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
        for i, rec in enumerate(done or ()):
            if b.start + i < b.stop and records[b.start + i] is None:
                records[b.start + i] = rec


def _partial(records, cases, t0: float, kind: str, workers) -> dict:
    """The records of the runs that finished before a sweep was stopped."""
    done = tuple(r for r in records if r is not None)
    out = MonteCarloResult(done, time.perf_counter() - t0, kind, workers).to_dict()
    out["n_cases"] = len(cases)
    out["n_finished"] = len(done)
    out["n_not_run"] = len(cases) - len(done)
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
) -> MonteCarloResult:
    """Run cases through an executor and collect one plain record per case (case order).

    Parameters
    ----------
    cases : the runs (``make_cases`` builds a grid)
    executor : a ``concurrent.futures.Executor`` to use (not shut down here)
    workers : processes of the default pool (default: CPU count); 0 runs in this process
    scheduler : Dask scheduler address (e.g. 'tcp://127.0.0.1:8786'): the sweep runs on that
        cluster through ``distributed.Client(address).get_executor()``
    progress : show a progress bar on stderr
    batch_size : cases per task (default: about four tasks per worker)
    """
    cases = list(cases)
    t0 = time.perf_counter()
    client = stop_event = None
    pool: ProcessPoolExecutor | None = None  # the pool made (and shut down) here
    kind = "given"
    if scheduler is not None:
        from distributed import Client, Event

        client = Client(scheduler)
        executor = client.get_executor()
        stop_name = f"flightval-stop-{uuid.uuid4().hex}"
        stop_event = Event(stop_name, client=client)
        n_workers = max(len(client.scheduler_info().get("workers", {})), 1)
        kind = f"dask {scheduler}"
    elif executor is None and workers != 0:
        n_workers = workers or os.cpu_count() or 1
        executor = pool = ProcessPoolExecutor(
            max_workers=n_workers,
            mp_context=multiprocessing.get_context("spawn"),
            initializer=warm_worker,
            initargs=(cases[0] if cases else None,),
        )
        kind = "process pool (spawn)"
    else:
        n_workers = workers or 1
        kind = "in process" if executor is None else type(executor).__name__
    size = batch_size or max(1, math.ceil(len(cases) / (4 * n_workers)))
    batches = _batches(len(cases), size)
    records: list[dict | None] = [None] * len(cases)
    bar = None
    futures: dict = {}
    stopped = False
    try:
        if progress:
            from rich.console import Console
            from rich.progress import Progress

            bar = Progress(console=Console(file=sys.stderr), transient=False)
            bar.start()
            task = bar.add_task("Monte Carlo", total=len(cases))
        if executor is None:
            for b in batches:
                records[b.start : b.stop] = run_batch(cases[b.start : b.stop])
                if bar:
                    bar.advance(task, len(b))
        else:
            if stop_event is not None:
                futures = {
                    executor.submit(run_batch_until, cases[b.start : b.stop], stop_name): b
                    for b in batches
                }
            else:
                futures = {executor.submit(run_batch, cases[b.start : b.stop]): b for b in batches}
            for fut in as_completed(futures):
                b = futures[fut]
                try:
                    out = fut.result()
                except (Exception, RunAborted) as exc:  # the worker died or was stopped
                    if isinstance(exc, RunAborted) and abort_requested() is not None:
                        raise  # this process was signalled (the handler ran in result())
                    out = [
                        {
                            "case_id": c.case_id,
                            "ok": False,
                            "model": c.model,
                            "condition": c.condition.to_dict(),
                            "overrides": dict(c.overrides),
                            "error": f"worker failed: {type(exc).__name__}: {exc}",
                        }
                        for c in cases[b.start : b.stop]
                    ]
                records[b.start : b.stop] = out
                if bar:
                    bar.advance(task, len(b))
    except BaseException as exc:  # a signal (RunAborted, KeyboardInterrupt) or a crash here
        stopped = True
        if bar:
            bar.stop()
            bar = None
        if pool is not None:
            _stop_pool(pool, futures)
            _collect_stopped(futures, records)
        elif client is not None:  # the Dask executor made here
            _stop_dask(executor, futures, stop_event)
            _collect_stopped(futures, records)
        else:  # an executor given by the caller is not shut down here: its queued work is
            for f in futures:
                f.cancel()
        workers_out = None if executor is None and workers == 0 else n_workers
        try:  # any exception carries the partial records out (read with getattr)
            setattr(exc, "monte_carlo", _partial(records, cases, t0, kind, workers_out))  # noqa: B010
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
    return MonteCarloResult(
        tuple(r for r in records if r is not None),  # every batch has filled its slots
        time.perf_counter() - t0,
        kind,
        None if executor is None and workers == 0 else n_workers,
    )
