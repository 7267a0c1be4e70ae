"""Dryden intensities and scale lengths: MIL-F-8785C laws and the MIL-HDBK-1797 intensity charts.

Part of :mod:`flightval.turbulence` (which re-exports every name; its docstring gives the length
and spectrum conventions).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from flightval.errors import InputError

KT_TO_FPS: float = 1852.0 / 0.3048 / 3600.0

#: Low-altitude wind speed at 20 ft, MIL-F-8785C 3.7.3 (light, moderate, severe) [kt].
W20_KT: dict[str, float] = {"light": 15.0, "moderate": 30.0, "severe": 45.0}
#: Probability of exceedance for the medium/high-altitude levels (MIL-F-8785C 3.7.2.1).
LEVEL_PROBABILITY: dict[str, float] = {"light": 1e-2, "moderate": 1e-3, "severe": 1e-5}

#: MIL-F-8785C Figure 7 (= MIL-HDBK-1797 Figure 264): turbulence intensity sigma [ft/s]
#: against altitude [ft], one row per probability of exceedance.
POE_ALT_FT = np.array(
    [500.0, 1750.0, 3750.0, 7500.0, 15000.0, 25000.0, 35000.0, 45000.0, 55000.0, 65000.0,
     75000.0, 80000.0]
)  # fmt: skip
POE_PROBABILITIES = np.array([2e-1, 1e-1, 1e-2, 1e-3, 1e-4, 1e-5, 1e-6])
POE_SIGMA_FPS = np.array(
    [
        [3.2, 2.2, 1.5, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0],
        [4.2, 3.6, 3.3, 1.6, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0],
        [6.6, 6.9, 7.4, 6.7, 4.6, 2.7, 0.4, 0.0, 0.0, 0.0, 0.0, 0.0],
        [8.6, 9.6, 10.6, 10.1, 8.0, 6.6, 5.0, 4.2, 2.7, 0.0, 0.0, 0.0],
        [11.8, 13.0, 16.0, 15.1, 11.6, 9.7, 8.1, 8.2, 7.9, 4.9, 3.2, 2.1],
        [15.6, 17.6, 23.0, 23.6, 22.1, 20.0, 16.0, 15.1, 12.1, 7.9, 6.2, 5.1],
        [18.7, 21.5, 28.4, 30.2, 30.7, 31.0, 25.2, 23.1, 17.5, 10.7, 8.4, 7.2],
    ]
)
HIGH_ALT_SCALE_FT: float = 1750.0
LOW_ALT_LIMIT_FT: float = 1000.0
HIGH_ALT_LIMIT_FT: float = 2000.0
MIN_ALT_FT: float = 10.0


def poe_sigma_fps(alt_ft: float, probability: float) -> float:
    """Medium/high-altitude turbulence intensity from the probability-of-exceedance chart.

    Linear in altitude, linear in log10(probability) between the chart's curves
    (MIL-F-8785C Figure 7).

    Parameters
    ----------
    alt_ft : altitude [ft] (clamped to the chart's 500..80 000 ft)
    probability : probability of exceedance [-], between 1e-6 and 0.2
    """
    p_lo, p_hi = POE_PROBABILITIES[-1], POE_PROBABILITIES[0]
    if not p_lo <= probability <= p_hi:
        raise InputError(f"probability of exceedance {probability!r}: allowed {p_lo:g} to {p_hi:g}")
    h = float(np.clip(alt_ft, POE_ALT_FT[0], POE_ALT_FT[-1]))
    per_curve = np.array([np.interp(h, POE_ALT_FT, row) for row in POE_SIGMA_FPS])
    logp = np.log10(POE_PROBABILITIES)[::-1]
    return float(np.interp(math.log10(probability), logp, per_curve[::-1]))


def low_altitude_laws(alt_ft: float, w20_fps: float) -> tuple[float, float, float, float]:
    """Low-altitude (h < 1000 ft) Dryden scale lengths and intensities, MIL-F-8785C 3.7.3.

    Returns
    -------
    (sigma_uv_fps, sigma_w_fps, L_uv_ft, L_w_ft) with
    L_w = h, L_u = L_v = h / (0.177 + 0.000823 h)^1.2, sigma_w = 0.1 W20,
    sigma_u = sigma_v = sigma_w / (0.177 + 0.000823 h)^0.4 (h clipped below at 10 ft).
    """
    h = max(float(alt_ft), MIN_ALT_FT)
    k = 0.177 + 0.000823 * h
    sigma_w = 0.1 * w20_fps
    return sigma_w / k**0.4, sigma_w, h / k**1.2, h


@dataclass(frozen=True)
class DrydenParameters:
    """Intensities and MIL-F-8785C scale lengths of one Dryden turbulence field.

    Attributes
    ----------
    sigma_u_fps, sigma_v_fps, sigma_w_fps : RMS gust velocities [ft/s]
    L_u_ft, L_v_ft, L_w_ft : scale lengths [ft] (MIL-F-8785C convention)
    wingspan_ft : span used by the gust-rate filters [ft]
    alt_ft : altitude they were computed for [ft] (nan when given by the user)
    source : how they were obtained (e.g. 'low altitude, moderate (W20 = 30 kt)')
    """

    sigma_u_fps: float
    sigma_v_fps: float
    sigma_w_fps: float
    L_u_ft: float
    L_v_ft: float
    L_w_ft: float
    wingspan_ft: float = 30.0
    alt_ft: float = float("nan")
    source: str = "user"

    __json_extra__ = ("convention",)

    @property
    def convention(self) -> str:
        """The scale-length convention of ``L_u_ft``, ``L_v_ft``, ``L_w_ft``."""
        return "MIL-F-8785C scale lengths"


def _triple(value, what: str) -> tuple[float, float, float]:
    arr = np.atleast_1d(np.asarray(value, dtype=float))
    if arr.shape == (1,):
        arr = np.repeat(arr, 3)
    if arr.shape != (3,) or not np.all(np.isfinite(arr)) or np.any(arr < 0):
        raise InputError(f"{what} {value!r}: allowed one non-negative number or three (u, v, w)")
    return float(arr[0]), float(arr[1]), float(arr[2])


def dryden_parameters(
    alt_ft: float,
    intensity: str | None = "moderate",
    *,
    probability: float | None = None,
    sigma_fps: float | tuple[float, float, float] | None = None,
    length_ft: float | tuple[float, float, float] | None = None,
    wingspan_ft: float = 30.0,
) -> DrydenParameters:
    """Dryden intensities and scale lengths at an altitude (MIL-F-8785C 3.7.2-3.7.3).

    Below 1000 ft the low-altitude laws (``low_altitude_laws``) with W20 = 15/30/45 kt; above
    2000 ft L = 1750 ft and sigma from the probability-of-exceedance chart (light 1e-2,
    moderate 1e-3, severe 1e-5, or ``probability``); between, both sigma and L are linear in
    altitude between their values at 1000 ft and 2000 ft.

    Parameters
    ----------
    alt_ft : altitude above ground [ft]
    intensity : 'light', 'moderate' or 'severe' (ignored when ``probability`` or ``sigma_fps``
        is given)
    probability : probability of exceedance [-] (medium/high-altitude chart; below 1000 ft only
        the three level probabilities are allowed, mapped to their W20)
    sigma_fps : user RMS [ft/s], one value or (u, v, w); overrides the standard's intensities
    length_ft : user scale length [ft], one value or (u, v, w); overrides the standard's lengths
    wingspan_ft : span for the gust-rate filters [ft]
    """
    h = float(alt_ft)
    if not math.isfinite(h) or h < 0:
        raise InputError(f"turbulence altitude {alt_ft!r}: allowed a finite value >= 0 ft")
    if probability is None and sigma_fps is None and intensity not in W20_KT:
        raise InputError(
            f"turbulence intensity {intensity!r}: allowed light, moderate, severe "
            "(or a probability of exceedance, or sigma_fps)"
        )
    level = intensity
    if probability is not None:
        by_p = {v: k for k, v in LEVEL_PROBABILITY.items()}
        level = by_p.get(probability)

    def low(hh: float) -> tuple[float, float, float, float]:
        if level not in W20_KT:
            raise InputError(
                f"turbulence probability {probability!r} below 2000 ft: allowed "
                f"{', '.join(f'{v:g}' for v in LEVEL_PROBABILITY.values())} (low-altitude levels)"
            )
        return low_altitude_laws(hh, W20_KT[level] * KT_TO_FPS)

    def high(hh: float) -> tuple[float, float, float, float]:
        if probability is not None:
            p = probability
        else:
            assert level is not None  # no probability: level is the checked intensity or "moderate"
            p = LEVEL_PROBABILITY[level]
        s = poe_sigma_fps(hh, p)
        return s, s, HIGH_ALT_SCALE_FT, HIGH_ALT_SCALE_FT

    if sigma_fps is not None and length_ft is not None:
        su, sv, sw = _triple(sigma_fps, "sigma_fps")
        lu, lv, lw = _triple(length_ft, "length_ft")
        return DrydenParameters(su, sv, sw, lu, lv, lw, wingspan_ft, h, "user sigma and L")
    if sigma_fps is not None and level not in W20_KT:
        level = "moderate"  # only its scale lengths are used
    if h < LOW_ALT_LIMIT_FT:
        s_uv, s_w, l_uv, l_w = low(h)
        where = "low altitude"
    elif h > HIGH_ALT_LIMIT_FT:
        s_uv, s_w, l_uv, l_w = high(h)
        where = "medium/high altitude"
    else:
        a = low(LOW_ALT_LIMIT_FT)
        b = high(HIGH_ALT_LIMIT_FT)
        f = (h - LOW_ALT_LIMIT_FT) / (HIGH_ALT_LIMIT_FT - LOW_ALT_LIMIT_FT)
        s_uv, s_w, l_uv, l_w = (ai + f * (bi - ai) for ai, bi in zip(a, b, strict=True))
        where = "transition 1000-2000 ft (linear)"
    su, sv, sw = s_uv, s_uv, s_w
    lu, lv, lw = l_uv, l_uv, l_w
    src = f"{where}, {level}" if probability is None else f"{where}, P = {probability:g}"
    if sigma_fps is not None:
        su, sv, sw = _triple(sigma_fps, "sigma_fps")
        src = f"{where}, user sigma"
    if length_ft is not None:
        lu, lv, lw = _triple(length_ft, "length_ft")
        src += ", user L"
    return DrydenParameters(su, sv, sw, lu, lv, lw, wingspan_ft, h, src)


__all__ = [
    "HIGH_ALT_LIMIT_FT",
    "HIGH_ALT_SCALE_FT",
    "KT_TO_FPS",
    "LEVEL_PROBABILITY",
    "LOW_ALT_LIMIT_FT",
    "MIN_ALT_FT",
    "POE_ALT_FT",
    "POE_PROBABILITIES",
    "POE_SIGMA_FPS",
    "W20_KT",
    "DrydenParameters",
    "dryden_parameters",
    "low_altitude_laws",
    "poe_sigma_fps",
]
