"""Structural checks used by the design algorithms, reported in words.

PBH (Popov-Belevitch-Hautus) tests: (A, B) is stabilisable iff rank [λI - A, B] = n for every
eigenvalue λ of A with Re λ >= 0; (C, A) is detectable iff (Aᵀ, Cᵀ) is stabilisable.
"""

from __future__ import annotations

import numpy as np
import scipy.linalg

__all__ = ["is_stable", "transmission_zeros", "uncontrollable_modes", "unobservable_modes"]


def _fmt(lams) -> str:
    return ", ".join(f"{complex(v).real:.4g}{complex(v).imag:+.4g}j" for v in lams)


def uncontrollable_modes(A, B, *, tol: float = 1e-9, only_unstable: bool = True) -> list[complex]:
    """Eigenvalues of A that fail the PBH rank test with B (unstable ones only by default)."""
    a = np.atleast_2d(np.asarray(A, float))
    b = np.asarray(B, float).reshape(a.shape[0], -1)
    n = a.shape[0]
    out = []
    scale = max(1.0, float(np.linalg.norm(a, 2)), float(np.linalg.norm(b, 2)))
    for lam in np.linalg.eigvals(a):
        if only_unstable and lam.real < -1e-9:
            continue
        m = np.hstack([lam * np.eye(n) - a, b])
        sv = np.linalg.svd(m, compute_uv=False)
        if sv[n - 1] <= tol * scale:
            out.append(complex(lam))
    return out


def unobservable_modes(A, C, *, tol: float = 1e-9, only_unstable: bool = True) -> list[complex]:
    """Eigenvalues of A that fail the PBH rank test with C (unstable ones only by default)."""
    a = np.atleast_2d(np.asarray(A, float))
    c = np.asarray(C, float).reshape(-1, a.shape[0])
    return uncontrollable_modes(a.T, c.T, tol=tol, only_unstable=only_unstable)


def describe_modes(lams) -> str:
    return _fmt(lams)


def is_stable(A, margin: float = 0.0) -> bool:
    """All eigenvalues of A with real part < -margin."""
    a = np.atleast_2d(np.asarray(A, float))
    return a.size == 0 or bool(np.max(np.linalg.eigvals(a).real) < -margin)


def transmission_zeros(A, B, C, D) -> np.ndarray:
    """Finite invariant zeros of a square system: generalised eigenvalues of the Rosenbrock pencil.

    z with rank [[zI - A, -B], [C, D]] < n + m (Emami-Naeini & Van Dooren, Automatica 1982).
    """
    a = np.atleast_2d(np.asarray(A, float))
    n = a.shape[0]
    b = np.asarray(B, float).reshape(n, -1)
    c = np.asarray(C, float).reshape(-1, n)
    d = np.asarray(D, float).reshape(c.shape[0], b.shape[1])
    m, p = b.shape[1], c.shape[0]
    big = np.block([[a, b], [c, d]])
    e = np.block([[np.eye(n), np.zeros((n, m))], [np.zeros((p, n)), np.zeros((p, m))]])
    if p != m:
        raise ValueError("transmission_zeros: square systems only")
    with np.errstate(divide="ignore", invalid="ignore"):
        w = scipy.linalg.eigvals(big, e)
    w = w[np.isfinite(w)]
    return w[np.abs(w) < 1e8]
