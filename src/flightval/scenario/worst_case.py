"""The ``[worst_case]`` table: schema (``WORST_CASE``) and typed section (``WorstCaseConfig``).

The worst-case search (``flightval worst-case``, ``flightval.worstcase``, docs/worst_case.md)
reads this table. Every searched dimension is a ``[lo, hi]`` pair: ``lo == hi`` fixes it (not
searched), an empty list takes the default named in its doc.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import get_args

from flightval.scenario.choices import DiscreteGustShapeName, GustLevel, WorstCaseOptimizer
from flightval.scenario.spec import Key, Table

__all__ = ["WORST_CASE", "WorstCaseConfig"]


def _range_problem(values: list) -> str | None:
    """A ``[lo, hi]`` pair (or empty) with finite lo <= hi."""
    if not values:
        return None
    if len(values) != 2:
        return f"{values!r} is not a pair [lo, hi] (or [] for the default)"
    lo, hi = values
    if not (math.isfinite(lo) and math.isfinite(hi)) or lo > hi:
        return f"{values!r}: needs lo <= hi ([x, x] fixes the value)"
    return None


def _pair(doc: str, default: list, *, kind: str = "list[float]", **limits) -> Key:
    return Key(kind, default=default, check=_range_problem, doc=doc, **limits)


#: ``[worst_case]``.
WORST_CASE = Table(
    {
        "optimizer": Key(
            "str",
            default="differential_evolution",
            choices=get_args(WorstCaseOptimizer),
            doc="search: scipy differential evolution (seeded), or random: the uniform "
            "samples alone",
        ),
        "seed": Key("int", default=0, min=0, doc="seed of the search and of the Monte Carlo"),
        "maxiter": Key(
            "int", default=8, min=1, max=1000, doc="differential-evolution generations [-]"
        ),
        "popsize": Key(
            "int",
            default=4,
            min=2,
            max=100,
            doc="population per searched dimension (population = popsize x dimensions) [-]",
        ),
        "tol": Key(
            "float",
            default=0.0,
            min=0.0,
            doc="differential-evolution relative convergence tolerance (0: run every "
            "generation) [-]",
        ),
        "monte_carlo": Key(
            "bool",
            default=True,
            doc="also run as many uniform samples of the same box and report their worst",
        ),
        "duration_s": Key(
            "float",
            default=0.0,
            min=0.0,
            max=600.0,
            doc="simulated time per case [s] (0: simulation.duration_s)",
        ),
        "designs": Key(
            "list[int]",
            default=[],
            min=0,
            unique=True,
            doc="indices of [[design]] entries flown together (empty: simulation.designs)",
        ),
        "scheduled": Key(
            "bool",
            default=True,
            doc="fly the gain schedule over the envelope grid (else the nearest point's design)",
        ),
        "vt_fps": _pair("true airspeed [lo, hi] [ft/s] (empty: the envelope's range)", []),
        "alt_ft": _pair("altitude [lo, hi] [ft] (empty: the envelope's range)", []),
        "xcg": _pair(
            "c.g. [lo, hi] [fraction cbar], trimmed there and flown with the nominal "
            "controllers (empty: aircraft.xcg)",
            [],
            min=0.0,
            max=1.0,
        ),
        "dryden": Key(
            "str",
            default="moderate",
            choices=get_args(GustLevel),
            doc="Dryden level of the random gust (none: no random gust)",
        ),
        "gust_sigma_scale": _pair(
            "multiplier of the Dryden intensities [lo, hi] [-]", [1.0, 1.0], min=0.0, max=10.0
        ),
        "gust_seed": _pair(
            "seed of the Dryden record [lo, hi] (integers) [-]", [0, 999], kind="list[int]", min=0
        ),
        "discrete_gust_fps": _pair(
            "1-cosine gust amplitude v_m [lo, hi] [ft/s] ([0, 0]: none)",
            [0.0, 0.0],
            min=0.0,
            max=200.0,
        ),
        "discrete_gust_length_ft": _pair(
            "1-cosine gust length d_m [lo, hi] [ft]", [100.0, 1750.0], min=1.0, max=1.0e5
        ),
        "discrete_gust_onset_s": _pair(
            "time the aircraft enters the 1-cosine gust [lo, hi] [s]", [1.0, 5.0], min=0.0
        ),
        "discrete_gust_direction_deg": _pair(
            "1-cosine gust direction in the body y-z plane [lo, hi] [deg] (0 vertical "
            "down, 90 lateral)",
            [0.0, 0.0],
            min=-360.0,
            max=360.0,
        ),
        "discrete_gust_shape": Key(
            "str",
            default="pulse",
            choices=get_args(DiscreteGustShapeName),
            doc="mil_8785c: rise over d_m then held; pulse: rise and fall back over 2 d_m",
        ),
        "command_scale": _pair(
            "multiplier of each [[simulation.command]] amplitude [lo, hi] [-]",
            [1.0, 1.0],
            min=-10.0,
            max=10.0,
        ),
        "command_start_s": _pair(
            "start time of each [[simulation.command]] [lo, hi] [s] (empty: its own start_s)",
            [],
            min=0.0,
        ),
        "tracking_rms_fraction": Key(
            "float",
            default=1.0,
            positive=True,
            max=10.0,
            doc="RMS of reference - response allowed per commanded channel, fraction of its "
            "commanded change [-] (gusts included)",
        ),
        "stability_margins": Key(
            "bool",
            default=True,
            doc="judge the disk margin of the perturbed plant (requirements.disk_margin_alpha) "
            "when xcg or model parameters are searched",
        ),
        "jsbsim_check": Key(
            "bool", default=False, doc="also fly the worst case found on JSBSim (logged)"
        ),
    }
)


@dataclass(frozen=True)
class WorstCaseConfig:
    """``[worst_case]``: the worst-case search (``flightval.worstcase``).

    Attributes
    ----------
    optimizer : 'differential_evolution' or 'random'
    seed : seed of the search and of the Monte Carlo
    maxiter : differential-evolution generations [-]
    popsize : population per searched dimension [-]
    tol : relative convergence tolerance (0: every generation) [-]
    monte_carlo : also run as many uniform samples and report their worst
    duration_s : simulated time per case [s] (0: simulation.duration_s)
    designs : indices of [[design]] entries flown together (empty: simulation.designs)
    scheduled : fly the gain schedule over the envelope grid
    vt_fps, alt_ft, xcg : flight-condition box [ft/s], [ft], [fraction cbar] (empty: default)
    dryden : Dryden level of the random gust
    gust_sigma_scale : Dryden intensity multiplier [lo, hi] [-]
    gust_seed : Dryden record seed [lo, hi] [-]
    discrete_gust_fps, discrete_gust_length_ft, discrete_gust_onset_s,
    discrete_gust_direction_deg : 1-cosine gust box [ft/s], [ft], [s], [deg]
    discrete_gust_shape : 'mil_8785c' or 'pulse'
    command_scale : command amplitude multiplier [lo, hi] [-]
    command_start_s : command start [lo, hi] [s] (empty: each command's own)
    tracking_rms_fraction : allowed RMS tracking error, fraction of the commanded change [-]
    stability_margins : judge the disk margin of the perturbed plant
    jsbsim_check : also fly the worst case on JSBSim
    """

    optimizer: WorstCaseOptimizer
    seed: int
    maxiter: int
    popsize: int
    tol: float
    monte_carlo: bool
    duration_s: float
    designs: tuple[int, ...]
    scheduled: bool
    vt_fps: tuple[float, ...]
    alt_ft: tuple[float, ...]
    xcg: tuple[float, ...]
    dryden: GustLevel
    gust_sigma_scale: tuple[float, ...]
    gust_seed: tuple[int, ...]
    discrete_gust_fps: tuple[float, ...]
    discrete_gust_length_ft: tuple[float, ...]
    discrete_gust_onset_s: tuple[float, ...]
    discrete_gust_direction_deg: tuple[float, ...]
    discrete_gust_shape: DiscreteGustShapeName
    command_scale: tuple[float, ...]
    command_start_s: tuple[float, ...]
    tracking_rms_fraction: float
    stability_margins: bool
    jsbsim_check: bool
