"""Allowed values and limits of scenario keys: the ``Literal`` types of the typed configuration
(``flightval.scenario.config``) whose arguments are the schema's ``choices``, and the
simulation memory limits.
"""

from __future__ import annotations

from typing import Literal, get_args

from flightval.models import MODEL_BACKENDS

#: A model backend (``flightval.models.MODEL_BACKENDS``).
ModelName = Literal["casadi", "jsbsim"]
#: Dryden turbulence intensity level (MIL-F-8785C).
GustLevel = Literal["none", "light", "moderate", "severe"]
#: Requirement groups ``requirements.fail_on`` may name (docs/requirements.md).
RequirementGroup = Literal[
    "bounds",
    "model_form",
    "margins",
    "disk_margins",
    "fq_level",
    "flying_qualities",
    "command_response",
    "gust_response",
    "schedule",
    "transition",
    "monte_carlo",
]
#: Output whose gust error the attenuation bound limits (``bounds.gust_output``).
GustOutput = Literal["q", "alpha", "theta", "nz", "beta", "phi", "p", "r"]
#: Which disk margin is judged (``requirements.disk_margin_judged``).
DiskMarginJudged = Literal["loop_independent", "full_complex"]
#: MIL-F-8785C flight-phase category (``requirements.flight_phase``).
FlightPhase = Literal["A", "B", "C"]
#: How a non-square plant's schedule cells are decided (``schedule.nonsquare_rule``).
NonsquareRule = Literal["exact", "additive"]
#: Command shape (``simulation.command[].kind``).
CommandKind = Literal["step", "doublet", "ramp", "bank_to_bank", "transition", "none"]
#: Controller reference a command drives (``simulation.command[].channel``): the designs'
#: references, and those of the outer loops (``simulation.autopilot``): 'vt' [ft/s], 'alt'
#: [ft], 'gamma' [rad].
CommandChannel = Literal["q", "phi", "beta", "nz", "alpha", "vt", "alt", "gamma"]
#: JSBSim's schedule stations in a transition flight (``simulation.jsbsim_node_trims``).
NodeTrims = Literal["start", "own"]
#: Report format (``output.report``).
ReportKind = Literal["html", "markdown", "none"]
#: Distribution of a parameter dispersion (``uncertainty.parameter[].distribution``).
Distribution = Literal["uniform", "gaussian"]
#: A model parameter a scenario may disperse (``uncertainty.parameter[].name``): the names of
#: ``flightval.models.parameters.PARAMETER_NAMES``, in that order (checked by the tests).
ParameterName = Literal[
    "cx_static",
    "cy_static",
    "cz_static",
    "cl_static",
    "cm_static",
    "cn_static",
    "damping_pitch",
    "damping_roll",
    "damping_yaw",
    "elevator_effectiveness",
    "aileron_effectiveness",
    "rudder_effectiveness",
    "thrust",
    "mass",
    "jxx",
    "jyy",
    "jzz",
    "jxz",
    "xcg_shift",
    "actuator_bandwidth",
    "actuator_delay_s",
    "sensor_bias",
    "sensor_noise",
]
#: What a run writes to its MCAP log (``simulation.log``, ``simulation.monte_carlo_log``):
#: 'full' every sample of every topic; 'summary' the metadata, events, verdicts and a decimated
#: state record (``flightval.flightlog.write_run_log(mode="summary")``); 'none' no log file.
LogLevel = Literal["full", "summary", "none"]
#: Search of the worst-case table (``worst_case.optimizer``).
WorstCaseOptimizer = Literal["differential_evolution", "random"]
#: Shape of the discrete 1-cosine gust (``worst_case.discrete_gust_shape``,
#: ``flightval.turbulence.discrete``).
DiscreteGustShapeName = Literal["mil_8785c", "pulse"]

#: Peak memory of one closed-loop run per controller sample [bytes], roughly: the run's
#: ``SimResult`` arrays (``flightval.simulate.result``: t, 13 states, 4 outputs, 4 commands,
#: 3 surfaces, 6 gust components, controller states, measurements and their noise,
#: references and gains, about 48 float64 columns = 0.4 kB) held while its MCAP log is written
#: and, before the metrics were computed from the run in memory, read back (about 5.5 kB more;
#: tracemalloc of pitch_rate_cas and lateral_ltr runs at 1 kHz; kept as the margin).
SIM_BYTES_PER_SAMPLE = 6000
#: A run whose estimate (duration_s x controller_rate_hz x SIM_BYTES_PER_SAMPLE) is above this
#: is refused before any work starts [bytes].
SIM_MEMORY_LIMIT_BYTES = 4 * 1024**3
#: Model backends the scenario may name (the order of ``MODEL_BACKENDS``; ``ModelName`` holds
#: the same names).
MODELS: tuple[str, ...] = tuple(MODEL_BACKENDS)
#: Requirement groups ``requirements.fail_on`` may name (docs/requirements.md).
REQUIREMENT_GROUPS: tuple[str, ...] = get_args(RequirementGroup)
