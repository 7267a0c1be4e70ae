"""The ``[simulation]`` and ``[output]`` tables of the scenario schema (what is flown, what is
written); the other tables are in ``flightval.scenario.schema``."""

from __future__ import annotations

from typing import get_args

from flightval.scenario.choices import (
    MODELS,
    SIM_BYTES_PER_SAMPLE,
    SIM_MEMORY_LIMIT_BYTES,
    CommandChannel,
    CommandKind,
    GustLevel,
    LogLevel,
    NodeTrims,
    ReportKind,
)
from flightval.scenario.spec import Key, Table


def _origin_problem(values: list) -> str | None:
    if not values:
        return None
    if len(values) != 3 or not -90 <= values[0] <= 90 or not -180 <= values[1] <= 180:
        return f"{values!r} is not [lat deg (-90..90), lon deg (-180..180), alt m]"
    return None


#: ``[simulation]`` with its array of tables ``[[simulation.command]]``.
SIMULATION = Table(
    {
        "enabled": Key("bool", default=True, doc="run nonlinear simulations"),
        "models": Key(
            "list[str]",
            default=["casadi"],
            choices=MODELS,
            unique=True,
            doc="models flown (at least one when enabled)",
        ),
        "duration_s": Key(
            "float",
            default=10.0,
            positive=True,
            max=3600.0,
            doc="simulated time per run [s]; duration_s x controller_rate_hz samples x "
            f"~{SIM_BYTES_PER_SAMPLE / 1000:g} kB must stay within "
            f"{SIM_MEMORY_LIMIT_BYTES / 1024**3:g} GiB per run",
        ),
        "controller_rate_hz": Key(
            "float",
            default=100.0,
            positive=True,
            max=2000.0,
            doc="sample rate of the controller software [Hz] (sampled and held; the "
            "plant is integrated at 0.01 s or finer whatever this rate)",
        ),
        "gust": Key(
            "str", default="none", choices=get_args(GustLevel), doc="Dryden intensity level"
        ),
        "gust_sigma_fps": Key(
            "float",
            default=0.0,
            min=0.0,
            max=100.0,
            doc="overrides the level's vertical intensity when > 0",
        ),
        "gust_scale_ft": Key(
            "float",
            default=0.0,
            min=0.0,
            doc="overrides the standard's scale lengths when > 0 [ft]",
        ),
        "seeds": Key(
            "list[int]",
            default=[0],
            min=0,
            unique=True,
            doc="one run per seed and point (at least one when enabled)",
        ),
        "sensor_noise": Key("bool", default=False, doc="add sensor noise"),
        "monte_carlo_runs": Key(
            "int", default=0, min=0, max=100000, doc="extra seeded runs per point (0: none)"
        ),
        "log": Key(
            "str",
            default="full",
            choices=get_args(LogLevel),
            doc="MCAP log of each deterministic and transition run: full (every sample), "
            "summary (metadata, events, verdicts, decimated states) or none (no file); the "
            "run's metrics do not depend on it",
        ),
        "monte_carlo_log": Key(
            "str",
            default="summary",
            choices=get_args(LogLevel),
            doc="MCAP log of each Monte Carlo run: full, summary or none (the records and "
            "statistics do not depend on it)",
        ),
        "points": Key(
            "list[int]",
            default=[],
            min=0,
            unique=True,
            doc="indices of envelope points to simulate (empty: all)",
        ),
        "designs": Key(
            "list[int]",
            default=[],
            min=0,
            unique=True,
            doc="indices of [[design]] entries flown together (empty: all controllers)",
        ),
        "scheduled": Key(
            "bool",
            default=True,
            doc="fly the gain schedule over the grid when every point was designed",
        ),
        "start_vt_fps": Key(
            "float",
            default=0.0,
            min=0.0,
            doc="start (trim) speed of a transition flight across the envelope [ft/s], inside "
            "the grid's VT range (0: no transition flight, each point flown from its own trim)",
        ),
        "start_alt_ft": Key(
            "float",
            default=0.0,
            doc="start (trim) altitude of the transition flight [ft], inside the grid's "
            "altitude range",
        ),
        "gust_vt_fps": Key(
            "float",
            default=0.0,
            min=0.0,
            doc="transition flight: speed the Dryden filter is evaluated at [ft/s] (0: the "
            "start condition's, with its altitude)",
        ),
        "gust_alt_ft": Key(
            "float",
            default=0.0,
            doc="transition flight: altitude the Dryden filter is evaluated at, with "
            "gust_vt_fps > 0 [ft]",
        ),
        "jsbsim_node_trims": Key(
            "str",
            default="start",
            choices=get_args(NodeTrims),
            doc="transition flight: JSBSim's schedule stations about its start trim, or its own "
            "trims at the nodes (blended on the current VT and altitude)",
        ),
        "autopilot": Table(
            {
                "enabled": Key(
                    "bool",
                    default=False,
                    doc="transition flight: compose the outer loops with the design that has a "
                    "'q' reference (flightval.design.autopilot; gamma loop always)",
                ),
                "altitude_hold": Key(
                    "bool",
                    default=True,
                    doc="PI altitude hold around the gamma loop (commands on 'alt'; without it "
                    "commands on 'gamma')",
                ),
                "autothrottle": Key(
                    "bool", default=True, doc="PI speed hold on the throttle (commands on 'vt')"
                ),
                "gamma_bandwidth": Key(
                    "float",
                    default=0.5,
                    positive=True,
                    max=2.0,
                    doc="gamma-loop crossover as a fraction of the path lag L_alpha [-]",
                ),
                "altitude_separation": Key(
                    "float",
                    default=5.0,
                    min=1.0,
                    max=100.0,
                    doc="gamma-loop / altitude-loop crossover ratio [-]",
                ),
                "speed_bandwidth_rps": Key(
                    "float",
                    default=0.3,
                    positive=True,
                    max=5.0,
                    doc="autothrottle crossover [rad/s]",
                ),
            }
        ),
        "limits": Table(
            {
                "alpha_min_deg": Key(
                    "float",
                    default=-5.0,
                    min=-90.0,
                    max=90.0,
                    doc="transition flight: lowest angle of attack allowed [deg]",
                ),
                "alpha_max_deg": Key(
                    "float",
                    default=25.0,
                    min=-90.0,
                    max=90.0,
                    doc="highest angle of attack allowed [deg] (F-16 limiter)",
                ),
                "nz_min_g": Key(
                    "float", default=-3.0, min=-20.0, max=20.0, doc="lowest load factor [g]"
                ),
                "nz_max_g": Key(
                    "float",
                    default=9.0,
                    min=-20.0,
                    max=20.0,
                    doc="highest load factor [g] (F-16 symmetric limit)",
                ),
                "saturation_max_s": Key(
                    "float",
                    default=0.0,
                    min=0.0,
                    doc="time allowed at a surface position or rate limit, per surface, and "
                    "of the throttle at 0 or 1 [s]",
                ),
                "tracking_max_fraction": Key(
                    "float",
                    default=0.10,
                    positive=True,
                    max=10.0,
                    doc="max |reference - response| allowed per commanded channel, fraction of "
                    "the channel's commanded change [-]",
                ),
                "tracking_rms_fraction": Key(
                    "float",
                    default=0.05,
                    positive=True,
                    max=10.0,
                    doc="RMS of reference - response allowed, fraction of the commanded change [-]",
                ),
            }
        ),
        "command": Table(
            {
                "kind": Key(
                    "str",
                    default="step",
                    choices=get_args(CommandKind),
                    doc="command shape",
                ),
                "channel": Key(
                    "str",
                    default="q",
                    choices=get_args(CommandChannel),
                    doc="controller reference it drives",
                ),
                "amplitude": Key(
                    "float",
                    default=0.0,
                    doc="[rad] or [rad/s] or [g] per channel; vt [ft/s], alt [ft]",
                ),
                "start_s": Key("float", default=1.0, min=0.0, doc="command start [s]"),
                "width_s": Key(
                    "float",
                    default=2.0,
                    positive=True,
                    doc="doublet half-width, ramp or transition duration, bank hold time [s]",
                ),
                "blend_s": Key(
                    "float",
                    default=0.0,
                    min=0.0,
                    doc="transition: rounded corners of the rate profile, at most width_s / 2 "
                    "[s] (0: width_s / 6)",
                ),
            },
            many=True,
        ),
    }
)

#: ``[output]``.
OUTPUT = Table(
    {
        "log_dir": Key("str", default="logs", doc="where logs and the report go"),
        "geodetic_origin": Key(
            "list[float]",
            default=[],
            check=_origin_problem,
            doc="[lat deg, lon deg, alt m] of north = east = 0: logs get a LocationFix",
        ),
        "plots": Key("bool", default=True, doc="write figures (σ-plots, time histories)"),
        "report": Key(
            "str",
            default="html",
            choices=get_args(ReportKind),
            doc="report format in the run folder",
        ),
    }
)
