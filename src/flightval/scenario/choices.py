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

#: Peak memory of one closed-loop run per controller sample [bytes], roughly: the run's
#: ``SimResult`` arrays (``flightval.simulate.result``: t, 13 states, 4 outputs, 4 commands,
#: 3 surfaces, 6 gust components, controller states, measurements and their noise,
#: references and gains, about 48 float64 columns = 0.4 kB) held while its MCAP log is written
#: and read back for the metrics (about 5.5 kB more; tracemalloc of pitch_rate_cas and
#: lateral_ltr runs at 1 kHz).
SIM_BYTES_PER_SAMPLE = 6000
#: A run whose estimate (duration_s x controller_rate_hz x SIM_BYTES_PER_SAMPLE) is above this
#: is refused before any work starts [bytes].
SIM_MEMORY_LIMIT_BYTES = 4 * 1024**3
#: Model backends the scenario may name (the order of ``MODEL_BACKENDS``; ``ModelName`` holds
#: the same names).
MODELS: tuple[str, ...] = tuple(MODEL_BACKENDS)
#: Requirement groups ``requirements.fail_on`` may name (docs/requirements.md).
REQUIREMENT_GROUPS: tuple[str, ...] = get_args(RequirementGroup)
