"""The scenario key schema ``SCHEMA``: every table and key, its type, unit, default and range.

Validation (``flightval.scenario.validate``), the README's key table
(``flightval.scenario.markdown``) and the typed configuration (``flightval.scenario.config``)
all come from this one schema. ``[simulation]`` and ``[output]`` are in
``flightval.scenario.schema_sim``, ``[uncertainty]`` in ``flightval.scenario.schema_uncertainty``.
"""

from __future__ import annotations

from typing import get_args

from flightval.errors import InputError
from flightval.scenario.choices import (
    MODELS,
    REQUIREMENT_GROUPS,
    DiskMarginJudged,
    FlightPhase,
    GustOutput,
    NonsquareRule,
)
from flightval.scenario.schema_sim import OUTPUT, SIMULATION
from flightval.scenario.schema_uncertainty import UNCERTAINTY
from flightval.scenario.spec import Key, Table
from flightval.scenario.worst_case import WORST_CASE


def _scenario_name_problem(name: str) -> str | None:
    from flightval.paths import ALLOWED_NAME, name_problem

    problem = name_problem(name)
    return f"{problem}; a scenario name is {ALLOWED_NAME}" if problem else None


def _aircraft_problem(name: str) -> str | None:
    from flightval.aircraft import bundled_aircraft, resolve_aircraft_dir

    try:
        resolve_aircraft_dir(name)
    except InputError:
        return (
            f"{name!r} is not a folder and not a bundled aircraft (bundled: "
            f"{', '.join(bundled_aircraft()) or 'none found'}; or a path to a folder of the "
            "same format, relative to the working directory)"
        )
    return None


SCHEMA = Table(
    {
        "scenario": Table(
            {
                "name": Key(
                    "str",
                    doc="scenario name (used in log and report names)",
                    check=_scenario_name_problem,
                ),
                "description": Key("str", default="", doc="one line shown in the report"),
            },
            required=True,
        ),
        "aircraft": Table(
            {
                "name": Key(
                    "str",
                    default="f16",
                    doc="bundled aircraft or a data folder",
                    check=_aircraft_problem,
                ),
                "xcg": Key("float", default=0.35, min=0.0, max=1.0, doc="c.g. [fraction cbar]"),
            }
        ),
        "envelope": Table(
            {
                "vt_fps": Key(
                    "list[float]",
                    min=100.0,
                    max=1500.0,
                    nonempty=True,
                    unique=True,
                    doc="true airspeeds [ft/s]",
                ),
                "alt_ft": Key(
                    "list[float]",
                    default=[0.0],
                    min=-1000.0,
                    max=60000.0,
                    nonempty=True,
                    unique=True,
                    doc="altitudes [ft]",
                ),
                "gamma_deg": Key(
                    "float", default=0.0, min=-30.0, max=30.0, doc="flight-path angle [deg]"
                ),
                "models": Key(
                    "list[str]",
                    default=["casadi"],
                    choices=MODELS,
                    nonempty=True,
                    unique=True,
                    doc="models trimmed and linearised at each point",
                ),
            },
            required=True,
        ),
        "design": Table(
            {
                "recipe": Key("str", doc="design recipe (see flightval.design.recipes)"),
                "scheduled": Key(
                    "bool",
                    default=True,
                    doc="gain-schedule this design over the grid (schedule check, simulation)",
                ),
                "params": Table(free=True, doc="keyword parameters of the recipe"),
            },
            many=True,
        ),
        "bounds": Table(
            {
                "gust_sigma_fps": Key(
                    "float",
                    default=0.0,
                    min=0.0,
                    max=100.0,
                    doc="gust intensity for the attenuation bound [ft/s] (0: no bound)",
                ),
                "gust_scale_ft": Key(
                    "float", default=1750.0, positive=True, doc="gust scale length [ft]"
                ),
                "flex_wn_rps": Key(
                    "float",
                    default=0.0,
                    min=0.0,
                    doc="neglected flexible mode frequency [rad/s] (0: none)",
                ),
                "flex_zeta": Key(
                    "float",
                    default=0.3,
                    min=0.0,
                    max=2.0,
                    doc="neglected flexible mode damping [-]",
                ),
                "multiplicative_num": Key(
                    "list[float]", default=[], doc="m(s) numerator coefficients, e.g. [1, 2]"
                ),
                "multiplicative_den": Key(
                    "list[float]", default=[], doc="m(s) denominator coefficients, e.g. [20]"
                ),
                "model_form": Key(
                    "bool", default=False, doc="also check the CasADi-vs-JSBSim m(w)"
                ),
                "model_form_required": Key(
                    "bool", default=False, doc="a failed model-form check fails the run"
                ),
                "gust_output": Key(
                    "str",
                    default="q",
                    choices=get_args(GustOutput),
                    doc="output whose gust error the attenuation bound limits",
                ),
                "gust_allowed_error": Key(
                    "float",
                    default=0.05,
                    positive=True,
                    doc="allowed gust error of that output [its convention unit]",
                ),
                "gust_band_rps": Key(
                    "float", default=1.0, positive=True, doc="gust band upper end [rad/s]"
                ),
                "reduced_model_keep_below_rps": Key(
                    "float",
                    default=0.0,
                    min=0.0,
                    doc="reduced-order model keeps modes slower than this [rad/s] (0: off)",
                ),
            }
        ),
        "requirements": Table(
            {
                "gain_margin_db": Key(
                    "float",
                    default=6.0,
                    positive=True,
                    max=40.0,
                    doc="loop-at-a-time gain margin, up and down, each actuator and sensor "
                    "loop [dB] (MIL-F-9490D)",
                ),
                "phase_margin_deg": Key(
                    "float",
                    default=45.0,
                    positive=True,
                    max=90.0,
                    doc="loop-at-a-time phase margin [deg] (MIL-F-9490D)",
                ),
                "margin_bands": Key(
                    "bool",
                    default=False,
                    doc="MIL-F-9490D frequency bands: 4.5 dB / 30 deg below 0.06 Hz, "
                    "8 dB / 60 deg above the first structural mode",
                ),
                "structural_mode_hz": Key(
                    "float",
                    default=0.0,
                    min=0.0,
                    doc="first structural mode for margin_bands [Hz] (0: none)",
                ),
                "disk_margin_alpha": Key(
                    "float",
                    default=0.667,
                    min=0.0,
                    max=2.0,
                    doc="multiloop disk margin at plant input and output [-] "
                    "(0.667 = +-6 dB, +-36.9 deg)",
                ),
                "disk_margin_judged": Key(
                    "str",
                    default="loop_independent",
                    choices=get_args(DiskMarginJudged),
                    doc="disk margin judged (the other is shown beside it)",
                ),
                "flight_phase": Key(
                    "str",
                    default="A",
                    choices=get_args(FlightPhase),
                    doc="MIL-F-8785C flight-phase category (class IV)",
                ),
                "combat": Key(
                    "bool",
                    default=False,
                    doc="Category A combat / ground attack (Dutch roll zeta >= 0.4)",
                ),
                "level": Key(
                    "int",
                    default=1,
                    min=1,
                    max=3,
                    doc="required flying-qualities Level (MIL-F-8785C)",
                ),
                "rise_time_max_s": Key(
                    "float",
                    default=1.5,
                    positive=True,
                    doc="calm-air step response: 10-90 % rise time at most [s]",
                ),
                "overshoot_max_pct": Key(
                    "float",
                    default=30.0,
                    min=0.0,
                    doc="calm-air step response: overshoot at most [%]",
                ),
                "settling_time_max_s": Key(
                    "float",
                    default=5.0,
                    positive=True,
                    doc="calm-air step response: 2 % settling time at most [s]",
                ),
                "steady_state_error_max": Key(
                    "float",
                    default=0.05,
                    min=0.0,
                    doc="calm-air step response: final error at most [fraction of the step]",
                ),
                "gust_rms_alpha_max_rad": Key(
                    "float",
                    default=0.0,
                    min=0.0,
                    doc="gust-only run: RMS alpha deviation at most [rad] (0: not judged)",
                ),
                "gust_rms_q_max_rps": Key(
                    "float",
                    default=0.0,
                    min=0.0,
                    doc="gust-only run: RMS q deviation at most [rad/s] (0: not judged)",
                ),
                "gust_rms_nz_max_g": Key(
                    "float",
                    default=0.0,
                    min=0.0,
                    doc="gust-only run: RMS nz deviation at most [g] (0: not judged)",
                ),
                "surface_position_max_frac": Key(
                    "float",
                    default=1.0,
                    positive=True,
                    max=1.0,
                    doc="gust-only run: peak surface deflection at most [fraction of travel]",
                ),
                "surface_rate_max_frac": Key(
                    "float",
                    default=1.0,
                    positive=True,
                    max=1.0,
                    doc="gust-only run: peak surface rate at most [fraction of the rate limit]",
                ),
                "monte_carlo_p_exceed_max": Key(
                    "float",
                    default=0.0,
                    min=0.0,
                    max=1.0,
                    doc="Monte Carlo, per point and model: the upper end of the exact 95 % "
                    "interval of P(departure) and of P(beyond each limit) at most [-] "
                    "(0: reported, not judged)",
                ),
                "fail_on": Key(
                    "list[str]",
                    default=["bounds", "margins", "disk_margins", "fq_level", "schedule"],
                    choices=REQUIREMENT_GROUPS,
                    doc="requirement groups whose failure fails the run (the rest warn)",
                ),
                "judged_models": Key(
                    "list[str]",
                    default=["casadi"],
                    choices=MODELS,
                    doc="models whose linear-plant verdicts may fail the run (others warn)",
                ),
            }
        ),
        "schedule": Table(
            {
                "enabled": Key("bool", default=False, doc="run the gain-schedule check"),
                "refine": Key("bool", default=True, doc="add midpoints where a cell fails"),
                "min_spacing_vt_fps": Key(
                    "float",
                    default=25.0,
                    positive=True,
                    doc="refinement stops at this VT spacing [ft/s]",
                ),
                "min_spacing_alt_ft": Key(
                    "float",
                    default=2500.0,
                    positive=True,
                    doc="refinement stops at this altitude spacing [ft]",
                ),
                "xcg": Key(
                    "list[float]",
                    default=[],
                    min=0.0,
                    max=1.0,
                    unique=True,
                    doc="c.g. values, one schedule each [fraction cbar] (empty: aircraft.xcg)",
                ),
                "nonsquare_rule": Key(
                    "str",
                    default="exact",
                    choices=get_args(NonsquareRule),
                    doc="non-square plant: exact closed loops decide, or the additive bound too",
                ),
            }
        ),
        "simulation": SIMULATION,
        "output": OUTPUT,
        "worst_case": WORST_CASE,
        "uncertainty": UNCERTAINTY,
    }
)
