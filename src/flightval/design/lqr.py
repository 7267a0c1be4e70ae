"""Linear-quadratic regulator, continuous and sampled (docs/architecture.md, "LQR").

Continuous: u = -K x minimising ½∫(xᵀQx + uᵀRu + 2xᵀNu)dt, K = R^-1 (BᵀP + Nᵀ) from the control
ARE AᵀP + PA - (PB + N)R^-1(BᵀP + Nᵀ) + Q = 0. Discrete: the plant is sampled with a zero-order
hold at ``dt_s`` and the discrete ARE is solved (Franklin, Powell & Workman, *Digital Control of
Dynamic Systems*, ch. 9). Existence needs (A, B) stabilisable and (Q^½, A) detectable; both are
checked first and a failure names the offending modes.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import scipy.linalg

from flightval.design.checks import describe_modes, uncontrollable_modes, unobservable_modes
from flightval.errors import CheckFailed, InputError
from flightval.serialize import json_field

__all__ = ["LQRResult", "dlqr", "lqr"]


@dataclass(frozen=True)
class LQRResult:
    """State-feedback gain u = -K x.

    Attributes
    ----------
    K : gain (m, n)
    P : ARE solution (n, n)
    poles : closed-loop eigenvalues, eig(A - BK) (continuous [1/s]) or of Ad - Bd K (discrete)
    dt_s : 0 for continuous, else the sample time [s]
    Ad, Bd : the sampled plant (discrete only)
    """

    K: np.ndarray
    P: np.ndarray
    poles: np.ndarray
    dt_s: float = 0.0
    Ad: np.ndarray | None = field(default=None, metadata=json_field(skip=True).metadata)
    Bd: np.ndarray | None = field(default=None, metadata=json_field(skip=True).metadata)

    def __post_init__(self) -> None:
        # eigenvalues stored complex (eigvals gives a real array when every pole is real),
        # so the JSON form is always {"real": [...], "imag": [...]}
        object.__setattr__(self, "poles", np.asarray(self.poles, complex))


def _sym_sqrt(q: np.ndarray) -> np.ndarray:
    w, v = np.linalg.eigh(0.5 * (q + q.T))
    return (v * np.sqrt(np.clip(w, 0, None))) @ v.T


def _prepare(A, B, Q, R, N):
    a = np.atleast_2d(np.asarray(A, float))
    n = a.shape[0]
    b = np.asarray(B, float).reshape(n, -1)
    m = b.shape[1]
    q = np.atleast_2d(np.asarray(Q, float))
    r = np.atleast_2d(np.asarray(R, float))
    nn = np.zeros((n, m)) if N is None else np.asarray(N, float).reshape(n, m)
    if q.shape != (n, n) or r.shape != (m, m):
        raise InputError(f"lqr: Q must be {n}x{n} and R {m}x{m}; got {q.shape}, {r.shape}")
    q = 0.5 * (q + q.T)
    r = 0.5 * (r + r.T)
    if np.min(np.linalg.eigvalsh(r)) <= 0:
        raise InputError("lqr: R must be symmetric positive definite (every control weighted)")
    qn = q - nn @ np.linalg.solve(r, nn.T)
    if np.min(np.linalg.eigvalsh(qn)) < -1e-9 * max(1.0, np.abs(q).max()):
        raise InputError("lqr: Q - N R^-1 Nᵀ must be positive semidefinite")
    return a, b, q, r, nn, qn


def _check(a, b, qn, r, nn, what: str, discrete: bool = False) -> None:
    an = a - b @ np.linalg.solve(r, nn.T)
    if discrete:
        # Unstable means |λ| >= 1: map to continuous through the Cayley transform.
        ident = np.eye(a.shape[0])
        if np.any(np.abs(np.linalg.eigvals(an) + 1) < 1e-12):
            an = an + 1e-9 * ident
        b = np.linalg.solve(an + ident, b)
        an = np.linalg.solve(an + ident, an - ident)
    unc = uncontrollable_modes(an, b)
    if unc:
        raise CheckFailed(
            f"{what}: (A, B) is not stabilisable; unstable modes not reachable from the inputs: "
            f"{describe_modes(unc)}"
        )
    uno = unobservable_modes(an, _sym_sqrt(qn))
    if uno:
        raise CheckFailed(
            f"{what}: (Q^1/2, A) is not detectable; unstable modes not weighted by Q: "
            f"{describe_modes(uno)} (weight them, or they stay unstable)"
        )


def lqr(A, B, Q, R, N=None) -> LQRResult:
    """Continuous-time LQR.

    Parameters
    ----------
    A (n, n), B (n, m) : plant
    Q (n, n) >= 0, R (m, m) > 0, N (n, m) : weights

    Raises
    ------
    InputError : weights of the wrong shape or definiteness
    CheckFailed : (A, B) not stabilisable or (Q^½, A) not detectable (the modes are named)
    """
    a, b, q, r, nn, qn = _prepare(A, B, Q, R, N)
    _check(a, b, qn, r, nn, "lqr")
    p = scipy.linalg.solve_continuous_are(a, b, q, r, s=nn)
    k = np.linalg.solve(r, b.T @ p + nn.T)
    return LQRResult(K=k, P=p, poles=np.linalg.eigvals(a - b @ k))


def zoh(A, B, dt_s: float):
    """Zero-order-hold sampling: Ad = e^{A dt}, Bd = ∫_0^dt e^{Aτ}dτ B (block exponential)."""
    a = np.atleast_2d(np.asarray(A, float))
    n = a.shape[0]
    b = np.asarray(B, float).reshape(n, -1)
    m = b.shape[1]
    big = np.zeros((n + m, n + m))
    big[:n, :n] = a * dt_s
    big[:n, n:] = b * dt_s
    e = scipy.linalg.expm(big)
    return e[:n, :n], e[:n, n:]


def dlqr(A, B, Q, R, dt_s: float, N=None) -> LQRResult:
    """Sampled-data LQR: the plant sampled by zero-order hold at ``dt_s`` [s], then the DARE.

    The weights are applied per sample (Q, R as in the discrete index Σ xₖᵀQxₖ + uₖᵀRuₖ).
    """
    if not dt_s > 0:
        raise InputError(f"dlqr: sample time dt_s must be > 0 s, got {dt_s}")
    a, b, q, r, nn, qn = _prepare(A, B, Q, R, N)
    ad, bd = zoh(a, b, dt_s)
    _check(ad, bd, qn, r, nn, "dlqr", discrete=True)
    p = scipy.linalg.solve_discrete_are(ad, bd, q, r, s=nn)
    k = np.linalg.solve(r + bd.T @ p @ bd, bd.T @ p @ ad + nn.T)
    return LQRResult(K=k, P=p, poles=np.linalg.eigvals(ad - bd @ k), dt_s=dt_s, Ad=ad, Bd=bd)
