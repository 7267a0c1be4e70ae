"""Observers: pole placement (Ackermann, robust multi-output) and the steady-state Kalman filter.

x̂' = A x̂ + B u + L (y - C x̂ - D u). Pole placement is the dual of state-feedback placement on
(Aᵀ, Cᵀ): Ackermann's formula for one output (Kailath, *Linear Systems*, 1980, sec. 2.4), and the
robust methods of Kautsky, Nichols & Van Dooren (Int. J. Control 41, 1985; KNV0) and
Tits & Yang (IEEE TAC 41, 1996; YT, for complex poles) via ``scipy.signal.place_poles``
for several. Kalman: L = P Cᵀ R^-1 from the filter ARE
A P + P Aᵀ + G Q Gᵀ - P Cᵀ R^-1 C P = 0 (docs/architecture.md, "Observer / Kalman filter").
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.linalg

from flightval.design.checks import describe_modes, uncontrollable_modes, unobservable_modes
from flightval.errors import CheckFailed, InputError

__all__ = ["KalmanResult", "ObserverResult", "ackermann_observer", "kalman", "place_observer"]


@dataclass(frozen=True)
class ObserverResult:
    """Observer gain L (n, p) and the error-dynamics poles eig(A - LC) [1/s]."""

    L: np.ndarray
    poles: np.ndarray
    method: str

    def __post_init__(self) -> None:
        # eigenvalues stored complex (eigvals gives a real array when every pole is real),
        # so the JSON form is always {"real": [...], "imag": [...]}
        object.__setattr__(self, "poles", np.asarray(self.poles, complex))


@dataclass(frozen=True)
class KalmanResult:
    """Steady-state Kalman filter: gain L (n, p), error covariance P (n, n), poles eig(A - LC)."""

    L: np.ndarray
    P: np.ndarray
    poles: np.ndarray

    def __post_init__(self) -> None:
        # eigenvalues stored complex (eigvals gives a real array when every pole is real),
        # so the JSON form is always {"real": [...], "imag": [...]}
        object.__setattr__(self, "poles", np.asarray(self.poles, complex))


def _ac(A, C):
    a = np.atleast_2d(np.asarray(A, float))
    c = np.asarray(C, float).reshape(-1, a.shape[0])
    return a, c


def _check_poles(poles, n):
    poles = np.atleast_1d(np.asarray(poles, complex))
    if poles.size != n:
        raise InputError(f"observer poles: need {n} poles, got {poles.size}")
    for p in poles:
        if abs(p.imag) > 0 and not np.any(np.isclose(poles, np.conj(p))):
            raise InputError(f"observer poles: {p} has no complex-conjugate partner")
    return poles


def ackermann_observer(A, C, poles) -> ObserverResult:
    """Single-output observer by Ackermann's formula: L = φ(A) O^-1 e_n.

    φ(s) = Π(s - p_i) is the desired characteristic polynomial, O the observability matrix.

    Raises
    ------
    InputError : more than one output, or wrong number of poles
    CheckFailed : (C, A) not observable
    """
    a, c = _ac(A, C)
    n = a.shape[0]
    if c.shape[0] != 1:
        raise InputError(
            f"ackermann_observer: one output only, got {c.shape[0]}; use place_observer"
        )
    poles = _check_poles(poles, n)
    obs = np.vstack([c @ np.linalg.matrix_power(a, i) for i in range(n)])
    if np.linalg.matrix_rank(obs) < n:
        bad = unobservable_modes(a, c, only_unstable=False)
        raise CheckFailed(f"ackermann_observer: (C, A) not observable; modes {describe_modes(bad)}")
    coeffs = np.real(np.poly(poles))
    phi = sum(cf * np.linalg.matrix_power(a, n - i) for i, cf in enumerate(coeffs))
    en = np.zeros((n, 1))
    en[-1, 0] = 1.0
    ell = phi @ np.linalg.solve(obs, en)
    return ObserverResult(L=ell, poles=np.linalg.eigvals(a - ell @ c), method="ackermann")


def place_observer(A, C, poles) -> ObserverResult:
    """Multi-output observer by robust pole placement (KNV method, scipy.signal.place_poles)."""
    a, c = _ac(A, C)
    poles = _check_poles(poles, a.shape[0])
    if c.shape[0] == 1:
        return ackermann_observer(a, c, poles)
    bad = unobservable_modes(a, c, only_unstable=False)
    if bad:
        raise CheckFailed(f"place_observer: (C, A) not observable; modes {describe_modes(bad)}")
    method = "KNV0" if np.all(np.isreal(poles)) else "YT"
    import scipy.signal

    res = scipy.signal.place_poles(a.T, c.T, poles, method=method)
    ell = np.real(res.gain_matrix.T)
    return ObserverResult(L=ell, poles=np.linalg.eigvals(a - ell @ c), method=method)


def kalman(A, C, G, Q, R) -> KalmanResult:
    """Steady-state Kalman-Bucy filter gain.

    Parameters
    ----------
    A (n, n), C (p, n) : plant
    G (n, q) : process-noise input matrix
    Q (q, q) >= 0 : process-noise intensity; R (p, p) > 0 : measurement-noise intensity

    Raises
    ------
    InputError : R singular / not positive definite, shapes wrong
    CheckFailed : (C, A) not detectable, or (A, G Q^½) not stabilisable
    """
    a, c = _ac(A, C)
    n, p = a.shape[0], c.shape[0]
    g = np.asarray(G, float).reshape(n, -1)
    q = np.atleast_2d(np.asarray(Q, float))
    r = np.atleast_2d(np.asarray(R, float))
    if q.shape != (g.shape[1], g.shape[1]) or r.shape != (p, p):
        raise InputError(
            f"kalman: Q must be {g.shape[1]}x{g.shape[1]} and R {p}x{p}; got {q.shape}, {r.shape}"
        )
    r = 0.5 * (r + r.T)
    ev = np.linalg.eigvalsh(r)
    if ev.min() <= 1e-14 * max(1.0, ev.max()):
        raise InputError(
            f"kalman: measurement-noise intensity R is singular (eigenvalues {ev.tolist()}); "
            "every measurement needs noise R > 0 (or remove the noise-free measurement)"
        )
    uno = unobservable_modes(a, c)
    if uno:
        raise CheckFailed(
            f"kalman: (C, A) not detectable; unstable modes not seen by the measurements: "
            f"{describe_modes(uno)}"
        )
    gq = g @ (0.5 * (q + q.T)) @ g.T
    w, v = np.linalg.eigh(gq)
    unc = uncontrollable_modes(a, (v * np.sqrt(np.clip(w, 0, None))))
    if unc:
        raise CheckFailed(
            f"kalman: (A, G Q^1/2) not stabilisable; unstable modes not excited by process noise: "
            f"{describe_modes(unc)}"
        )
    pcov = scipy.linalg.solve_continuous_are(a.T, c.T, gq, r)
    ell = pcov @ c.T @ np.linalg.inv(r)
    return KalmanResult(L=ell, P=pcov, poles=np.linalg.eigvals(a - ell @ c))
