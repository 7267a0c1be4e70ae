"""Checks before any work starts: recipe names and parameters, the aircraft data, the
simulation's choices and size, and the Dask scheduler (``check_scheduler``)."""

from __future__ import annotations

import math
from pathlib import Path

from flightval.errors import InputError
from flightval.pipeline.common import command_clash, flown_designs, outer_references
from flightval.scenario import Scenario

__all__ = ["check_scheduler", "validate_before_work"]


def _validate_aircraft(sc: Scenario) -> None:
    """The scenario's aircraft exists, its data files read (``aircraft.name``), and a JSBSim
    model is asked for only with the f16."""
    from flightval.aircraft import check_aircraft_data

    cfg = sc.config
    name = cfg.aircraft.name
    try:
        check_aircraft_data(name)
    except InputError as exc:
        problem, _, allowed = str(exc).partition("; allowed: ")
        raise sc.error(
            "aircraft.name", problem, allowed or "a well-formed aircraft folder"
        ) from None
    models = {*cfg.envelope.models, *cfg.simulation.models}
    if "jsbsim" in models and Path(str(name)).name != "f16":
        key = "envelope.models" if "jsbsim" in cfg.envelope.models else "simulation.models"
        raise sc.error(
            key,
            f"the JSBSim model flies only the f16, not aircraft.name = {name!r}",
            "casadi (with any aircraft folder), or aircraft.name = 'f16' for jsbsim",
        )


def _validate_sim_memory(sc: Scenario) -> None:
    """Refuse a run whose estimated memory (``SIM_BYTES_PER_SAMPLE`` per controller sample) is
    above ``SIM_MEMORY_LIMIT_BYTES``, naming the key that made it so."""
    from flightval.scenario import SIM_BYTES_PER_SAMPLE, SIM_MEMORY_LIMIT_BYTES

    sim = sc.config.simulation
    duration, rate = sim.duration_s, sim.controller_rate_hz
    samples = math.ceil(duration * rate)
    estimate = samples * SIM_BYTES_PER_SAMPLE
    if estimate <= SIM_MEMORY_LIMIT_BYTES:
        return
    max_samples = SIM_MEMORY_LIMIT_BYTES // SIM_BYTES_PER_SAMPLE
    rate_only = (
        "simulation.controller_rate_hz" in sc.overrides
        and "simulation.duration_s" not in sc.overrides
    )
    key = "simulation.controller_rate_hz" if rate_only else "simulation.duration_s"
    raise sc.error(
        key,
        f"simulation.duration_s {duration:g} s x simulation.controller_rate_hz {rate:g} Hz = "
        f"{samples:,} samples per run, estimated {estimate / 1e9:.1f} GB of memory "
        f"(~{SIM_BYTES_PER_SAMPLE / 1000:g} kB per sample: the run's arrays, its log and the "
        f"replay of the log), above the limit of {SIM_MEMORY_LIMIT_BYTES / 1024**3:g} GiB per run",
        f"duration_s x controller_rate_hz <= {max_samples:,} samples (e.g. "
        f"{max_samples / rate:.0f} s at {rate:g} Hz, or {max_samples / duration:.0f} Hz for "
        f"{duration:g} s)",
    )


def _validate_transition(sc: Scenario, design_references: set[str]) -> None:
    """The keys of a transition flight (``simulation.start_vt_fps`` > 0): the start inside the
    grid, a scheduled flight, the outer loops on a design with a 'q' reference, the limits in
    order, transition commands and their corners; without a transition flight, none of its
    keys may be set."""
    cfg = sc.config
    sim = cfg.simulation
    ap = sim.autopilot
    if not sim.transition:
        alone = (
            ("simulation.autopilot.enabled", ap.enabled, "false"),
            ("simulation.gust_vt_fps", sim.gust_vt_fps != 0.0, "0"),
            ("simulation.jsbsim_node_trims", sim.jsbsim_node_trims != "start", "'start'"),
        )
        for key, given, allowed in alone:
            if given:
                raise sc.error(
                    key,
                    "set without a transition flight (simulation.start_vt_fps = 0)",
                    f"simulation.start_vt_fps > 0 inside the grid, or {allowed}",
                )
        for i, c in enumerate(sim.command):
            if c.kind == "transition":
                raise sc.error(
                    f"simulation.command[{i}].kind",
                    "'transition' needs a transition flight (simulation.start_vt_fps = 0)",
                    "simulation.start_vt_fps > 0 inside the grid, or another kind",
                )
    else:
        env = cfg.envelope
        for key, value, grid, unit in (
            ("start_vt_fps", sim.start_vt_fps, env.vt_fps, "ft/s"),
            ("start_alt_ft", sim.start_alt_ft, env.alt_ft, "ft"),
        ):
            lo, hi = min(grid), max(grid)
            if not lo <= value <= hi:
                raise sc.error(
                    f"simulation.{key}",
                    f"{value:g} {unit} is outside the schedule grid (envelope {lo:g} .. {hi:g})",
                    f"{lo:g} .. {hi:g} {unit}",
                )
        if len(env.vt_fps) * len(env.alt_ft) < 2:
            raise sc.error(
                "envelope.vt_fps",
                "a transition flight flies the gain schedule: the grid has one point",
                "at least two envelope points (envelope.vt_fps or envelope.alt_ft)",
            )
        if not sim.scheduled or not any(cfg.design[d].scheduled for d in flown_designs(sc)):
            raise sc.error(
                "simulation.scheduled",
                "a transition flight flies the gain schedule, none is flown",
                "simulation.scheduled = true with a scheduled [[design]]",
            )
        for key, given, problem, allowed in (
            ("points", bool(sim.points), "a transition flight starts at its start condition", "[]"),
            (
                "monte_carlo_runs",
                sim.monte_carlo_runs > 0,
                "the Monte Carlo runs fly the envelope points, not a transition flight",
                "0",
            ),
        ):
            if given:
                raise sc.error(f"simulation.{key}", problem, allowed)
        if ap.enabled and "q" not in design_references:
            raise sc.error(
                "simulation.autopilot.enabled",
                "the outer loops drive a 'q' reference; no controller flown has one",
                "a [[design]] with recipe pitch_rate_cas flown, or enabled = false",
            )
    lim = sim.limits
    for lo_key, lo, hi_key, hi in (
        ("alpha_min_deg", lim.alpha_min_deg, "alpha_max_deg", lim.alpha_max_deg),
        ("nz_min_g", lim.nz_min_g, "nz_max_g", lim.nz_max_g),
    ):
        if not hi > lo:
            raise sc.error(
                f"simulation.limits.{hi_key}",
                f"{hi:g} is not above simulation.limits.{lo_key} = {lo:g}",
                f"> {lo:g}",
            )
    for i, c in enumerate(sim.command):
        if c.blend_s == 0.0:
            continue
        if c.kind != "transition":
            raise sc.error(
                f"simulation.command[{i}].blend_s",
                f"corners apply to kind 'transition' only, not {c.kind!r}",
                "0 (or kind = 'transition')",
            )
        if c.blend_s > c.width_s / 2:
            raise sc.error(
                f"simulation.command[{i}].blend_s",
                f"{c.blend_s:g} s is more than half of width_s = {c.width_s:g} s",
                f"0 .. {c.width_s / 2:g} s",
            )


def check_scheduler(sc: Scenario, address: str | None, timeout_s: float = 5.0) -> None:
    """Contact the Dask scheduler ``address`` before any work starts, when the scenario will
    use it (simulation enabled and ``simulation.monte_carlo_runs`` > 0; otherwise it is not
    contacted): ``flightval.executors.check_scheduler_address``.

    Raises
    ------
    InputError
        ``--scheduler ADDRESS: ...`` when the address is malformed or nothing answers there.
    """
    from flightval.executors import check_scheduler_address

    sim = sc.config.simulation
    if address is None or not sim.enabled or sim.monte_carlo_runs == 0:
        return
    check_scheduler_address(address, timeout_s)


def validate_before_work(sc: Scenario) -> None:
    """Recipe names and parameters, the aircraft data, and simulation choices and size,
    checked before any work starts (the Dask scheduler: ``check_scheduler``)."""
    from flightval.design.recipes import RECIPE_REFERENCES, validate_scenario_designs

    validate_scenario_designs(sc)
    _validate_aircraft(sc)
    from flightval.uncertainty.dispersions import validate_uncertainty

    validate_uncertainty(sc)
    cfg = sc.config
    sim = cfg.simulation
    n_designs = len(cfg.design)
    n_points = len(cfg.envelope.vt_fps) * len(cfg.envelope.alt_ft)
    bad_designs = [d for d in sim.designs if d >= n_designs]
    if bad_designs:
        raise sc.error(
            "simulation.designs",
            f"indices {bad_designs} beyond the {n_designs} [[design]] entries",
            f"0..{n_designs - 1}",
        )
    bad = [p for p in sim.points if p >= n_points]
    if bad:
        raise sc.error(
            "simulation.points",
            f"indices {bad} beyond the {n_points} envelope points",
            f"0..{n_points - 1}",
        )
    if not sim.enabled:
        return
    for key, what in (("models", "models to fly"), ("seeds", "seeds (one run each)")):
        if not getattr(sim, key):
            raise sc.error(
                f"simulation.{key}",
                "empty list while the simulation is enabled (nothing would run)",
                f"at least one of the {what}, or simulation.enabled = false",
            )
    _validate_sim_memory(sc)
    if not flown_designs(sc):
        raise sc.error(
            "simulation.enabled",
            "simulations need a controller design",
            "a [[design]] with recipe pitch_rate_cas or lateral_ltr, or enabled = false",
        )
    clash = command_clash(sc, flown_designs(sc))
    if clash:
        i, j, surface = clash
        raise sc.error(
            "simulation.designs",
            f"design[{i}] and design[{j}] ({cfg.design[i].recipe}) both command the "
            f"{surface}; controllers flown together must command different surfaces",
            "indices of [[design]] entries with distinct surfaces, e.g. "
            f"simulation.designs = [{i}] (empty: all, when they do not clash)",
        )
    offered = {r for di in flown_designs(sc) for r in RECIPE_REFERENCES[cfg.design[di].recipe]}
    _validate_transition(sc, offered)
    offered |= set(outer_references(sc))
    for i, c in enumerate(sim.command):
        if c.kind != "none" and c.channel not in offered:
            raise sc.error(
                f"simulation.command[{i}].channel",
                f"{c.channel!r} is not a reference of the controllers flown"
                + (
                    " (vt, alt, gamma: references of simulation.autopilot in a transition flight)"
                    if c.channel in ("vt", "alt", "gamma")
                    else ""
                ),
                ", ".join(sorted(offered)),
            )
