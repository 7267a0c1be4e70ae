"""Low-order equivalent system (LOES) fit of the pitch-rate response (MIL-HDBK-1797).

Split out of :mod:`flightval.requirements.flying_qualities`, which re-exports every name.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from flightval.errors import InputError
from flightval.requirements.fq_levels import (
    LOES_GOOD_FIT_MAX,
    control_anticipation_parameter,
)

__all__ = [
    "PitchLoesFit",
    "fit_pitch_loes",
    "loes_mismatch",
    "loes_omega_grid",
    "pitch_loes_response",
]

# -- low-order equivalent system of the pitch response -----------------------------------------

_DB_PER_NEPER = 20.0 / math.log(10.0)
_DEG = 180.0 / math.pi
#: Phase weight of the mismatch function [dB²/deg²] (MIL-HDBK-1797, Hodgkinson).
_PHASE_WEIGHT = 0.01745


def loes_omega_grid(
    omega_min_rps: float = 0.1, omega_max_rps: float = 10.0, n: int = 60
) -> np.ndarray:
    """Log-spaced fit frequencies [rad/s] (MIL-HDBK-1797: 0.1 to 10 rad/s)."""
    return np.geomspace(float(omega_min_rps), float(omega_max_rps), int(n))


def pitch_loes_response(
    omega_rps: Any,
    gain: float,
    wn_rps: float,
    zeta: float,
    inv_t_theta2_rps: float,
    tau_e_s: float,
) -> np.ndarray:
    """K (s + 1/Tθ2) e^(-τe s) / (s² + 2 ζ ωn s + ωn²) at s = jω (complex, shape of omega).

    Parameters
    ----------
    omega_rps : array_like
        Frequencies [rad/s].
    gain : float
        K [1/s] (q/q_cmd dimensionless).
    wn_rps, zeta : float
        Short-period ωsp [rad/s] and ζsp [-].
    inv_t_theta2_rps : float
        1/Tθ2 [1/s].
    tau_e_s : float
        Equivalent time delay τe [s].
    """
    s = 1j * np.asarray(omega_rps, dtype=float)
    return (
        gain
        * (s + inv_t_theta2_rps)
        * np.exp(-tau_e_s * s)
        / (s**2 + 2.0 * zeta * wn_rps * s + wn_rps**2)
    )


def loes_mismatch(response_hos: Any, response_loes: Any) -> float:
    """Mismatch M = (20/n) Σ [ΔG² + 0.01745 Δφ²] (MIL-HDBK-1797, Hodgkinson).

    ΔG = 20 log10|G_hos/G_loes| [dB] and Δφ = ∠(G_hos/G_loes) [deg] wrapped into (-180, 180]
    at each of the n frequencies. M ≤ 10 is a good fit.
    """
    ratio = np.asarray(response_hos, dtype=complex) / np.asarray(response_loes, dtype=complex)
    db = 20.0 * np.log10(np.abs(ratio))
    ph = np.angle(ratio, deg=True)
    return float(20.0 / ratio.size * np.sum(db**2 + _PHASE_WEIGHT * ph**2))


@dataclass(frozen=True)
class PitchLoesFit:
    """Low-order equivalent system of q/q_cmd (MIL-HDBK-1797 4.2.1.2, equivalent systems).

    q/q_cmd ≈ gain (s + 1/Tθ2) e^(-τe s) / (s² + 2 ζsp ωsp s + ωsp²).

    Attributes
    ----------
    gain : float
        K [1/s].
    wn_rps : float
        Equivalent short-period frequency ωsp [rad/s].
    zeta : float
        Equivalent short-period damping ratio ζsp [-].
    inv_t_theta2_rps : float
        1/Tθ2 [1/s] (fitted, or the fixed value).
    tau_e_s : float
        Equivalent time delay τe [s].
    mismatch : float
        Mismatch function M [dB²] of the fit.
    good_fit : bool
        M ≤ 10 (MIL-HDBK-1797).
    omega_rps : tuple of float
        Frequencies of the fit [rad/s].
    inv_t_theta2_fixed : bool
        Whether 1/Tθ2 was fixed (not fitted).
    n_starts : int
        Local fits run from different starting guesses.
    """

    gain: float
    wn_rps: float
    zeta: float
    inv_t_theta2_rps: float
    tau_e_s: float
    mismatch: float
    good_fit: bool
    omega_rps: tuple[float, ...]
    inv_t_theta2_fixed: bool = False
    n_starts: int = 0

    def response(self, omega_rps: Any | None = None) -> np.ndarray:
        """The LOES frequency response (on the fit frequencies by default)."""
        w = self.omega_rps if omega_rps is None else omega_rps
        return pitch_loes_response(
            w, self.gain, self.wn_rps, self.zeta, self.inv_t_theta2_rps, self.tau_e_s
        )

    def cap_per_g_s2(self, n_alpha_g_per_rad: float) -> float:
        """CAP [1/(g s²)] of the equivalent short period for n/α [g/rad]."""
        return control_anticipation_parameter(self.wn_rps, n_alpha_g_per_rad)


def _loes_terms(params: np.ndarray, omega: np.ndarray, fixed_a: float | None):
    """ln G_loes (without the gain) and its derivatives with respect to the parameters
    z = [ln K, ln ωn, ln ζ, (ln a), τ] (shape (k, n))."""
    s = 1j * omega
    wn, zeta = math.exp(params[1]), math.exp(params[2])
    if fixed_a is None:
        a, tau = math.exp(params[3]), params[4]
    else:
        a, tau = fixed_a, params[3]
    den = s**2 + 2.0 * zeta * wn * s + wn**2
    ln_g = np.log(s + a) - tau * s - np.log(den)
    d = [
        np.ones_like(s),
        -(wn * (2.0 * zeta * s + 2.0 * wn)) / den,
        -(2.0 * zeta * wn * s) / den,
    ]
    if fixed_a is None:
        d.append(a / (s + a))
    d.append(-s)
    return ln_g, np.array(d)


def _wrap(x: np.ndarray) -> np.ndarray:
    return (x + math.pi) % (2.0 * math.pi) - math.pi


def fit_pitch_loes(
    omega_rps: Any,
    response: Any,
    *,
    inv_t_theta2_fixed: float | None = None,
    wn_guess_rps: float | None = None,
    zeta_guess: float | None = None,
    inv_t_theta2_guess: float | None = None,
    n_local: int = 4,
) -> PitchLoesFit:
    """Fit the pitch-rate LOES to a high-order frequency response q/q_cmd (MIL-HDBK-1797).

    Least squares on the mismatch function (:func:`loes_mismatch`) with
    ``scipy.optimize.least_squares`` (analytic Jacobian), parameters ln|K|, ln ωsp, ln ζsp,
    ln(1/Tθ2) (positive by construction, bounded to 1e-3 ω_min ≤ ωsp ≤ 1e3 ω_max,
    1e-4 ≤ ζsp ≤ 100, 1e-4 ≤ 1/Tθ2 ≤ 1e4 1/s) and 0 ≤ τe ≤ 1 s. Starting guesses: a grid of
    ωsp, ζsp, 1/Tθ2, τe (plus the given guesses, e.g. the dominant closed-loop pair) with the
    best gain for each; the ``n_local`` best are refined and the best fit is returned. The
    sign of K is taken from the lowest-frequency phase of each start.

    Parameters
    ----------
    omega_rps : array_like, (n,)
        Frequencies [rad/s], positive (MIL-HDBK-1797: 0.1-10 rad/s, :func:`loes_omega_grid`).
    response : array_like of complex, (n,)
        q/q_cmd(jω) of the high-order closed loop (e.g. ``flightval.analysis.sigma.freqresp``).
    inv_t_theta2_fixed : float, optional
        Fix 1/Tθ2 [1/s] (e.g. the airframe's) instead of fitting it.
    wn_guess_rps, zeta_guess, inv_t_theta2_guess : float, optional
        Extra starting values [rad/s, -, 1/s].
    n_local : int
        Number of local least-squares fits.

    Returns
    -------
    PitchLoesFit
    """
    from scipy.optimize import least_squares

    w = np.asarray(omega_rps, dtype=float).ravel()
    g = np.asarray(response, dtype=complex).ravel()
    if w.size != g.size or w.size < 6:
        raise InputError(f"omega has {w.size} points, response {g.size}: need the same, >= 6")
    if not (np.all(np.isfinite(w)) and np.all(w > 0)):
        raise InputError("omega_rps: must be finite and > 0")
    if not (np.all(np.isfinite(g)) and np.all(g != 0)):
        raise InputError("response: must be finite and nonzero")
    if inv_t_theta2_fixed is not None and not inv_t_theta2_fixed > 0:
        raise InputError(f"inv_t_theta2_fixed={inv_t_theta2_fixed!r}: must be > 0")
    fixed = None if inv_t_theta2_fixed is None else float(inv_t_theta2_fixed)
    ln_hos = np.log(g)
    n = w.size
    c = math.sqrt(20.0 / n)
    cp = c * math.sqrt(_PHASE_WEIGHT) * _DEG

    def residuals_from(diff: np.ndarray) -> np.ndarray:
        return np.concatenate([c * _DB_PER_NEPER * diff.real, cp * _wrap(diff.imag)])

    def fun(z: np.ndarray, sign_j: complex) -> np.ndarray:
        ln_g, _ = _loes_terms(z, w, fixed)
        return residuals_from(ln_hos - (z[0] + sign_j + ln_g))

    def jac(z: np.ndarray, sign_j: complex) -> np.ndarray:
        _, d = _loes_terms(z, w, fixed)
        return -np.hstack([c * _DB_PER_NEPER * d.real, cp * d.imag]).T

    # starting grid, with the best ln K (mean log-magnitude difference) for each
    w_lo, w_hi = float(w.min()), float(w.max())
    wns = list(np.geomspace(max(w_lo, 0.2), max(w_hi, 0.3), 8))
    zetas = [0.2, 0.45, 0.7, 1.0, 1.6]
    inv_ts = [0.3, 1.0, 3.0] if fixed is None else [fixed]
    taus = [1e-3, 0.05, 0.12, 0.25]
    if wn_guess_rps is not None and wn_guess_rps > 0:
        wns.append(float(wn_guess_rps))
    if zeta_guess is not None and zeta_guess > 0:
        zetas.append(float(zeta_guess))
    if fixed is None and inv_t_theta2_guess is not None and inv_t_theta2_guess > 0:
        inv_ts.append(float(inv_t_theta2_guess))
    starts = []
    for wn0 in wns:
        for z0 in zetas:
            for a0 in inv_ts:
                for t0 in taus:
                    tail = [math.log(a0), t0] if fixed is None else [t0]
                    z = np.array([0.0, math.log(wn0), math.log(z0), *tail])
                    ln_g, _ = _loes_terms(z, w, fixed)
                    diff = ln_hos - ln_g
                    sign_j = 0j if math.cos(float(diff.imag[np.argmin(w)])) >= 0 else 1j * math.pi
                    z[0] = float(np.mean(diff.real))
                    m = float(np.sum(fun(z, sign_j) ** 2))
                    starts.append((m, z, sign_j))
    starts.sort(key=lambda t: t[0])
    # bounds: ωsp, ζsp, 1/Tθ2 > 0 (log parameters, kept in wide finite ranges), 0 <= τe <= 1 s
    lo = [-60.0, math.log(1e-3 * w_lo), math.log(1e-4)]
    hi = [60.0, math.log(1e3 * w_hi), math.log(1e2)]
    if fixed is None:
        lo.append(math.log(1e-4))
        hi.append(math.log(1e4))
    lb, ub = np.array([*lo, 0.0]), np.array([*hi, 1.0])
    best: tuple[float, np.ndarray, complex] | None = None
    for _, z_start, sign_j in starts[: max(1, int(n_local))]:
        sol = least_squares(
            fun, np.clip(z_start, lb, ub), jac=jac, bounds=(lb, ub), method="trf", args=(sign_j,),
            ftol=1e-15, xtol=1e-15, gtol=1e-15, max_nfev=1000,
        )  # fmt: skip
        m = float(np.sum(sol.fun**2))
        if best is None or m < best[0]:
            best = (m, sol.x, sign_j)
    assert best is not None
    m, z, sign_j = best
    gain = math.exp(z[0]) * (-1.0 if sign_j else 1.0)
    a = math.exp(z[3]) if fixed is None else fixed
    wn, zeta, tau = math.exp(z[1]), math.exp(z[2]), float(z[-1])
    # the reported mismatch is the standard function of the fitted response
    m = loes_mismatch(g, pitch_loes_response(w, gain, wn, zeta, a, tau))
    return PitchLoesFit(
        gain=gain, wn_rps=wn, zeta=zeta, inv_t_theta2_rps=a, tau_e_s=tau, mismatch=m,
        good_fit=m <= LOES_GOOD_FIT_MAX, omega_rps=tuple(float(x) for x in w),
        inv_t_theta2_fixed=fixed is not None, n_starts=min(len(starts), max(1, int(n_local))),
    )  # fmt: skip
