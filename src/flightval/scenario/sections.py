"""The tables of a scenario as typed, frozen dataclasses (one per table of ``SCHEMA``).

Field names are the TOML key names (they carry their units); keys with ``choices`` are
``Literal`` types from ``flightval.scenario.choices``; lists are tuples. No field has a default
here: every value comes from the validated data, whose defaults come from ``SCHEMA`` alone
(``flightval.scenario.config.ScenarioConfig.from_validated`` builds these). The meaning, range
and default of every key is in the README's scenario-key table.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

from flightval.scenario.choices import (
    CommandChannel,
    CommandKind,
    DiskMarginJudged,
    FlightPhase,
    GustLevel,
    GustOutput,
    LogLevel,
    ModelName,
    NodeTrims,
    NonsquareRule,
    ReportKind,
    RequirementGroup,
)


@dataclass(frozen=True)
class ScenarioInfo:
    """``[scenario]``.

    Attributes
    ----------
    name : scenario name (used in log and report names)
    description : one line shown in the report
    """

    name: str
    description: str


@dataclass(frozen=True)
class AircraftConfig:
    """``[aircraft]``.

    Attributes
    ----------
    name : bundled aircraft or a data folder
    xcg : c.g. [fraction cbar]
    """

    name: str
    xcg: float


@dataclass(frozen=True)
class EnvelopeConfig:
    """``[envelope]``: the grid of trim points.

    Attributes
    ----------
    vt_fps : true airspeeds [ft/s]
    alt_ft : altitudes [ft]
    gamma_deg : flight-path angle [deg]
    models : models trimmed and linearised at each point
    """

    vt_fps: tuple[float, ...]
    alt_ft: tuple[float, ...]
    gamma_deg: float
    models: tuple[ModelName, ...]


@dataclass(frozen=True)
class DesignConfig:
    """One ``[[design]]`` entry.

    Attributes
    ----------
    recipe : design recipe (``flightval.design.recipes``)
    scheduled : gain-schedule this design over the grid
    params : keyword parameters of the recipe, read-only (nested tables read-only too, arrays
        as tuples); validated by the recipe, not by the schema
    """

    recipe: str
    scheduled: bool
    params: Mapping[str, Any]


@dataclass(frozen=True)
class BoundsConfig:
    """``[bounds]``: the robustness bounds checked on the linear loops.

    Attributes
    ----------
    gust_sigma_fps : gust intensity for the attenuation bound [ft/s] (0: no bound)
    gust_scale_ft : gust scale length [ft]
    flex_wn_rps : neglected flexible mode frequency [rad/s] (0: none)
    flex_zeta : neglected flexible mode damping [-]
    multiplicative_num, multiplicative_den : m(s) numerator and denominator coefficients
    model_form : also check the CasADi-vs-JSBSim m(w)
    model_form_required : a failed model-form check fails the run
    gust_output : output whose gust error the attenuation bound limits
    gust_allowed_error : allowed gust error of that output [its convention unit]
    gust_band_rps : gust band upper end [rad/s]
    reduced_model_keep_below_rps : reduced-order model keeps slower modes [rad/s] (0: off)
    """

    gust_sigma_fps: float
    gust_scale_ft: float
    flex_wn_rps: float
    flex_zeta: float
    multiplicative_num: tuple[float, ...]
    multiplicative_den: tuple[float, ...]
    model_form: bool
    model_form_required: bool
    gust_output: GustOutput
    gust_allowed_error: float
    gust_band_rps: float
    reduced_model_keep_below_rps: float


@dataclass(frozen=True)
class RequirementsConfig:
    """``[requirements]`` (docs/requirements.md).

    Attributes
    ----------
    gain_margin_db : loop-at-a-time gain margin [dB]
    phase_margin_deg : loop-at-a-time phase margin [deg]
    margin_bands : MIL-F-9490D frequency bands
    structural_mode_hz : first structural mode for margin_bands [Hz] (0: none)
    disk_margin_alpha : multiloop disk margin [-]
    disk_margin_judged : disk margin judged (the other is shown beside it)
    flight_phase : MIL-F-8785C flight-phase category
    combat : Category A combat / ground attack
    level : required flying-qualities Level [-]
    rise_time_max_s : calm-air 10-90 % rise time at most [s]
    overshoot_max_pct : calm-air overshoot at most [%]
    settling_time_max_s : calm-air 2 % settling time at most [s]
    steady_state_error_max : calm-air final error at most [fraction of the step]
    gust_rms_alpha_max_rad : gust-only RMS alpha at most [rad] (0: not judged)
    gust_rms_q_max_rps : gust-only RMS q at most [rad/s] (0: not judged)
    gust_rms_nz_max_g : gust-only RMS nz at most [g] (0: not judged)
    surface_position_max_frac : gust-only peak deflection at most [fraction of travel]
    surface_rate_max_frac : gust-only peak surface rate at most [fraction of the rate limit]
    monte_carlo_p_exceed_max : Monte Carlo: upper 95 % bound of P(departure) and of P(beyond a
        limit) at most [-] (0: not judged)
    fail_on : requirement groups whose failure fails the run
    judged_models : models whose linear-plant verdicts may fail the run
    """

    gain_margin_db: float
    phase_margin_deg: float
    margin_bands: bool
    structural_mode_hz: float
    disk_margin_alpha: float
    disk_margin_judged: DiskMarginJudged
    flight_phase: FlightPhase
    combat: bool
    level: int
    rise_time_max_s: float
    overshoot_max_pct: float
    settling_time_max_s: float
    steady_state_error_max: float
    gust_rms_alpha_max_rad: float
    gust_rms_q_max_rps: float
    gust_rms_nz_max_g: float
    surface_position_max_frac: float
    surface_rate_max_frac: float
    monte_carlo_p_exceed_max: float
    fail_on: tuple[RequirementGroup, ...]
    judged_models: tuple[ModelName, ...]


@dataclass(frozen=True)
class ScheduleConfig:
    """``[schedule]``: the gain-schedule check.

    Attributes
    ----------
    enabled : run the gain-schedule check
    refine : add midpoints where a cell fails
    min_spacing_vt_fps : refinement stops at this VT spacing [ft/s]
    min_spacing_alt_ft : refinement stops at this altitude spacing [ft]
    xcg : c.g. values, one schedule each [fraction cbar] (empty: aircraft.xcg)
    nonsquare_rule : non-square plant: exact closed loops decide, or the additive bound too
    """

    enabled: bool
    refine: bool
    min_spacing_vt_fps: float
    min_spacing_alt_ft: float
    xcg: tuple[float, ...]
    nonsquare_rule: NonsquareRule


@dataclass(frozen=True)
class CommandConfig:
    """One ``[[simulation.command]]`` entry.

    Attributes
    ----------
    kind : command shape
    channel : controller reference it drives
    amplitude : [rad] or [rad/s] or [g] per channel
    start_s : command start [s]
    width_s : doublet half-width, ramp or transition duration, bank hold time [s]
    blend_s : transition: rounded corners of the rate profile [s] (0: width_s / 6)
    """

    kind: CommandKind
    channel: CommandChannel
    amplitude: float
    start_s: float
    width_s: float
    blend_s: float


@dataclass(frozen=True)
class AutopilotConfig:
    """``[simulation.autopilot]``: outer loops of a transition flight
    (``flightval.design.autopilot``).

    Attributes
    ----------
    enabled : compose the outer loops with the design that has a 'q' reference
    altitude_hold : PI altitude hold around the gamma loop
    autothrottle : PI speed hold on the throttle
    gamma_bandwidth : gamma-loop crossover as a fraction of L_alpha [-]
    altitude_separation : gamma-loop / altitude-loop crossover ratio [-]
    speed_bandwidth_rps : autothrottle crossover [rad/s]
    """

    enabled: bool
    altitude_hold: bool
    autothrottle: bool
    gamma_bandwidth: float
    altitude_separation: float
    speed_bandwidth_rps: float


@dataclass(frozen=True)
class LimitsConfig:
    """``[simulation.limits]``: limits monitored along a transition flight
    (``flightval.simulate.monitor``).

    Attributes
    ----------
    alpha_min_deg, alpha_max_deg : angle of attack allowed [deg]
    nz_min_g, nz_max_g : load factor allowed [g]
    saturation_max_s : time allowed at a surface position or rate limit, per surface, and of
        the throttle at 0 or 1 [s]
    tracking_max_fraction : max |reference - response| allowed, fraction of the commanded
        change of the channel [-]
    tracking_rms_fraction : RMS of reference - response allowed, fraction of that change [-]
    """

    alpha_min_deg: float
    alpha_max_deg: float
    nz_min_g: float
    nz_max_g: float
    saturation_max_s: float
    tracking_max_fraction: float
    tracking_rms_fraction: float


@dataclass(frozen=True)
class SimulationConfig:
    """``[simulation]``: the closed-loop nonlinear runs.

    Attributes
    ----------
    enabled : run nonlinear simulations
    models : models flown
    duration_s : simulated time per run [s]
    controller_rate_hz : sample rate of the controller software [Hz]
    gust : Dryden intensity level
    gust_sigma_fps : overrides the level's vertical intensity when > 0 [ft/s]
    gust_scale_ft : overrides the standard's scale lengths when > 0 [ft]
    seeds : one run per seed and point
    sensor_noise : add sensor noise
    monte_carlo_runs : extra seeded runs per point (0: none)
    log : what a deterministic (or transition) run writes to its MCAP log
    monte_carlo_log : what a Monte Carlo run writes to its MCAP log
    points : indices of envelope points to simulate (empty: all)
    designs : indices of [[design]] entries flown together (empty: all controllers)
    scheduled : fly the gain schedule over the grid when every point was designed
    start_vt_fps : start speed of a transition flight [ft/s] (0: no transition flight)
    start_alt_ft : start altitude of the transition flight [ft]
    gust_vt_fps : speed the transition flight's Dryden filter is evaluated at [ft/s] (0: the
        start condition)
    gust_alt_ft : altitude the Dryden filter is evaluated at, with gust_vt_fps > 0 [ft]
    jsbsim_node_trims : JSBSim's schedule stations about its start trim or its own node trims
    autopilot : the outer loops of a transition flight
    limits : the limits monitored along a transition flight
    command : the commands, in file order
    """

    enabled: bool
    models: tuple[ModelName, ...]
    duration_s: float
    controller_rate_hz: float
    gust: GustLevel
    gust_sigma_fps: float
    gust_scale_ft: float
    seeds: tuple[int, ...]
    sensor_noise: bool
    monte_carlo_runs: int
    log: LogLevel
    monte_carlo_log: LogLevel
    points: tuple[int, ...]
    designs: tuple[int, ...]
    scheduled: bool
    start_vt_fps: float
    start_alt_ft: float
    gust_vt_fps: float
    gust_alt_ft: float
    jsbsim_node_trims: NodeTrims
    autopilot: AutopilotConfig
    limits: LimitsConfig
    command: tuple[CommandConfig, ...]

    @property
    def transition(self) -> bool:
        """A transition flight across the envelope is asked (``start_vt_fps`` > 0)."""
        return self.start_vt_fps > 0.0


@dataclass(frozen=True)
class OutputConfig:
    """``[output]``.

    Attributes
    ----------
    log_dir : where logs and the report go
    geodetic_origin : [lat deg, lon deg, alt m] of north = east = 0 (empty: none)
    plots : write figures
    report : report format in the run folder
    """

    log_dir: str
    geodetic_origin: tuple[float, ...]
    plots: bool
    report: ReportKind
