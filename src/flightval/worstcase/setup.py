"""From a scenario to a :class:`~flightval.worstcase.problem.WorstCaseProblem`.

``validate_worst_case`` checks the ``[worst_case]`` table against the rest of the scenario
before any work (FILE:LINE errors); ``search_space`` builds the box; ``build_problem`` trims
and designs every envelope point on the CasADi model (the run's own stages,
``flightval.pipeline.trim_stage`` and ``design_stage``) and assembles the controllers flown:
the designs of ``[worst_case] designs`` side by side at each grid node, as one gain schedule
over the grid (``flightval.schedule.flown.ControllerSchedule``) when ``scheduled`` and the grid
has more than one node, else the nearest node's controller.

Uncertain model parameters (:func:`parameter_dimensions`): each parameter dispersed by
``[uncertainty]`` (``flightval.models.parameters``) is a dimension ``param:<name>`` (block
'parameter') over its dispersion's box; the simulation-side ones (actuator bandwidth and
delay, sensor bias and noise) act through ``with_simulation_parameters`` on the run settings
(the delay line sized for the box's longest delay). They act on the whole case: the
dispersed aircraft is trimmed (``CasadiF16.trim`` with ``p``), flown from that trim with the
same ``p`` (``WorstCaseProblem.fly``, one compiled loop for every case) and linearised there
for the disk margins (``linearize`` with ``p``).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

from flightval.errors import InputError
from flightval.models.session import ModelSession
from flightval.scenario import Scenario
from flightval.worstcase.space import Dimension, SearchSpace

__all__ = [
    "build_problem",
    "flown_design_indices",
    "parameter_dimensions",
    "search_space",
    "validate_worst_case",
]


def flown_design_indices(sc: Scenario) -> list[int]:
    """The [[design]] entries flown together: ``[worst_case] designs`` (empty:
    ``simulation.designs``, empty: all), the controllers among them."""
    from flightval.schedule.settings import is_controller_recipe

    cfg = sc.config
    chosen = cfg.worst_case.designs or cfg.simulation.designs or range(len(cfg.design))
    return [di for di in chosen if is_controller_recipe(cfg.design[di].recipe)]


def _span(values: Sequence[float]) -> tuple[float, float]:
    return float(min(values)), float(max(values))


def validate_worst_case(sc: Scenario) -> None:
    """The ``[worst_case]`` table consistent with the scenario (designs, envelope box,
    commands), checked before any work.

    Raises
    ------
    InputError
        ``FILE:LINE: key 'worst_case.<key>': ...; allowed: ...``.
    """
    from flightval.design.recipes import RECIPE_REFERENCES
    from flightval.pipeline.common import command_clash

    cfg = sc.config
    wc = cfg.worst_case
    n = len(cfg.design)
    bad = [d for d in wc.designs if d >= n]
    if bad:
        raise sc.error(
            "worst_case.designs",
            f"indices {bad} beyond the {n} [[design]] entries",
            f"0..{n - 1}" if n else "no [[design]] entries exist",
        )
    flown = flown_design_indices(sc)
    if not flown:
        raise sc.error(
            "worst_case.designs",
            "the worst-case search needs a controller design",
            "indices of [[design]] entries with recipe pitch_rate_cas or lateral_ltr",
        )
    clash = command_clash(sc, flown)
    if clash:
        i, j, surface = clash
        raise sc.error(
            "worst_case.designs",
            f"design[{i}] and design[{j}] both command the {surface}",
            "[[design]] entries commanding distinct surfaces",
        )
    for key, grid in (("vt_fps", cfg.envelope.vt_fps), ("alt_ft", cfg.envelope.alt_ft)):
        box = getattr(wc, key)
        lo, hi = _span(grid)
        if box and (box[0] < lo - 1e-9 or box[1] > hi + 1e-9):
            raise sc.error(
                f"worst_case.{key}",
                f"{list(box)} is outside the envelope's range [{lo:g}, {hi:g}]",
                f"a pair [lo, hi] within [{lo:g}, {hi:g}] (envelope.{key}), or [] for it",
            )
    offered = {r for di in flown for r in RECIPE_REFERENCES[cfg.design[di].recipe]}
    for i, c in enumerate(cfg.simulation.command):
        if c.kind != "none" and c.amplitude != 0.0 and c.channel not in offered:
            raise sc.error(
                f"simulation.command[{i}].channel",
                f"{c.channel!r} is not a reference of the controllers the worst-case search flies",
                ", ".join(sorted(offered)),
            )
    if wc.optimizer == "differential_evolution" and not search_space(sc).dimensions:
        raise sc.error(
            "worst_case.vt_fps",
            "nothing to search: every dimension is fixed (lo == hi)",
            "at least one [lo, hi] pair with lo < hi",
        )


def parameter_dimensions(sc: Scenario) -> tuple[Dimension, ...]:
    """The uncertain-parameter block (module docstring): a dimension ``param:<name>`` per
    parameter dispersed by ``[uncertainty]``, over its value box
    (``flightval.uncertainty.dispersions.Dispersion.value_bounds`` at ``coverage_sigma``):
    the CasADi model parameters and the simulation-side ones (``actuator_bandwidth`` [-],
    ``actuator_delay_s`` [s], ``sensor_bias`` [measurement unit]), the latter applied through
    ``with_simulation_parameters`` (``WorstCaseProblem.fly``). ``sensor_noise`` is not
    searched: the search flies calm sensors (a deterministic objective), where a noise
    multiplier changes nothing."""
    unc = getattr(sc.config, "uncertainty", None)
    if unc is None or not getattr(unc, "parameter", ()):
        return ()
    from flightval.models.parameters import parameter
    from flightval.uncertainty.dispersions import dispersions

    out = []
    for d in dispersions(unc):
        par = parameter(d.name)
        lo, hi = d.value_bounds(unc.coverage_sigma)
        if par.where in ("casadi", "simulation") and hi > lo and d.name != "sensor_noise":
            out.append(Dimension(f"param:{d.name}", lo, hi, par.unit, "parameter"))
    return tuple(out)


def _delay_capacity(cfg: Any, dims: Sequence[Dimension]) -> Any:
    """``cfg`` with ``ActuatorSpec.max_delay_s`` [s] at the searched delay's upper bound, so
    that one compiled loop flies every case of the search."""
    from flightval.simulate.config import with_delay_capacity

    top = [d.upper for d in dims if d.name == "param:actuator_delay_s"]
    return with_delay_capacity(cfg, top[0]) if top else cfg


def search_space(sc: Scenario) -> SearchSpace:
    """The box of ``[worst_case]`` (``flightval.worstcase.space``): each pair [lo, hi] with
    lo < hi a dimension, lo == hi a fixed value; empty pairs take their defaults."""
    cfg = sc.config
    wc = cfg.worst_case
    env = cfg.envelope
    specs: list[tuple[str, Sequence[float], str, str, bool]] = [
        ("vt_fps", wc.vt_fps or _span(env.vt_fps), "ft/s", "condition", False),
        ("alt_ft", wc.alt_ft or _span(env.alt_ft), "ft", "condition", False),
        ("xcg", wc.xcg or (cfg.aircraft.xcg,) * 2, "fraction cbar", "condition", False),
    ]
    dryden = wc.dryden != "none"
    discrete = wc.discrete_gust_fps[1] > 0.0
    specs += [
        ("gust_sigma_scale", wc.gust_sigma_scale if dryden else (0.0, 0.0), "-", "gust", False),
        ("gust_seed", wc.gust_seed if dryden else (0, 0), "-", "gust", True),
        ("discrete_gust_fps", wc.discrete_gust_fps, "ft/s", "gust", False),
    ]
    for key, unit in (("length_ft", "ft"), ("onset_s", "s"), ("direction_deg", "deg")):
        pair = getattr(wc, f"discrete_gust_{key}")
        specs.append(
            (f"discrete_gust_{key}", pair if discrete else pair[:1] * 2, unit, "gust", False)
        )
    # the entries scenario_commands flies (not 'none', not of zero amplitude), in file order
    ids = tuple(
        i for i, c in enumerate(cfg.simulation.command) if c.kind != "none" and c.amplitude != 0.0
    )
    for i in ids:
        c = cfg.simulation.command[i]
        specs.append((f"command{i}_scale", wc.command_scale, "-", "command", False))
        specs.append(
            (f"command{i}_start_s", wc.command_start_s or (c.start_s,) * 2, "s", "command", False)
        )
    dims: list[Dimension] = []
    fixed: dict[str, float] = {}
    for name, (lo, hi), unit, block, integer in (
        (s[0], (float(s[1][0]), float(s[1][-1])), *s[2:]) for s in specs
    ):
        if hi > lo:
            dims.append(Dimension(name, lo, hi, unit, block, integer))  # type: ignore[arg-type]
        else:
            fixed[name] = lo
    dims += parameter_dimensions(sc)
    return SearchSpace(tuple(dims), fixed, ids)


def _schedule(controllers: Sequence[Any], trims: Sequence[Any], vts, alts):
    from flightval.schedule.flown import ControllerSchedule

    return ControllerSchedule(tuple(vts), tuple(alts), tuple(controllers), tuple(trims))


def build_problem(sc: Scenario, session: ModelSession, progress: bool = False):
    """Trim and design every envelope point (CasADi) and assemble the problem (module
    docstring).

    Raises
    ------
    InputError
        When no envelope point can be trimmed or a flown design failed at every point.
    """
    from flightval.design.controller import combine_controllers
    from flightval.pipeline.common import requirement_settings, scenario_commands, sim_config
    from flightval.pipeline.design_stage import design_all
    from flightval.pipeline.progress import RunProgress
    from flightval.pipeline.trim_stage import trim_points
    from flightval.simulate.config import SensorSpec
    from flightval.simulate.monitor import FlightLimits
    from flightval.worstcase.margins import MarginSettings
    from flightval.worstcase.problem import FlownDesign, WorstCaseProblem

    cfg = sc.config
    wc = cfg.worst_case
    with RunProgress(progress) as prog:
        points = trim_points(sc, ["casadi"], prog, session).points
        designs = design_all(sc, points, prog).designs
    flown = flown_design_indices(sc)
    nodes = [p for p in points if p.trimmed and all((di, p.index) in designs for di in flown)]
    if not nodes:
        raise sc.error(
            "envelope.vt_fps",
            "no envelope point was trimmed and designed on the CasADi model",
            "flight conditions inside the F-16 envelope where every flown design succeeds",
        )
    vts = sorted({p.condition.vt_fps for p in nodes})
    alts = sorted({p.condition.alt_ft for p in nodes})
    index = {(p.condition.vt_fps, p.condition.alt_ft): p for p in nodes}
    full_grid = all((v, a) in index for v in vts for a in alts) and len(vts) * len(alts) > 1
    order = [index[(v, a)] for v in vts for a in alts] if full_grid else nodes
    controllers = tuple(
        combine_controllers([designs[(di, p.index)].controller for di in flown]) for p in order
    )
    trims = [p.trims["casadi"] for p in order]
    scheduled = wc.scheduled and full_grid
    schedule = _schedule(controllers, trims, vts, alts) if scheduled else None
    flown_designs = tuple(
        FlownDesign(
            cfg.design[di].recipe
            if [cfg.design[d].recipe for d in flown].count(cfg.design[di].recipe) == 1
            else f"{cfg.design[di].recipe}_{di}",
            tuple(designs[(di, p.index)] for p in order),
            _schedule([designs[(di, p.index)].controller for p in order], trims, vts, alts)
            if scheduled
            else None,
        )
        for di in flown
    )
    sim = cfg.simulation
    lim = sim.limits
    base = sim_config(sc, controllers[0].measurements)
    from dataclasses import replace

    run_cfg = replace(base, duration_s=wc.duration_s or sim.duration_s, sensors=SensorSpec())
    run_cfg = _delay_capacity(run_cfg, parameter_dimensions(sc))
    req = requirement_settings(sc)
    settings = MarginSettings(
        limits=FlightLimits(
            math.radians(lim.alpha_min_deg),
            math.radians(lim.alpha_max_deg),
            lim.nz_min_g,
            lim.nz_max_g,
        ),
        tracking_rms_fraction=wc.tracking_rms_fraction,
        disk_margin_alpha=float(req.disk_margin_alpha),
        disk_margin_judged=str(req.disk_margin_judged),
        stability_margins=wc.stability_margins,
    )
    if not search_space(sc).dimensions and wc.optimizer == "differential_evolution":
        raise InputError("worst-case search: every dimension is fixed")
    return WorstCaseProblem(
        space=search_space(sc),
        config=run_cfg,
        commands=tuple(scenario_commands(sc)),
        nodes=tuple((p.condition.vt_fps, p.condition.alt_ft) for p in order),
        controllers=controllers,
        schedule=schedule,
        flown=flown_designs,
        settings=settings,
        aircraft=str(cfg.aircraft.name),
        gamma_rad=math.radians(cfg.envelope.gamma_deg),
        dryden=wc.dryden,
        discrete_shape=wc.discrete_gust_shape,
    )
