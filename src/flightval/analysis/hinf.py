"""Peak of σ_max(G(jω)) over all ω (L∞ / H∞ norm) by Hamiltonian iteration.

Boyd & Balakrishnan (Math. Control Signals Systems 3, 1990) and Bruinsma & Steinbuch (Systems &
Control Letters 14, 1990): γ is a singular value of G(jω) iff jω is an eigenvalue of the
Hamiltonian H(γ). Starting from a lower bound, each iteration evaluates σ_max at the midpoints
of the intervals where σ_max > γ and converges quadratically to the true peak. For a stable G
this is the H∞ norm; otherwise it is the L∞ norm (peak on the imaginary axis).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
import scipy.optimize

from flightval.analysis.sigma import as_state_space_data, freqresp, singular_values
from flightval.errors import InputError

__all__ = ["HinfPeak", "hinf_peak"]


@dataclass(frozen=True)
class HinfPeak:
    """Peak singular value over frequency.

    Attributes
    ----------
    peak : float
        max_ω σ_max(G(jω)) [absolute]; inf when G has a pole on the imaginary axis.
    omega_rps : float
        Frequency of the peak [rad/s] (inf when the peak is approached as ω → ∞, i.e. at D).
    upper_bound : float
        γ for which the Hamiltonian has no imaginary eigenvalue (peak ≤ upper_bound).
    iterations : int
    slycot_peak : float or None
        ``control.linfnorm`` (SLICOT AB13DD) value when a cross-check was asked for.
    """

    peak: float
    omega_rps: float
    upper_bound: float
    iterations: int
    slycot_peak: float | None = None

    @property
    def peak_db(self) -> float:
        return 20.0 * math.log10(self.peak) if self.peak > 0 else -math.inf

    def to_dict(self) -> dict:
        """Kept for tests/test_analysis_json.py and test_analysis_loops.py (call it)."""

        def f(x: float | None) -> float | None:
            return None if x is None or not math.isfinite(x) else float(x)

        return {
            "peak": f(self.peak),
            "peak_db": f(self.peak_db),
            "omega_rps": f(self.omega_rps),
            "upper_bound": f(self.upper_bound),
            "iterations": self.iterations,
            "slycot_peak": f(self.slycot_peak),
        }


def _smax(ss: Any, w: np.ndarray) -> np.ndarray:
    return singular_values(freqresp(ss, w))[:, 0]


def _imag_axis_frequencies(ham: np.ndarray) -> np.ndarray:
    """Non-negative ω with jω (numerically) an eigenvalue of the Hamiltonian, sorted."""
    ev = np.linalg.eigvals(ham)
    scale = max(1.0, float(np.abs(ev).max(initial=0.0)))
    on_axis = np.abs(ev.real) <= 1e-7 * np.maximum(1.0, np.abs(ev)) + 1e-12 * scale
    w = np.abs(ev.imag[on_axis])
    return np.unique(np.round(w, 12)) if w.size else w


def hinf_peak(sys: Any, tol: float = 1e-9, cross_check: bool = False) -> HinfPeak:
    """True peak of σ_max(G(jω)) and its frequency (Bruinsma–Steinbuch iteration).

    Parameters
    ----------
    sys : control.StateSpace, control.TransferFunction or (A, B, C, D), continuous time
    tol : float
        Relative tolerance on the peak (the iteration stops when (1+2 tol)·γ_lb is not reached
        by σ_max anywhere).
    cross_check : bool
        Also compute ``control.linfnorm`` (slycot AB13DD) and store it in ``slycot_peak``.

    Returns
    -------
    HinfPeak
    """
    ss = as_state_space_data(sys)
    if ss.dt:
        raise InputError("hinf_peak: discrete-time system given; only continuous time (dt=0)")
    a, b, c, d = ss.A, ss.B, ss.C, ss.D
    n = ss.nstates
    sd = float(np.linalg.norm(d, 2)) if d.size else 0.0
    if n == 0:
        return HinfPeak(sd, 0.0, sd, 0)
    lam = np.linalg.eigvals(a)
    axis = np.abs(lam.real) <= 1e-12 * np.maximum(1.0, np.abs(lam))
    if axis.any():
        w_pole = float(np.abs(lam[axis].imag).min())
        return HinfPeak(math.inf, w_pole, math.inf, 0)

    # Initial lower bound: dc, ∞, the pole magnitudes (most lightly damped first) and a
    # coarse grid spanning the pole magnitudes.
    mags = np.abs(lam)
    lo, hi = max(mags.min() * 1e-2, 1e-8), mags.max() * 1e2
    cand = np.concatenate([[0.0], np.abs(lam.imag), mags, np.geomspace(lo, hi, 200)])
    sv = _smax(ss, cand)
    k = int(np.argmax(sv))
    gamma_lb, w_best = float(sv[k]), float(cand[k])
    if sd > gamma_lb:
        gamma_lb, w_best = sd, math.inf
    gamma_ub = math.inf
    it = 0
    for it in range(1, 101):  # noqa: B007
        gamma = (1.0 + 2.0 * tol) * gamma_lb
        if gamma <= 0.0:
            break
        r = d.T @ d - gamma**2 * np.eye(d.shape[1])
        s = d @ d.T - gamma**2 * np.eye(d.shape[0])
        ri = np.linalg.inv(r)
        si = np.linalg.inv(s)
        ham = np.block(
            [
                [a - b @ ri @ d.T @ c, -gamma * b @ ri @ b.T],
                [gamma * c.T @ si @ c, -a.T + c.T @ d @ ri @ b.T],
            ]
        )
        wi = _imag_axis_frequencies(ham)
        if wi.size == 0:
            gamma_ub = gamma
            break
        mids = 0.5 * (wi[:-1] + wi[1:]) if wi.size > 1 else wi
        mids = np.concatenate([mids, wi])
        svm = _smax(ss, mids)
        j = int(np.argmax(svm))
        if svm[j] <= gamma_lb * (1.0 + tol):
            gamma_ub = gamma
            break
        gamma_lb, w_best = float(svm[j]), float(mids[j])

    # Polish the peak frequency (the value changes only at O(tol)).
    if math.isfinite(w_best) and w_best > 0:
        res = scipy.optimize.minimize_scalar(
            lambda lw: -_smax(ss, np.array([math.exp(lw)]))[0],
            bounds=(math.log(w_best) - 0.05, math.log(w_best) + 0.05),
            method="bounded",
            options={"xatol": 1e-10},
        )
        if -res.fun > gamma_lb:
            gamma_lb, w_best = float(-res.fun), float(math.exp(res.x))
    slycot = None
    if cross_check:
        import control

        slycot = float(control.linfnorm(control.ss(a, b, c, d), tol=tol)[0])
    return HinfPeak(gamma_lb, w_best, max(gamma_ub, gamma_lb), it, slycot)
