"""Running Monte Carlo cases in one process: the unit of work an executor runs.

``run_case`` and ``run_batch`` take the ``ModelSession`` that keeps models, trims and compiled
loops between cases. The executor entry points (``worker_batch`` for a process pool,
``run_batch_until`` for Dask) run in worker processes, which cannot receive the caller's
session: they use the worker process's own session, ``worker_session()``, set by the pool
initializer ``warm_worker`` (or made on first use) and kept for the worker's lifetime.
"""

from __future__ import annotations

import os
import traceback
from dataclasses import replace
from typing import TYPE_CHECKING

from flightval.abort import RunAborted, abort_requested, install_worker_handlers, worker_busy
from flightval.design.controller import LinearController
from flightval.models.protocol import AircraftModel
from flightval.models.session import ModelSession, set_worker_session, worker_session
from flightval.schedule.flown import ControllerSchedule
from flightval.simulate.mc_records import MonteCarloCase, MonteCarloRecord
from flightval.simulate.result import SimResult
from flightval.trim import FlightCondition, TrimResult
from flightval.turbulence import DrydenParameters

if TYPE_CHECKING:
    from flightval.models.casadi_f16 import CasadiF16
    from flightval.models.jsbsim_f16 import JSBSimF16


def _casadi_model(session: ModelSession, case: MonteCarloCase) -> CasadiF16:
    return session.model("casadi", case.aircraft, **case.overrides)


def _jsbsim_model(session: ModelSession, case: MonteCarloCase) -> JSBSimF16:
    return session.model("jsbsim", case.aircraft, dt_s=case.config.jsbsim_step_s)


def _trim(
    session: ModelSession, model: AircraftModel, overrides: dict, condition: FlightCondition
) -> TrimResult:
    """The model's trim at ``condition``, computed once per worker session."""
    return session.trim(model, condition, (model.name, tuple(sorted(overrides.items()))))


def _case_trim(session: ModelSession, case: MonteCarloCase, model: AircraftModel) -> TrimResult:
    """The trim a case flies from: the one it carries, else the worker session's."""
    return (
        case.trim
        if case.trim is not None
        else _trim(session, model, case.overrides, case.condition)
    )


def _controller(
    case: MonteCarloCase, model: AircraftModel, trim: TrimResult
) -> LinearController | ControllerSchedule:
    """The controller a case flies: its own (a controller or a schedule), else designed by its
    factory on ``model`` at ``trim``."""
    c = case.controller
    return c if isinstance(c, (LinearController, ControllerSchedule)) else c(model, trim)


def _summary(res: SimResult, case: MonteCarloCase, log_path: str | None) -> MonteCarloRecord:
    d = res.to_dict()
    d.pop("events", None)
    return MonteCarloRecord(
        case_id=case.case_id,
        ok=True,
        model=case.model,
        condition=case.condition.to_dict(),
        overrides=dict(case.overrides),
        seed_spawn_key=tuple(getattr(case.seed, "spawn_key", ())),
        departed=res.departed,
        departure_reason=res.departure_reason,
        departure_time_s=res.departure_time_s,
        rms_deviation=d["rms_deviation"],
        max_abs_surface_deg=d["max_abs_surface_deg"],
        final_state=d["final_state"],
        wall_time_s=res.wall_time_s,
        log_path=log_path,
    )


def run_case(case: MonteCarloCase, *, session: ModelSession | None = None) -> MonteCarloRecord:
    """Run one case in this process; never raises (a failure is a record with ok=False).

    ``session`` keeps models, trims and compiled loops for later cases (None: a private
    session for this case, closed at its end).
    """
    if session is None:
        with ModelSession() as private:
            return run_case(case, session=private)
    from flightval.simulate.runner import make_gust, simulate_casadi, simulate_jsbsim

    try:
        cfg = case.config
        cond = case.condition
        params = case.turbulence if isinstance(case.turbulence, DrydenParameters) else None
        intensity = case.turbulence if isinstance(case.turbulence, str) else None
        gust = (
            make_gust(cond.vt_fps, cond.alt_ft, cfg, case.seed, intensity, params)
            if case.turbulence is not None
            else None
        )
        res: SimResult
        if case.model == "casadi":
            model = _casadi_model(session, case)
            trim = _case_trim(session, case, model)
            if not trim.converged:
                raise RuntimeError(f"trim did not converge: {trim.message}")
            ctrl = _controller(case, model, trim)
            res = simulate_casadi(
                model,
                trim,
                ctrl,
                cfg,
                commands=case.commands,
                gust=gust,
                seed=case.seed,
                session=session,
            )
        elif case.model == "jsbsim":
            if case.overrides:
                raise ValueError("constant overrides apply to the CasADi model only")
            jsb = _jsbsim_model(session, case)
            trim = _case_trim(session, case, jsb)
            if not trim.converged:
                raise RuntimeError(f"JSBSim trim did not converge: {trim.message}")
            given = case.controller
            if isinstance(given, (LinearController, ControllerSchedule)):
                jctrl: LinearController | ControllerSchedule = given
            else:
                # designed on the CasADi model at the same condition, flown on JSBSim
                cas = session.model("casadi", case.aircraft)
                jctrl = given(cas, _trim(session, cas, {}, cond))
            res = simulate_jsbsim(
                jsb,
                cond,
                jctrl,
                cfg,
                commands=case.commands,
                gust=gust,
                seed=case.seed,
                trim=trim,
                session=session,
            )
        else:
            raise ValueError(f"model {case.model!r}: allowed casadi, jsbsim")
        if case.log_path is not None:
            from flightval.flightlog import write_run_log

            write_run_log(
                case.log_path,
                dt_s=cfg.dt_s,
                channels=res.channels(),
                events=res.events,
                metadata=case.log_metadata,
            )
        return _summary(res, case, None if case.log_path is None else str(case.log_path))
    except Exception as exc:  # a single failed run must not lose the sweep
        return MonteCarloRecord.failed(
            case, f"{type(exc).__name__}: {exc}", traceback.format_exc(limit=3)
        )


def run_batch(
    cases: list[MonteCarloCase], *, session: ModelSession | None = None
) -> list[MonteCarloRecord]:
    """Run a batch of cases in this process (the unit of work sent to an executor).

    ``session`` is shared by the batch's cases (None: a private session for the batch).
    In a pool worker that was told to stop (SIGTERM: ``RunAborted``), every later batch is
    refused at once, so that the worker gets to its exit instead of starting queued runs.
    """
    if session is None:
        with ModelSession() as private:
            return run_batch(cases, session=private)
    out: list[MonteCarloRecord] = []
    try:
        with worker_busy():
            for c in cases:
                stopped = abort_requested()
                if stopped is not None:
                    raise RunAborted(stopped)
                out.append(run_case(c, session=session))
    except RunAborted as exc:  # the records finished before the stop go back with it
        # an attribute of this module's own (not declared by RunAborted), read by
        # _collect_stopped with getattr
        setattr(exc, "records", out)  # noqa: B010
        raise
    return out


def worker_batch(cases: list[MonteCarloCase]) -> list[MonteCarloRecord]:
    """``run_batch`` with this worker process's session (``worker_session()``): the task a
    process pool runs."""
    return run_batch(cases, session=worker_session())


def run_batch_until(cases: list[MonteCarloCase], stop_event: str) -> list[MonteCarloRecord]:
    """``run_batch`` on a Dask worker: stops before the next case once the cluster-wide
    ``distributed.Event`` named ``stop_event`` is set (a sweep stopped by a signal), so that a
    stopped sweep leaves no batch running on the cluster beyond its current case. Uses the
    Dask worker process's session (``worker_session()``, kept for the worker's lifetime)."""
    from distributed import Event

    session = worker_session()
    stop = Event(stop_event)
    out = []
    for c in cases:
        if stop.is_set():
            break
        out.append(run_case(c, session=session))
    return out


def warm_worker(case: MonteCarloCase | None) -> None:
    """Pool initializer: the signal set-up of a worker (SIGINT ignored: the parent decides;
    SIGTERM, which the parent sends to stop it, finishes a log being written and stops), a new
    worker session (``set_worker_session``: it lives until the worker process exits), then the
    model, trim and compiled loop of a representative case in it."""
    os.environ.setdefault("JSBSIM_DEBUG", "0")
    install_worker_handlers()
    session = set_worker_session()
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
            run_case(short, session=session)
    except RunAborted:  # stopped while warming up: run_batch refuses the work that follows
        pass
