"""Dryden atmospheric turbulence (MIL-F-8785C, with the MIL-HDBK-1797 intensity charts).

Length convention: **MIL-F-8785C** throughout (full scale lengths: L_w = h near the ground,
L = 1750 ft at medium/high altitude). MIL-HDBK-1797 writes the same spectra with half-lengths and
2L in the formulas; its lengths are never used here.

Spectrum convention. With tau = L / V [s] the shaping filters are

    H_u(s) = sigma_u * 2 sqrt(tau_u) / (1 + tau_u s)
    H_v(s) = sigma_v * sqrt(2 tau_v) (1 + sqrt(3) tau_v s) / (1 + tau_v s)^2      (same for w)
    H_p(s) = sigma_w sqrt(2 pi) sqrt(0.8 / V) (pi / (4 b))^(1/6) / (L_w^(1/3) (1 + 4 b s / (pi V)))
    q_w(s) = -(s / V) / (1 + 4 b s / (pi V)) * w_w(s)
    r_w(s) = +(s / V) / (1 + 3 b s / (pi V)) * v_w(s)

driven by independent continuous white noises of intensity 1/2 (E[n(t) n(t')] = delta(t - t')/2).
Then Phi(omega) = |H(j omega)|^2 (e.g. Phi_w = 2 tau sigma^2 (1 + 3 tau^2 omega^2) /
(1 + tau^2 omega^2)^2, the form of docs/architecture.md) is the **one-sided PSD per Hz** evaluated
at
omega = 2 pi f:  sigma^2 = integral_0^inf Phi(2 pi f) df, which is what ``scipy.signal.welch``
estimates. It equals 2 pi times the one-sided per-(rad/s) spectrum of MIL-F-8785C (the form with
L/pi), so every record has RMS sigma.

Gust rates are the angular velocity of the air mass in body axes, subtracted from the body rates
like the translational wind is subtracted from the body velocity (air-relative p = p - p_w):
p_w = dw_g/dy, q_w = -dw_g/dx, r_w = dv_g/dx, with the frozen-field relation d/dx = (1/V) d/dt
and the span filters of MIL-F-8785C. (MIL-F-8785C's own q_g = dw_g/dx and r_g = -dv_g/dx have the
opposite signs: its equations add them.) The gusts are applied along body axes (u forward,
v right, w down), the usual simplification for small alpha and level flight.

Generation: exact discretisation of the combined 8-state filter at the step T (A_d = expm(A T),
Q_d from Van Loan's method), a stationary initial state, and ``numpy.random.SeedSequence``
per record, so a seed gives the same history whatever the scheduling.

The code is split into :mod:`~flightval.turbulence.parameters` (intensities and scale lengths),
:mod:`~flightval.turbulence.filters` (shaping filters), :mod:`~flightval.turbulence.generate`
(gust records, seeds) and :mod:`~flightval.turbulence.discrete` (the MIL-F-8785C discrete
1-cosine gust). Every public name is importable from here.
"""

from __future__ import annotations

from flightval.turbulence.discrete import (
    DiscreteGust,
    DiscreteGustShape,
    add_gust,
    discrete_gust_history,
)
from flightval.turbulence.filters import (
    NOISE_INTENSITY,
    DrydenFilter,
    dryden_filter,
    vertical_filter_ccf,
)
from flightval.turbulence.generate import GustHistory, as_seed_sequence, child_seed, generate_gusts
from flightval.turbulence.parameters import (
    HIGH_ALT_LIMIT_FT,
    HIGH_ALT_SCALE_FT,
    KT_TO_FPS,
    LEVEL_PROBABILITY,
    LOW_ALT_LIMIT_FT,
    MIN_ALT_FT,
    POE_ALT_FT,
    POE_PROBABILITIES,
    POE_SIGMA_FPS,
    W20_KT,
    DrydenParameters,
    dryden_parameters,
    low_altitude_laws,
    poe_sigma_fps,
)

__all__ = [
    "HIGH_ALT_LIMIT_FT",
    "HIGH_ALT_SCALE_FT",
    "KT_TO_FPS",
    "LEVEL_PROBABILITY",
    "LOW_ALT_LIMIT_FT",
    "MIN_ALT_FT",
    "NOISE_INTENSITY",
    "POE_ALT_FT",
    "POE_PROBABILITIES",
    "POE_SIGMA_FPS",
    "W20_KT",
    "DiscreteGust",
    "DiscreteGustShape",
    "DrydenFilter",
    "DrydenParameters",
    "GustHistory",
    "add_gust",
    "as_seed_sequence",
    "child_seed",
    "discrete_gust_history",
    "dryden_filter",
    "dryden_parameters",
    "generate_gusts",
    "low_altitude_laws",
    "poe_sigma_fps",
    "vertical_filter_ccf",
]
