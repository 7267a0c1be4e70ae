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
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
import scipy.linalg
import scipy.signal

from flightval.conventions import WIND_NAMES, WIND_UNITS
from flightval.errors import InputError

KT_TO_FPS: float = 1852.0 / 0.3048 / 3600.0
#: White-noise intensity of the shaping filters (see the module docstring).
NOISE_INTENSITY: float = 0.5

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

    def to_dict(self) -> dict:
        return {
            "convention": "MIL-F-8785C scale lengths",
            "sigma_u_fps": self.sigma_u_fps,
            "sigma_v_fps": self.sigma_v_fps,
            "sigma_w_fps": self.sigma_w_fps,
            "L_u_ft": self.L_u_ft,
            "L_v_ft": self.L_v_ft,
            "L_w_ft": self.L_w_ft,
            "wingspan_ft": self.wingspan_ft,
            "alt_ft": None if math.isnan(self.alt_ft) else self.alt_ft,
            "source": self.source,
        }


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


def vertical_filter_ccf(
    sigma_fps: float, length_ft: float, vt_fps: float
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The w (or v) Dryden shaping filter in controllable canonical form.

    x' = [[0, 1], [-1/tau^2, -2/tau]] x + [0, 1]^T n,  w = [b0, b1] x,
    b0 = sigma sqrt(2 tau) / tau^2, b1 = sigma sqrt(2 tau) sqrt(3) / tau, tau = L / V [s];
    the filter of the spectrum 2 tau sigma^2 (1 + 3 tau^2 w^2) / (1 + tau^2 w^2)^2
    (docs/architecture.md).
    """
    tau = length_ft / vt_fps
    gain = sigma_fps * math.sqrt(2.0 * tau)
    A = np.array([[0.0, 1.0], [-1.0 / tau**2, -2.0 / tau]])
    B = np.array([[0.0], [1.0]])
    C = np.array([[gain / tau**2, gain * math.sqrt(3.0) / tau]])
    return A, B, C


@dataclass(frozen=True, eq=False)
class DrydenFilter:
    """Combined 8-state shaping filter of the six gust channels at one airspeed.

    States: u (1), v (2, canonical form), w (2), p (1), q (1), r (1). Inputs: four independent
    white noises of intensity ``NOISE_INTENSITY`` (u, v, w, p). Outputs in ``WIND_NAMES`` order:
    u_w, v_w, w_w [ft/s], p_w, q_w, r_w [rad/s].
    """

    A: np.ndarray
    B: np.ndarray
    C: np.ndarray
    vt_fps: float
    params: DrydenParameters
    names: tuple[str, ...] = WIND_NAMES
    #: state blocks in dependency order (u, v, w, p, q <- w, r <- v)
    blocks: tuple[tuple[int, ...], ...] = ((0,), (1, 2), (3, 4), (5,), (6,), (7,))

    @property
    def n_states(self) -> int:
        return int(self.A.shape[0])

    def transfer(self, omega_rps: np.ndarray) -> np.ndarray:
        """Frequency responses H(j omega), shape (6, 4, len(omega))."""
        w = np.atleast_1d(np.asarray(omega_rps, dtype=float))
        n = self.n_states
        out = np.empty((self.C.shape[0], self.B.shape[1], w.size), dtype=complex)
        for k, wk in enumerate(w):
            out[:, :, k] = self.C @ np.linalg.solve(1j * wk * np.eye(n) - self.A, self.B)
        return out

    def psd_one_sided_per_hz(self, f_hz: np.ndarray) -> np.ndarray:
        """Analytic one-sided PSD per Hz of each output [unit^2/Hz], shape (6, len(f))."""
        h = self.transfer(2.0 * np.pi * np.asarray(f_hz, dtype=float))
        # One-sided per Hz = 2 x two-sided per Hz = 2 * q * |H|^2 with q = 1/2.
        return 2.0 * NOISE_INTENSITY * np.sum(np.abs(h) ** 2, axis=1)

    def state_covariance(self) -> np.ndarray:
        """Stationary state covariance: A P + P A^T + q B B^T = 0."""
        q = NOISE_INTENSITY * self.B @ self.B.T
        return scipy.linalg.solve_continuous_lyapunov(self.A, -q)

    def output_covariance(self) -> np.ndarray:
        """Stationary covariance of the six gust outputs."""
        return self.C @ self.state_covariance() @ self.C.T

    def discretize(self, dt_s: float) -> tuple[np.ndarray, np.ndarray]:
        """Exact discretisation: (A_d = expm(A T), Q_d) by Van Loan's method.

        x[k+1] = A_d x[k] + e[k], e ~ N(0, Q_d), Q_d = int_0^T e^{A s} q B B^T e^{A^T s} ds.
        """
        n = self.n_states
        m = np.zeros((2 * n, 2 * n))
        m[:n, :n] = -self.A
        m[:n, n:] = NOISE_INTENSITY * self.B @ self.B.T
        m[n:, n:] = self.A.T
        e = scipy.linalg.expm(m * dt_s)
        ad = e[n:, n:].T
        qd = ad @ e[:n, n:]
        return ad, 0.5 * (qd + qd.T)


def dryden_filter(params: DrydenParameters, vt_fps: float) -> DrydenFilter:
    """Build the combined shaping filter (module docstring) for an airspeed [ft/s]."""
    V = float(vt_fps)
    if not V > 0:
        raise InputError(f"turbulence airspeed {vt_fps!r}: allowed a value > 0 ft/s")
    b = params.wingspan_ft
    A = np.zeros((8, 8))
    B = np.zeros((8, 4))
    C = np.zeros((6, 8))
    # u: first order, H = sigma 2 sqrt(tau) / (1 + tau s)
    if params.L_u_ft > 0:
        tau = params.L_u_ft / V
        A[0, 0] = -1.0 / tau
        B[0, 0] = 1.0
        C[0, 0] = params.sigma_u_fps * 2.0 * math.sqrt(tau) / tau
    for row, (sig, L, i, k) in enumerate(
        ((params.sigma_v_fps, params.L_v_ft, 1, 1), (params.sigma_w_fps, params.L_w_ft, 3, 2)),
        start=1,
    ):
        if L > 0:
            a2, b2, c2 = vertical_filter_ccf(sig, L, V)
            A[i : i + 2, i : i + 2] = a2
            B[i : i + 2, k : k + 1] = b2
            C[row, i : i + 2] = c2[0]
    # p: first order with time constant 4b/(pi V)
    tau_p = 4.0 * b / (math.pi * V)
    A[5, 5] = -1.0 / tau_p
    B[5, 3] = 1.0
    if params.L_w_ft > 0:
        gain_p = (
            params.sigma_w_fps
            * math.sqrt(2.0 * math.pi)
            * math.sqrt(0.8 / V)
            * (math.pi / (4.0 * b)) ** (1.0 / 6.0)
            / params.L_w_ft ** (1.0 / 3.0)
        )
        C[3, 5] = gain_p / tau_p
    # q_w = -(1/V) dw/dt through 1/(1 + tau_q s); dw/dt = C_w (A_w x_w + B_w n_w)
    tau_q = 4.0 * b / (math.pi * V)
    cw, aw, bw = C[2, 3:5], A[3:5, 3:5], B[3:5, 2]
    A[6, 6] = -1.0 / tau_q
    A[6, 3:5] = -(cw @ aw) / (V * tau_q)
    B[6, 2] = -(cw @ bw) / (V * tau_q)
    C[4, 6] = 1.0
    # r_w = +(1/V) dv/dt through 1/(1 + tau_r s)
    tau_r = 3.0 * b / (math.pi * V)
    cv, av, bv = C[1, 1:3], A[1:3, 1:3], B[1:3, 1]
    A[7, 7] = -1.0 / tau_r
    A[7, 1:3] = (cv @ av) / (V * tau_r)
    B[7, 1] = (cv @ bv) / (V * tau_r)
    C[5, 7] = 1.0
    return DrydenFilter(A=A, B=B, C=C, vt_fps=V, params=params)


@dataclass(frozen=True, eq=False)
class GustHistory:
    """A frozen body-axis gust record, replayable into either model.

    Attributes
    ----------
    t_s : sample times [s], shape (n,), t_s[k] = k * dt_s
    values : shape (n, 6), columns in ``conventions.WIND_NAMES`` order
        (u_w, v_w, w_w [ft/s], p_w, q_w, r_w [rad/s])
    dt_s : sample step [s]
    info : how it was made (parameters, airspeed, seed entropy), plain data
    """

    t_s: np.ndarray
    values: np.ndarray
    dt_s: float
    info: dict = field(default_factory=dict)
    names: tuple[str, ...] = WIND_NAMES

    def __post_init__(self) -> None:
        if self.values.shape != (self.t_s.shape[0], len(WIND_NAMES)):
            raise ValueError(f"gust values shape {self.values.shape} != ({self.t_s.size}, 6)")
        self.t_s.setflags(write=False)
        self.values.setflags(write=False)

    @property
    def n(self) -> int:
        return int(self.t_s.shape[0])

    def column(self, name: str) -> np.ndarray:
        return self.values[:, self.names.index(name)]

    @property
    def translational_fps(self) -> np.ndarray:
        """(n, 3) u_w, v_w, w_w [ft/s] (what JSBSim accepts)."""
        return self.values[:, :3]

    def without_rotation(self) -> GustHistory:
        """The same history with p_w = q_w = r_w = 0."""
        v = np.array(self.values)
        v[:, 3:] = 0.0
        return GustHistory(np.array(self.t_s), v, self.dt_s, {**self.info, "rotational": False})

    def rms(self) -> dict[str, float]:
        return {
            n: float(np.sqrt(np.mean(self.values[:, i] ** 2))) for i, n in enumerate(self.names)
        }

    @staticmethod
    def zeros(n: int, dt_s: float) -> GustHistory:
        return GustHistory(np.arange(n) * dt_s, np.zeros((n, 6)), dt_s, {"kind": "none"})

    def to_dict(self) -> dict:
        return {
            "n": self.n,
            "dt_s": self.dt_s,
            "names": list(self.names),
            "units": {n: WIND_UNITS[n] for n in self.names},
            "rms": self.rms(),
            "info": self.info,
        }


def as_seed_sequence(seed: int | np.random.SeedSequence | None) -> np.random.SeedSequence:
    """A ``SeedSequence`` from an int, an existing sequence or None (fresh entropy)."""
    if isinstance(seed, np.random.SeedSequence):
        return seed
    return np.random.SeedSequence(seed)


def child_seed(seed: int | np.random.SeedSequence | None, i: int) -> np.random.SeedSequence:
    """The i-th child of a seed, without mutating it (``SeedSequence.spawn`` counts calls)."""
    ss = as_seed_sequence(seed)
    return np.random.SeedSequence(ss.entropy, spawn_key=(*ss.spawn_key, i), pool_size=ss.pool_size)


def generate_gusts(
    filt: DrydenFilter,
    dt_s: float,
    n_samples: int,
    seed: int | np.random.SeedSequence | None = 0,
    *,
    stationary_start: bool = True,
) -> GustHistory:
    """Sample a Dryden record by the exact discretisation of the shaping filter.

    Parameters
    ----------
    filt : the combined shaping filter (``dryden_filter``)
    dt_s : sample step [s]
    n_samples : number of samples n (t = 0, dt, ..., (n-1) dt)
    seed : int or ``numpy.random.SeedSequence`` (one per run)
    stationary_start : draw x[0] from the stationary covariance (else x[0] = 0)
    """
    if not dt_s > 0 or n_samples < 1:
        raise InputError(f"gust record dt_s={dt_s!r}, n={n_samples!r}: allowed dt > 0, n >= 1")
    ss = as_seed_sequence(seed)
    rng = np.random.default_rng(ss)
    ad, qd = filt.discretize(dt_s)
    ld = _psd_sqrt(qd)
    n = filt.n_states
    x = np.zeros(n)
    if stationary_start:
        x = _psd_sqrt(filt.state_covariance()) @ rng.standard_normal(n)
    e = rng.standard_normal((n_samples, n)) @ ld.T
    # x[k] = A_d x[k-1] + E[k] with E[0] = x[0], E[k] = e[k-1]
    drive = np.vstack([x[None, :], e[:-1]])
    xs = _block_recursion(ad, drive, filt.blocks)
    values = xs @ filt.C.T
    info = {
        "kind": "dryden",
        "params": filt.params.to_dict(),
        "vt_fps": filt.vt_fps,
        "seed_entropy": str(ss.entropy),
        "seed_spawn_key": list(ss.spawn_key),
        "discretisation": "exact (expm, Van Loan)",
        "rotational": True,
    }
    return GustHistory(np.arange(n_samples) * dt_s, values, float(dt_s), info)


def _block_recursion(ad: np.ndarray, drive: np.ndarray, blocks) -> np.ndarray:
    """x[k] = A x[k-1] + E[k] (x[-1] = 0) for a block lower-triangular A, block by block.

    Blocks of one or two states in an order where each block depends only on earlier ones are
    run as IIR filters (``scipy.signal.lfilter``, C speed); anything else by a plain loop.
    """
    n_samples, n = drive.shape
    order = [i for b in (blocks or ()) for i in b]
    ok = sorted(order) == list(range(n)) and all(len(b) <= 2 for b in blocks)
    if ok:
        seen: list[int] = []
        for b in blocks:
            later = [i for i in range(n) if i not in seen and i not in b]
            ok = ok and not np.any(ad[np.ix_(b, later)])
            seen += list(b)
    if not ok:
        xs = np.empty((n_samples, n))
        x = np.zeros(n)
        for k in range(n_samples):
            x = ad @ x + drive[k]
            xs[k] = x
        return xs
    xs = np.zeros((n_samples, n))
    done: list[int] = []
    for b in blocks:
        s = np.array(drive[:, b])
        if done:
            coupling = xs[:-1, done] @ ad[np.ix_(b, done)].T
            s[1:] += coupling
        if len(b) == 1:
            xs[:, b[0]] = scipy.signal.lfilter([1.0], [1.0, -ad[b[0], b[0]]], s[:, 0])
        else:
            (a00, a01), (a10, a11) = ad[np.ix_(b, b)]
            den = [1.0, -(a00 + a11), a00 * a11 - a01 * a10]
            xs[:, b[0]] = scipy.signal.lfilter([1.0, -a11], den, s[:, 0]) + scipy.signal.lfilter(
                [0.0, a01], den, s[:, 1]
            )
            xs[:, b[1]] = scipy.signal.lfilter([0.0, a10], den, s[:, 0]) + scipy.signal.lfilter(
                [1.0, -a00], den, s[:, 1]
            )
        done += list(b)
    return xs


def _psd_sqrt(m: np.ndarray) -> np.ndarray:
    """A square root S (S S^T = m) of a symmetric positive semi-definite matrix."""
    w, v = np.linalg.eigh(0.5 * (m + m.T))
    return v * np.sqrt(np.clip(w, 0.0, None))
