"""One evaluation of the worst-case search: fly a case, judge it, return its worst margin.

:class:`WorstCaseProblem` holds everything a case needs (the controllers flown, the run
settings, the requirements, the search space) as plain picklable data, so that an executor's
worker can evaluate cases with the models of its own worker session
(``flightval.models.session.worker_session``). Evaluating a case (:meth:`WorstCaseProblem.run`):

1. trim the CasADi model with the case's model parameters (``case.parameters``, the
   dispersed aircraft) at the case's flight condition (VT, h, c.g.); a case that cannot be
   trimmed is not a control-law failure: it gets the objective :data:`FAILED_MARGIN` (the
   search moves away from it) and is counted;
2. its gust: the Dryden record of the level ``[worst_case] dryden`` at the case's altitude and
   airspeed, intensities times ``gust_sigma_scale``, from ``gust_seed``; plus the 1-cosine
   discrete gust (``flightval.turbulence.discrete``);
3. the scenario's commands with the case's amplitude scales and start times;
4. the closed-loop run of the dispersed aircraft (``flightval.simulate.runner.simulate_casadi``
   with the same parameter vector ``p``, compiled loop kept in the session), calm sensors;
5. the verdicts (:mod:`flightval.worstcase.margins`) and the worst relative margin.

Every evaluation depends only on the case (the seeds are in the case), never on which
worker ran it or when.
"""

from __future__ import annotations

import math
import time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field, replace
from typing import TYPE_CHECKING, Any

import numpy as np

from flightval.design.controller import LinearController
from flightval.design.result import Design
from flightval.models.session import ModelSession, worker_session
from flightval.schedule.flown import ControllerSchedule
from flightval.simulate.commands import (
    BankToBank,
    Command,
    Doublet,
    Ramp,
    Step,
    Tabulated,
    Transition,
)
from flightval.simulate.config import SimConfig
from flightval.trim import FlightCondition, TrimResult
from flightval.turbulence import (
    DiscreteGust,
    DiscreteGustShape,
    GustHistory,
    add_gust,
    discrete_gust_history,
    dryden_filter,
    dryden_parameters,
    generate_gusts,
)
from flightval.worstcase.margins import MarginSettings, case_verdicts, command_change, worst_of
from flightval.worstcase.space import SearchSpace, WorstCase

if TYPE_CHECKING:
    from flightval.requirements.verdict import RequirementVerdict
    from flightval.simulate.result import SimResult

__all__ = ["FAILED_MARGIN", "Evaluation", "FlownDesign", "WorstCaseProblem"]

#: Objective of a case that could not be flown (no trim, a failed run) [-]: above every margin
#: a flown case can have, so the search moves away from it.
FAILED_MARGIN: float = 1.0e3


@dataclass(frozen=True)
class FlownDesign:
    """One flown design at the grid nodes, for the stability margins of a perturbed plant.

    Attributes
    ----------
    name : the design's name (verdict names)
    designs : the design at each grid node, in the order of ``WorstCaseProblem.nodes``
    schedule : the design's own controllers as a schedule over the grid (None: the nearest
        node's controller is flown)
    """

    name: str
    designs: tuple[Design, ...]
    schedule: ControllerSchedule | None = None


@dataclass(frozen=True)
class Evaluation:
    """What one case gave.

    Attributes
    ----------
    margin : worst relative margin [-] (:data:`FAILED_MARGIN` when it could not be flown)
    requirement : name of the verdict with that margin ('' when none)
    margins : relative margin of every verdict [-], by name
    passed : every verdict that fails a run was met
    departed : the run departed
    failure : why the case could not be flown ('' when it was)
    wall_time_s : evaluation time [s]
    """

    margin: float
    requirement: str
    margins: Mapping[str, float] = field(default_factory=dict)
    passed: bool = True
    departed: bool = False
    failure: str = ""
    wall_time_s: float = 0.0

    @property
    def failed(self) -> bool:
        return bool(self.failure)


def _adjusted(cmd: Command, scale: float, start_s: float) -> Command:
    """A command with its amplitude times ``scale``, moved to start at ``start_s`` [s]."""
    if isinstance(cmd, (Step, Doublet, BankToBank)):
        return replace(cmd, amplitude=cmd.amplitude * scale, t_start_s=start_s)
    if isinstance(cmd, Ramp):
        return replace(
            cmd,
            rate_per_s=cmd.rate_per_s * scale,
            t_start_s=start_s,
            t_end_s=start_s + (cmd.t_end_s - cmd.t_start_s),
        )
    if isinstance(cmd, Transition):
        return replace(
            cmd,
            change=cmd.change * scale,
            t_start_s=start_s,
            t_end_s=start_s + (cmd.t_end_s - cmd.t_start_s),
        )
    if isinstance(cmd, Tabulated):
        shift = start_s - cmd.t_s[0]
        return replace(
            cmd,
            t_s=tuple(t + shift for t in cmd.t_s),
            values=tuple(v * scale for v in cmd.values),
        )
    raise TypeError(f"command of type {type(cmd).__name__}: cannot be scaled")


@dataclass(frozen=True)
class WorstCaseProblem:
    """Everything a worst-case evaluation needs, picklable (module docstring).

    Attributes
    ----------
    space : the search space
    config : closed-loop run settings (duration, rate, actuators; calm sensors)
    commands : the scenario's commands (scaled and moved per case)
    nodes : the grid nodes (VT [ft/s], h [ft]) the controllers were designed at
    controllers : the controller flown at each node (the flown designs side by side)
    schedule : those controllers as one schedule (None: the nearest node's controller)
    flown : the flown designs, for the stability margins (empty: margins not judged)
    settings : the requirements (:class:`flightval.worstcase.margins.MarginSettings`)
    aircraft : aircraft name or folder
    gamma_rad : flight-path angle of the trims [rad]
    dryden : Dryden level of the random gust ('none': no random gust)
    discrete_shape : shape of the 1-cosine gust
    """

    space: SearchSpace
    config: SimConfig
    commands: tuple[Command, ...]
    nodes: tuple[tuple[float, float], ...]
    controllers: tuple[LinearController, ...]
    schedule: ControllerSchedule | None
    flown: tuple[FlownDesign, ...]
    settings: MarginSettings
    aircraft: str = "f16"
    gamma_rad: float = 0.0
    dryden: str = "moderate"
    discrete_shape: DiscreteGustShape = "pulse"

    # ---- one case
    def nearest_node(self, vt_fps: float, alt_ft: float) -> int:
        """Index of the grid node nearest to (VT, h), distances scaled by the grid's span."""
        nodes = np.asarray(self.nodes, float)
        span = np.maximum(np.ptp(nodes, axis=0), 1.0)
        d = np.sum(((nodes - [vt_fps, alt_ft]) / span) ** 2, axis=1)
        return int(np.argmin(d))

    def gust(self, case: WorstCase) -> GustHistory | None:
        """The case's gust record (Dryden plus 1-cosine), None for calm air."""
        cfg = self.config
        dryden = None
        if self.dryden != "none" and case.gust_sigma_scale > 0.0:
            p = dryden_parameters(max(case.alt_ft, 0.0), self.dryden)
            k = case.gust_sigma_scale
            p = replace(
                p,
                sigma_u_fps=k * p.sigma_u_fps,
                sigma_v_fps=k * p.sigma_v_fps,
                sigma_w_fps=k * p.sigma_w_fps,
            )
            from flightval.simulate.runner import run_seeds

            seed = run_seeds(case.gust_seed)[0]
            dryden = generate_gusts(dryden_filter(p, case.vt_fps), cfg.dt_s, cfg.n_steps, seed)
        discrete = None
        if case.discrete_gust_fps > 0.0:
            g = DiscreteGust(
                case.discrete_gust_fps,
                case.discrete_gust_length_ft,
                case.discrete_gust_onset_s,
                case.discrete_gust_direction_deg,
                self.discrete_shape,
            )
            discrete = discrete_gust_history(g, case.vt_fps, cfg.dt_s, cfg.n_steps)
        return add_gust(dryden, discrete)

    def case_commands(self, case: WorstCase) -> tuple[Command, ...]:
        """The scenario's commands with the case's scales and start times."""
        return tuple(
            _adjusted(c, s, t)
            for c, s, t in zip(
                self.commands, case.command_scales, case.command_starts_s, strict=True
            )
            if s != 0.0 and command_change(c) != 0.0
        )

    @staticmethod
    def parameter_vector(case: WorstCase) -> np.ndarray | None:
        """The case's CasADi parameter vector (``flightval.models.parameters``), None when the
        case disperses no CasADi model parameter (the nominal aircraft; simulation-side
        parameters act through :meth:`case_config`)."""
        if not case.parameters:
            return None
        from flightval.uncertainty.sampling import split_parameters

        return split_parameters(case.parameters)[0]

    def case_config(self, case: WorstCase) -> SimConfig:
        """The run settings of a case: ``config`` with the case's simulation-side parameters
        (``actuator_bandwidth`` [-], ``actuator_delay_s`` [s], ``sensor_bias`` [measurement
        unit], ``sensor_noise`` [-]) applied by ``with_simulation_parameters``; the delay line
        of ``config`` holds the box's longest delay (``ActuatorSpec.max_delay_s``), so every
        case uses the one compiled loop."""
        if not case.parameters:
            return self.config
        from flightval.simulate.config import with_simulation_parameters
        from flightval.uncertainty.sampling import split_parameters

        sim = split_parameters(case.parameters)[1]
        return with_simulation_parameters(self.config, sim) if sim else self.config

    def trim(self, case: WorstCase, session: ModelSession) -> TrimResult:
        """The trim of the case's aircraft (its model parameters included) at its condition."""
        model = session.model("casadi", self.aircraft)
        cond = FlightCondition(case.vt_fps, case.alt_ft, case.xcg, self.gamma_rad)
        return model.trim(cond, p=self.parameter_vector(case))

    def fly(
        self, case: WorstCase, session: ModelSession, trim: TrimResult | None = None
    ) -> SimResult:
        """The case's closed-loop run on the CasADi model of the dispersed aircraft.

        The model parameters (``case.parameters``) are flown: the aircraft with
        ``parameter_vector(case.parameters)`` is trimmed at the case's condition
        (:meth:`trim`) and flown from there with the same ``p`` (a runtime input of the one
        compiled loop of the session, so no recompilation per case). ``trim`` must be that
        trim (None: computed here).
        """
        from flightval.simulate.runner import simulate_casadi

        model = session.model("casadi", self.aircraft)
        trim = trim or self.trim(case, session)
        ctrl = self.schedule or self.controllers[self.nearest_node(case.vt_fps, case.alt_ft)]
        return simulate_casadi(
            model,
            trim,
            ctrl,
            self.case_config(case),
            commands=self.case_commands(case),
            gust=self.gust(case),
            seed=0,
            session=session,
            p=self.parameter_vector(case),
        )

    def perturbed_linearization(self, case: WorstCase, trim: TrimResult, session: ModelSession):
        """The CasADi linearisation of the perturbed plant at the case's trim (the trim of the
        model with the case's parameters, :meth:`trim`), with the same parameter vector."""
        model = session.model("casadi", self.aircraft)
        return model.linearize(trim, p=self.parameter_vector(case))

    def judge(
        self, case: WorstCase, res: SimResult, trim: TrimResult, session: ModelSession
    ) -> list[RequirementVerdict]:
        """The verdicts of a flown case (:func:`flightval.worstcase.margins.case_verdicts`)."""
        lin = None
        if self.flown and self.settings.stability_margins and self._perturbed():
            lin = self.perturbed_linearization(case, trim, session)
        return case_verdicts(
            res,
            self.case_commands(case),
            self.settings,
            self._margin_loops(case, lin) if lin is not None else (),
            nominal=self.commands,
        )

    def _perturbed(self) -> bool:
        """The plant differs from the designed one: c.g. or CasADi model parameters searched
        (the simulation-side ones do not change the linearisation)."""
        from flightval.models.parameters import parameter

        return any(
            (d.block == "parameter" and parameter(d.name[6:]).where == "casadi") or d.name == "xcg"
            for d in self.space.dimensions
        )

    def _margin_loops(self, case: WorstCase, lin) -> list[tuple[str, Any, Any]]:
        """(design name, G, K) of each flown design around the perturbed plant at the case:
        the design's physical plant at the case's linearisation and the controller flown
        there (the schedule's blend, else the nearest node's)."""
        from flightval.checks import physical_plant_at
        from flightval.lti import loop_transfer

        node = self.nearest_node(case.vt_fps, case.alt_ft)
        out = []
        for fd in self.flown:
            design = fd.designs[node]
            g = physical_plant_at(design, lin)
            ctrl = (
                fd.schedule.controller_at(case.vt_fps, case.alt_ft, self.config.dt_s)
                if fd.schedule is not None
                else design.controller
            )
            _, k = loop_transfer(g, ctrl, "output")
            out.append((fd.name, g, k))
        return out

    def run(self, case: WorstCase, session: ModelSession) -> tuple[Evaluation, Any, list]:
        """(evaluation, run or None, verdicts) of one case, in ``session``."""
        t0 = time.perf_counter()
        try:
            trim = self.trim(case, session)
            if not trim.converged:
                raise RuntimeError(f"trim did not converge: {trim.message}")
            res = self.fly(case, session, trim)
            verdicts = self.judge(case, res, trim, session)
        except Exception as exc:  # a case that cannot be flown must not stop the search
            ev = Evaluation(
                FAILED_MARGIN,
                "",
                failure=f"{type(exc).__name__}: {exc}",
                passed=False,
                wall_time_s=time.perf_counter() - t0,
            )
            return ev, None, []
        worst, margins = worst_of(verdicts)
        ev = Evaluation(
            margin=worst[0],
            requirement=worst[1],
            margins=margins,
            passed=not any(v.fails_run for v in verdicts),
            departed=bool(res.departed),
            wall_time_s=time.perf_counter() - t0,
        )
        return ev, res, verdicts

    def evaluate(self, x: Sequence[float], session: ModelSession | None = None) -> Evaluation:
        """The evaluation of point ``x`` of the box (``session`` None: this process's worker
        session, as on an executor's worker)."""
        case = self.space.decode(x)
        return self.run(case, session if session is not None else worker_session())[0]


def finite_margin(ev: Evaluation) -> float:
    """The objective of an evaluation: its margin, :data:`FAILED_MARGIN` when not finite."""
    return ev.margin if math.isfinite(ev.margin) else FAILED_MARGIN
