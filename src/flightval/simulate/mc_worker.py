"""Running Monte Carlo cases in one process: the unit of work an executor runs.

``run_case`` and ``run_batch`` take the ``ModelSession`` that keeps models, trims and compiled
loops between cases. The executor entry points (``worker_batch`` for a process pool,
``run_batch_until`` for Dask) run in worker processes, which cannot receive the caller's
session: they use the worker process's own session, ``worker_session()``, set by the pool
initializer ``warm_worker`` (or made on first use) and kept for the worker's lifetime.

Per case, besides the closed-loop run: the gust history (its filter discretised once per
session and condition, :func:`_gust`), the record's metrics for the statistics
(:func:`run_metrics`, from the in-memory run, whatever the log holds) and the log, written as
the case asks (``log_mode`` 'full' or 'summary'; no ``log_path``: none).
"""

from __future__ import annotations

import math
import os
import traceback
from collections.abc import Mapping
from dataclasses import dataclass, replace
from typing import TYPE_CHECKING

import numpy as np

from flightval.abort import RunAborted, abort_requested, install_worker_handlers, worker_busy
from flightval.design.controller import LinearController
from flightval.models.protocol import AircraftModel
from flightval.models.session import ModelSession, set_worker_session, worker_session
from flightval.schedule.flown import ControllerSchedule
from flightval.simulate.config import SURFACES, ActuatorSpec, SimConfig
from flightval.simulate.mc_records import MonteCarloCase, MonteCarloRecord
from flightval.simulate.result import SimResult, field_name
from flightval.trim import FlightCondition, TrimResult
from flightval.turbulence import (
    DrydenFilter,
    DrydenParameters,
    GustHistory,
    dryden_filter,
    dryden_parameters,
    generate_gusts,
)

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


def _fmt_parameters(values: Mapping[str, float]) -> str:
    return ", ".join(f"{k} = {v:.6g}" for k, v in values.items())


def _dispersed_trim(
    case: MonteCarloCase, model: CasadiF16, nominal: TrimResult, p: np.ndarray | None
) -> TrimResult:
    """The trim of the case's dispersed aircraft (``model.trim(condition, p=p)``, warm-started
    from the nominal trim the case carries); ``nominal`` itself when ``p`` is None.

    Raises
    ------
    RuntimeError
        When the dispersed aircraft cannot be trimmed (the case fails, with its sample).
    """
    if p is None:
        return nominal
    trim = model.trim(case.condition, warm_start=nominal, p=p)
    if not trim.converged:
        raise RuntimeError(
            f"trim of the dispersed aircraft ({_fmt_parameters(case.parameters)}) did not "
            f"converge: {trim.message}"
        )
    return trim


def _trim_point(trim: TrimResult) -> dict[str, float]:
    """The record's summary of a run's start trim: α [deg], elevator [deg], throttle [-]."""
    return {
        "alpha_deg": math.degrees(float(trim.x[1])),
        "elevator_deg": float(trim.u[1]),
        "throttle": float(trim.u[0]),
    }


def _controller(
    case: MonteCarloCase, model: AircraftModel, trim: TrimResult
) -> LinearController | ControllerSchedule:
    """The controller a case flies: its own (a controller or a schedule), else designed by its
    factory on ``model`` at ``trim``."""
    c = case.controller
    return c if isinstance(c, (LinearController, ControllerSchedule)) else c(model, trim)


@dataclass(frozen=True, eq=False)
class _DiscretisedFilter(DrydenFilter):
    """A Dryden filter with its exact discretisation at one step and its stationary
    covariance computed once (``generate_gusts`` asks for both per record)."""

    dt_s: float = 0.0
    ad: np.ndarray | None = None
    qd: np.ndarray | None = None
    covariance: np.ndarray | None = None

    def discretize(self, dt_s: float) -> tuple[np.ndarray, np.ndarray]:
        if dt_s == self.dt_s and self.ad is not None and self.qd is not None:
            return self.ad, self.qd
        return super().discretize(dt_s)

    def state_covariance(self) -> np.ndarray:
        return self.covariance if self.covariance is not None else super().state_covariance()


def _gust(session: ModelSession, case: MonteCarloCase) -> GustHistory | None:
    """The case's gust history, as ``runner.make_gust`` makes it (the same numbers), its filter
    discretised once per session, parameters, airspeed and step."""
    if case.turbulence is None:
        return None
    cfg, cond = case.config, case.condition
    params = (
        case.turbulence
        if isinstance(case.turbulence, DrydenParameters)
        else dryden_parameters(max(cond.alt_ft, 0.0), case.turbulence)
    )

    def build() -> _DiscretisedFilter:
        f = dryden_filter(params, cond.vt_fps)
        ad, qd = f.discretize(cfg.dt_s)
        fields = {k: getattr(f, k) for k in ("A", "B", "C", "vt_fps", "params", "names", "blocks")}
        return _DiscretisedFilter(**fields, dt_s=cfg.dt_s, ad=ad, qd=qd,
                                  covariance=f.state_covariance())  # fmt: skip

    filt = session.cached(("mc-gust-filter", params, float(cond.vt_fps), cfg.dt_s), build)
    from flightval.simulate.runner import run_seeds

    return generate_gusts(filt, cfg.dt_s, cfg.n_steps, run_seeds(case.seed)[0])


def run_metrics(
    res: SimResult, channels: tuple[str, ...], actuators: ActuatorSpec, duration_s: float
) -> dict[str, float]:
    """The metrics of one run for the sweep's statistics (units in the names).

    ``alpha_max_deg``, ``alpha_min_deg``, ``nz_max_g``, ``nz_min_g``, ``q_max_abs_rps``:
    extremes over the run; ``rms_alpha_rad``, ``rms_q_rps``, ``rms_nz_g``: RMS deviation from
    the trim after the first min(2 s, duration / 2), as the deterministic gust response;
    ``<surface>_peak_deg`` and ``<surface>_peak_rate_dps`` (``requirements.response
    .surface_peaks``); ``position_saturation_<surface>_s``, ``rate_saturation_<surface>_s``,
    ``throttle_saturation_s`` and per commanded channel ``tracking_max_<field>`` and
    ``tracking_rms_<field>`` (``flightval.simulate.monitor.monitor_run``). A departed run's
    values are over what it flew (NaN when its states are not finite).
    """
    from flightval.requirements.response import surface_peaks
    from flightval.simulate.monitor import monitor_run

    rep = monitor_run(res, channels, actuators=actuators)
    t_from = min(2.0, duration_s / 2)
    flown = res.n > 0 and res.t_s[-1] >= t_from  # a run that departed before t_from: NaN

    def rms(name: str) -> float:
        return res.rms_deviation(name, t_from) if flown else math.nan

    q = res.signal("q")
    m: dict[str, float] = {
        "alpha_max_deg": math.degrees(rep.alpha_max_rad),
        "alpha_min_deg": math.degrees(rep.alpha_min_rad),
        "nz_max_g": rep.nz_max_g,
        "nz_min_g": rep.nz_min_g,
        "q_max_abs_rps": float(np.max(np.abs(q))) if q.size else math.nan,
        "rms_alpha_rad": rms("alpha"),
        "rms_q_rps": rms("q"),
        "rms_nz_g": rms("nz"),
    }
    peaks = surface_peaks(res.t_s, {s: res.surfaces_deg[:, k] for k, s in enumerate(SURFACES)})
    for s, (pos, rate) in peaks.items():
        m[f"{s}_peak_deg"] = pos
        m[f"{s}_peak_rate_dps"] = rate
    for s in SURFACES:
        m[f"position_saturation_{s}_s"] = rep.position_saturation_s[s]
        m[f"rate_saturation_{s}_s"] = rep.rate_saturation_s[s]
    m["throttle_saturation_s"] = rep.throttle_saturation_s
    for t in rep.tracking:
        m[f"tracking_max_{field_name(t.channel)}"] = t.max_abs
        m[f"tracking_rms_{field_name(t.channel)}"] = t.rms
    return m


def _tracked(case: MonteCarloCase, res: SimResult) -> tuple[str, ...]:
    """The commanded channels of a case that the run has a reference of."""
    out: list[str] = []
    for c in case.commands:
        sig = getattr(c, "signal", None)
        if sig in res.reference_names and sig not in out:
            out.append(sig)
    return tuple(out)


def _summary(
    res: SimResult,
    case: MonteCarloCase,
    log_path: str | None,
    trim: TrimResult | None = None,
    not_applied: tuple[str, ...] = (),
) -> MonteCarloRecord:
    """The record of a finished run (the fields ``SimResult.to_dict`` has, without its
    events and info), with the case's parameter sample and the trim it started from."""
    from flightval.conventions import STATE_NAMES

    cfg: SimConfig = case.config
    last = {field_name(s): float(v) for s, v in zip(STATE_NAMES, res.x[-1], strict=True)}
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
        rms_deviation={
            field_name(s): res.rms_deviation(s) for s in ("alpha", "q", "nz", "beta", "p")
        },
        max_abs_surface_deg={
            field_name(s): float(np.max(np.abs(res.surfaces_deg[:, i])))
            for i, s in enumerate(SURFACES)
        },
        final_state=last,
        wall_time_s=res.wall_time_s,
        log_path=log_path,
        point=case.group,
        metrics=run_metrics(res, _tracked(case, res), cfg.actuators, cfg.duration_s),
        parameters=dict(case.parameters),
        parameters_not_applied=not_applied,
        trim_point=None if trim is None else _trim_point(trim),
    )


def run_case(case: MonteCarloCase, *, session: ModelSession | None = None) -> MonteCarloRecord:
    """Run one case in this process; never raises (a failure is a record with ok=False).

    ``session`` keeps models, trims and compiled loops for later cases (None: a private
    session for this case, closed at its end).
    """
    if session is None:
        with ModelSession() as private:
            return run_case(case, session=private)
    from flightval.simulate.config import with_simulation_parameters
    from flightval.simulate.runner import simulate_casadi, simulate_jsbsim
    from flightval.uncertainty.sampling import split_parameters

    try:
        p, sim_values = split_parameters(case.parameters)
        cfg = with_simulation_parameters(case.config, sim_values) if sim_values else case.config
        cond = case.condition
        gust = _gust(session, case)
        res: SimResult
        not_applied: tuple[str, ...] = ()
        if case.model == "casadi":
            model = _casadi_model(session, case)
            nominal = _case_trim(session, case, model)
            if not nominal.converged:
                raise RuntimeError(f"trim did not converge: {nominal.message}")
            ctrl = _controller(case, model, nominal)  # designed on the nominal aircraft
            trim = _dispersed_trim(case, model, nominal, p)
            res = simulate_casadi(
                model,
                trim,
                ctrl,
                cfg,
                commands=case.commands,
                gust=gust,
                seed=case.seed,
                session=session,
                p=p,
            )
        elif case.model == "jsbsim":
            if case.overrides:
                raise ValueError("constant overrides apply to the CasADi model only")
            from flightval.models.jsbsim_f16.parameters import APPLIED

            applied = {k: v for k, v in case.parameters.items() if k in APPLIED}
            not_applied = tuple(k for k in case.parameters if k not in APPLIED and k not in
                                sim_values)  # fmt: skip
            if applied:  # a fresh model whose every FDM takes the sample (5 ms per FDM)
                from flightval.models.jsbsim_f16 import JSBSimF16

                jsb = JSBSimF16(dt_s=case.config.jsbsim_step_s, session=session,
                                parameters=applied)  # fmt: skip
                trim = jsb.trim(cond)
            else:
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
                mode=case.log_mode,
            )
        log = None if case.log_path is None else str(case.log_path)
        return _summary(res, case, log, trim, not_applied)
    except Exception as exc:  # a single failed run must not lose the sweep
        stopped = abort_requested()
        if stopped is not None:  # the stop landed in a call that turned it into an error
            raise RunAborted(stopped) from exc  # (a C callback): the case was interrupted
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
    from flightval.executors import blas_threads

    with blas_threads(1):  # a Dask worker may share its process with others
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
        log_path=None,  # no file: a stopped sweep must not leave a log that is not case 0's
    )
    if case.log_path is not None:
        import flightval.flightlog  # noqa: F401  (imported once here, not in the first case)
    try:
        with worker_busy():
            run_case(short, session=session)
    except RunAborted:  # stopped while warming up: run_batch refuses the work that follows
        pass
