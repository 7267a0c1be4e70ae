"""Small helpers several stages share: requirement settings, point labels, the designs
flown together, the scenario's commands and gust parameters."""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

from flightval.design.controller import LinearController, combine_controllers
from flightval.linearize import Linearization
from flightval.requirements.policy import RequirementSettings
from flightval.scenario import Scenario
from flightval.scenario.config import SimulationConfig, to_plain

__all__ = [
    "DEG",
    "SENSOR_NOISE_STD",
    "command_clash",
    "flown_designs",
    "gust_parameters",
    "outer_loops",
    "outer_references",
    "point_label",
    "requirement_settings",
    "scenario_commands",
    "sim_config",
    "sim_controller",
]

DEG = math.pi / 180.0


def requirement_settings(sc: Scenario) -> RequirementSettings:
    """The scenario's ``[requirements]`` as typed settings."""
    cfg = sc.config
    return RequirementSettings.from_tables(to_plain(cfg.requirements), to_plain(cfg.bounds))


def point_label(vt_fps: float, alt_ft: float) -> str:
    """The label of an envelope point at airspeed ``vt_fps`` [ft/s] and altitude ``alt_ft``
    [ft], e.g. 'vt502_h10000'."""
    return f"vt{vt_fps:g}_h{alt_ft:g}"


def scenario_commands(sc: Scenario) -> list:
    """The ``[[simulation.command]]`` entries as commands (``flightval.simulate.commands``);
    'none' and zero-amplitude entries are left out."""
    from flightval.simulate import commands as cmd

    out: list[cmd.Command] = []
    for c in sc.config.simulation.command:
        kind, sig, amp = c.kind, c.channel, c.amplitude
        if kind == "none" or amp == 0.0:
            continue
        if kind == "step":
            out.append(cmd.Step(sig, amp, c.start_s))
        elif kind == "doublet":
            out.append(cmd.Doublet(sig, amp, c.start_s, c.width_s))
        elif kind == "ramp":
            out.append(cmd.Ramp(sig, amp / c.width_s, c.start_s, c.start_s + c.width_s))
        elif kind == "bank_to_bank":
            out.append(cmd.BankToBank(sig, amp, c.start_s, c.width_s))
        elif kind == "transition":
            end = c.start_s + c.width_s
            # rounded corners of blend_s each (0: width_s / 6; simulation.command[].blend_s)
            blend = c.blend_s or c.width_s / 6.0
            out.append(cmd.Transition(sig, amp, c.start_s, end, blend))
    return out


def command_clash(sc: Scenario, indices) -> tuple[int, int, str] | None:
    """The first two designs among ``indices`` that command the same surface, or None."""
    from flightval.design.recipes import RECIPE_COMMANDS

    owner: dict[str, int] = {}
    for di in indices:
        for surface in RECIPE_COMMANDS[sc.config.design[di].recipe]:
            if surface in owner:
                return owner[surface], di, surface
            owner[surface] = di
    return None


def flown_designs(sc: Scenario) -> list[int]:
    """Indices of the [[design]] entries whose controllers fly together in simulations:
    those of ``simulation.designs`` (empty: all) whose recipe is a controller (decided from the
    recipe registry before anything is designed: an estimator commands no surface)."""
    from flightval.schedule.settings import is_controller_recipe

    designs = sc.config.design
    chosen = sc.config.simulation.designs or range(len(designs))
    return [di for di in chosen if is_controller_recipe(designs[di].recipe)]


def sim_controller(
    sc: Scenario,
    designs: Mapping[tuple[int, int], Any],
    point_index: int,
    node_index: int | None = None,
    outer_lins: Mapping[int, Linearization] | None = None,
) -> LinearController:
    """The controllers flown at a point, side by side.

    With ``node_index``, scheduled designs take the controller of that grid node and the
    others keep the point's own (the blend of a schedule then only moves the scheduled ones).
    With ``outer_lins`` (point index -> its CasADi linearisation) and
    ``simulation.autopilot.enabled``, the controller with a 'q' reference gets the outer loops
    of :func:`outer_loops`, their gains from the linearisation of the point its controller
    was designed at.
    """
    ctrls = []
    for di in flown_designs(sc):
        scheduled = sc.config.design[di].scheduled and node_index is not None
        node = node_index if scheduled and node_index is not None else point_index
        c = designs[(di, node)].controller
        if outer_lins is not None and "q" in c.references:
            c = outer_loops(sc, c, outer_lins[node])
        ctrls.append(c)
    return combine_controllers(ctrls)


def outer_loops(sc: Scenario, controller: LinearController, lin: Linearization) -> LinearController:
    """``controller`` (a 'q' reference) with the flight-path / altitude hold and autothrottle of
    ``[simulation.autopilot]`` composed (``flightval.design.autopilot``), the gains from ``lin``;
    the controller unchanged when the autopilot is not enabled."""
    from flightval.design.autopilot import autopilot_gains, with_autopilot

    ap = sc.config.simulation.autopilot
    if not ap.enabled:
        return controller
    gains = autopilot_gains(
        lin,
        gamma_bandwidth=ap.gamma_bandwidth,
        altitude_separation=ap.altitude_separation,
        speed_bandwidth_rps=ap.speed_bandwidth_rps,
        altitude_hold=ap.altitude_hold,
        autothrottle=ap.autothrottle,
    )
    return with_autopilot(controller, gains)


def outer_references(sc: Scenario) -> tuple[str, ...]:
    """The command channels ``[simulation.autopilot]`` adds: 'alt' with the altitude hold,
    else 'gamma'; 'vt' with the autothrottle (none when it is not enabled)."""
    ap = sc.config.simulation.autopilot
    if not ap.enabled:
        return ()
    return ("alt" if ap.altitude_hold else "gamma",) + (("vt",) if ap.autothrottle else ())


#: Standard deviation of the sensor noise with ``simulation.sensor_noise`` (alpha [rad],
#: q [rad/s], nz [g]): 0.1 deg, 0.05 deg/s and 0.01 g.
SENSOR_NOISE_STD: dict[str, float] = {"alpha": 0.1 * DEG, "q": 0.05 * DEG, "nz": 0.01}


def sim_config(sc: Scenario, measurements: tuple[str, ...]) -> Any:
    """The ``SimConfig`` every run of the scenario flies (deterministic, Monte Carlo,
    transition): duration, controller period, and the sensor noise on the measured signals."""
    from flightval.simulate.config import SensorSpec, SimConfig

    sim = sc.config.simulation
    noise = SENSOR_NOISE_STD if sim.sensor_noise else {}
    return SimConfig(
        duration_s=sim.duration_s,
        dt_s=1.0 / sim.controller_rate_hz,
        sensors=SensorSpec(noise_std={k: v for k, v in noise.items() if k in measurements}),
    )


def gust_parameters(sim: SimulationConfig, alt_ft: float):
    """Dryden parameters of a run at altitude ``alt_ft`` [ft] from the scenario's
    ``[simulation]`` (None: calm air)."""
    from flightval.turbulence import dryden_parameters

    if sim.gust == "none" and sim.gust_sigma_fps == 0:
        return None
    return dryden_parameters(
        max(alt_ft, 0.0),
        None if sim.gust_sigma_fps > 0 else sim.gust,
        sigma_fps=sim.gust_sigma_fps or None,
        length_ft=sim.gust_scale_ft or None,
    )
