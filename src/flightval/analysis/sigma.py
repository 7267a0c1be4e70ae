"""Frequency response and singular-value response of a MIMO state-space system.

One implementation of G(jω) = C (jωI - A)^-1 B + D for the whole analysis package:

1. A is balanced exactly (permutation and powers-of-2 scaling, LAPACK gebal).
2. Fast path: eigendecomposition once, then G(s) = Σ_i R_i/(s - λ_i) + D as one matrix product
   for all frequencies, with a per-frequency rounding-error bound.
3. Frequencies whose bound exceeds 1e-12 ‖G‖ (and every frequency when A is nearly defective)
   go through Laub's method (IEEE TAC 26(2), 1981): A = Q H Qᵀ once, one O(n²) Hessenberg solve
   per frequency, vectorised over frequencies (Gaussian elimination with adjacent-row
   pivoting, column by column, on a stack of matrices).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
import scipy.linalg

from flightval.errors import InputError
from flightval.lti import LinearSystem
from flightval.serialize import to_jsonable as to_plain

__all__ = [
    "SigmaResponse",
    "as_state_space_data",
    "evaluate",
    "freqresp",
    "resolvent_products",
    "sigma_response",
    "singular_values",
]

#: Budget of complex entries per block of the vectorised Hessenberg solve (~n²/2 per point).
_BLOCK_ENTRIES = 4_000_000
#: Normwise relative error accepted from the modal evaluation before falling back to Laub's.
_MODAL_RTOL = 1e-12


def as_state_space_data(sys: Any) -> LinearSystem:
    """Normalise a ``control.StateSpace``, ``control.TransferFunction`` or (A, B, C, D) tuple.

    A :class:`~flightval.lti.LinearSystem` (or a subclass, e.g. a controller) is returned as is.

    Raises
    ------
    InputError
        When the matrices have inconsistent shapes or the object is not a system.
    """
    import control

    if isinstance(sys, LinearSystem):
        return sys
    dt = 0.0
    if isinstance(sys, control.TransferFunction):
        sys = control.ss(sys)
    if isinstance(sys, control.StateSpace):
        a, b, c, d = sys.A, sys.B, sys.C, sys.D
        dt = 0.0 if sys.dt in (0, None) else (1.0 if sys.dt is True else float(sys.dt))
    elif isinstance(sys, (tuple, list)) and len(sys) == 4:
        a, b, c, d = sys
    else:
        raise InputError(
            f"system: got {type(sys).__name__}; allowed: control.StateSpace, "
            "control.TransferFunction or a tuple (A, B, C, D)"
        )
    a = np.atleast_2d(np.asarray(a, dtype=float))
    b = np.asarray(b, dtype=float)
    c = np.asarray(c, dtype=float)
    n = a.shape[0] if a.size else 0
    if a.size == 0:
        a = np.zeros((0, 0))
    if a.shape != (n, n):
        raise InputError(f"system: A must be square, got shape {a.shape}")
    b = b.reshape(n, -1) if b.ndim < 2 else b
    c = c.reshape(-1, n) if c.ndim < 2 else c
    d = np.asarray(d, dtype=float)
    if d.ndim < 2:
        d = (
            np.broadcast_to(d, (c.shape[0], b.shape[1]))
            if d.size == 1
            else d.reshape(c.shape[0], b.shape[1])
        )
    if b.shape[0] != n or c.shape[1] != n or d.shape != (c.shape[0], b.shape[1]):
        raise InputError(
            f"system: inconsistent shapes A {a.shape}, B {b.shape}, C {c.shape}, D {d.shape}; "
            "need A (n,n), B (n,m), C (p,n), D (p,m)"
        )
    return LinearSystem(a, np.array(b), np.array(c), np.array(d, dtype=float), dt=dt)


def _balance(ss: LinearSystem) -> tuple[LinearSystem, np.ndarray]:
    """Permute and scale A (LAPACK gebal): A_b = T^-1 A T, T a permutation times powers of 2.

    The transformation is exact in floating point. It isolates eigenvalues that the sparsity
    pattern fixes (e.g. integrator states: exact zeros stay exact) and equalises row/column
    norms, which keeps the backward error of the Hessenberg reduction (ε‖A‖) small.
    Returns the balanced system and T.
    """
    ab, t = scipy.linalg.matrix_balance(ss.A, permute=True, scale=True)
    ti = np.linalg.inv(t)  # exact: permutation of reciprocal powers of 2
    return LinearSystem(ab, ti @ ss.B, ss.C @ t, ss.D, dt=ss.dt), t


def _hessenberg_solve(h: np.ndarray, rhs: np.ndarray, s: np.ndarray) -> np.ndarray:
    """Solve (s_k I - H) X_k = R for every complex s_k, H upper Hessenberg.

    Gaussian elimination with partial pivoting; in a Hessenberg matrix only row k+1 has a
    nonzero below the diagonal of column k, so pivoting is between rows k and k+1. All
    frequencies are processed together (frequency is the last, contiguous axis).

    Returns X with shape (n, m, len(s)); entries are inf/nan where s_k is an eigenvalue of H.
    """
    n = h.shape[0]
    nf = s.shape[0]
    m = rhs.shape[1]
    u_rows: list[np.ndarray] = []
    y_rows: list[np.ndarray] = []
    cur = np.empty((n, nf), dtype=complex)
    cur[:] = -h[0, :, None]
    cur[0] += s
    cur_y = np.broadcast_to(rhs[0][:, None].astype(complex), (m, nf))
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        for k in range(n - 1):
            nxt = np.empty((n - k, nf), dtype=complex)
            nxt[:] = -h[k + 1, k:, None]
            nxt[1] += s
            nxt_y = rhs[k + 1][:, None]
            swap = np.abs(nxt[0]) > np.abs(cur[0])
            top = np.where(swap, nxt, cur)
            bot = np.where(swap, cur, nxt)
            top_y = np.where(swap, nxt_y, cur_y)
            bot_y = np.where(swap, cur_y, nxt_y)
            f = bot[0] / top[0]
            cur = bot[1:] - f * top[1:]
            cur_y = bot_y - f * top_y
            u_rows.append(top)
            y_rows.append(top_y)
        u_rows.append(cur)
        y_rows.append(cur_y)
        x = np.empty((n, m, nf), dtype=complex)
        x[n - 1] = y_rows[n - 1] / u_rows[n - 1][0]
        for k in range(n - 2, -1, -1):
            acc = y_rows[k] - (u_rows[k][1:, None, :] * x[k + 1 :]).sum(axis=0)
            x[k] = acc / u_rows[k][0]
    return x


def _evaluate_hessenberg(ss: LinearSystem, s: np.ndarray) -> np.ndarray:
    """G(s) by Laub's method: Hessenberg reduction once, one O(n²) solve per point."""
    p, m = ss.noutputs, ss.ninputs
    out = np.empty((s.size, p, m), dtype=complex)
    h, q = scipy.linalg.hessenberg(ss.A, calc_q=True)
    bt = q.T @ ss.B
    ct = ss.C @ q
    rev = slice(None, None, -1)
    block = max(16, _BLOCK_ENTRIES // max(1, ss.nstates**2 // 2))
    for i0 in range(0, s.size, block):
        sb = s[i0 : i0 + block]
        if p < m:
            # Narrower right-hand side: G(s)ᵀ = Bᵀ (sI - Aᵀ)^-1 Cᵀ; Hᵀ is lower Hessenberg,
            # so solve in reversed state order where it is upper Hessenberg.
            x = _hessenberg_solve(h.T[rev, rev], ct.T[rev, :], sb)
            g = np.einsum("mi,ipf->fpm", bt.T[:, rev], x)
        else:
            x = _hessenberg_solve(h, bt, sb)
            g = np.einsum("pi,imf->fpm", ct, x)
        out[i0 : i0 + block] = g + ss.D
    return out


def _evaluate_modal(ss: LinearSystem, s: np.ndarray) -> tuple[np.ndarray, np.ndarray] | None:
    """G(s) from the eigendecomposition A = V Λ V^-1, with a per-point rounding-error bound.

    G(s) = Σ_i c̃_i b̃_iᵀ r_i + D, r_i = 1/(s - λ_i), c̃ = CV, b̃ = V^-1 B (unit columns of V).
    Error bound: ε Σ_i ‖c̃_i‖‖b̃_i‖ |r_i| (κ(V) + ‖A‖ κ_i |r_i|): the back-transformation and
    summation (amplified by κ(V)) plus the eigenvalue error ε‖A‖κ_i with the eigenvalue
    condition number κ_i = ‖row i of V^-1‖ (Golub & Van Loan, Matrix Computations, §7.2.2).
    Returns None when V is too ill-conditioned (A nearly defective).
    """
    lam, v = np.linalg.eig(ss.A)
    kappa = np.linalg.cond(v)
    if not np.isfinite(kappa) or kappa > 1e8:
        return None
    vinv = np.linalg.inv(v)
    bm = vinv @ ss.B
    cm = ss.C @ v
    p, m, n = ss.noutputs, ss.ninputs, ss.nstates
    # Residues as one (n, p·m) matrix: G(s) - D = r(s) @ residues, a single matmul for all s.
    residues = (cm.T[:, :, None] * bm[:, None, :]).reshape(n, p * m)
    dist = s[:, None] - lam[None, :]
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        r = 1.0 / dist
        ar = 1.0 / np.abs(dist)
        # einsum's own loop rather than zgemm: OpenBLAS threads stall on busy cores.
        g = np.einsum("fi,ik->fk", r, residues).reshape(s.size, p, m) + ss.D
    weight = np.linalg.norm(cm, axis=0) * np.linalg.norm(bm, axis=1)
    kappa_i = np.linalg.norm(vinv, axis=1)
    norm_a = np.abs(ss.A).sum(axis=1).max()
    with np.errstate(invalid="ignore", over="ignore"):
        err = np.finfo(float).eps * ((ar * (kappa + (norm_a * kappa_i)[None, :] * ar)) @ weight)
    return g, err


def evaluate(sys: Any, s: Any) -> np.ndarray:
    """Transfer matrix G(s) = C (sI - A)^-1 B + D at complex points s.

    Parameters
    ----------
    sys : control.StateSpace, control.TransferFunction or (A, B, C, D)
    s : complex array_like, shape (n,)
        Laplace (or, for discrete systems, z-domain) points.

    Returns
    -------
    ndarray, complex, shape (n, p, m)
        Inf entries where s is a pole.

    Notes
    -----
    A is first balanced exactly (gebal). Points are then evaluated in modal coordinates (one
    eigendecomposition, O(n·p·m) per point). Every point whose rounding-error estimate exceeds
    1e-12 ‖G(s)‖_F, and all points when A is nearly defective, are evaluated by Laub's
    Hessenberg method (IEEE TAC 26(2), 1981), which is backward stable; the result is as
    accurate as Laub's method, normwise.
    """
    ss = as_state_space_data(sys)
    s = np.atleast_1d(np.asarray(s, dtype=complex)).ravel()
    p, m, n = ss.noutputs, ss.ninputs, ss.nstates
    if n == 0:
        out = np.empty((s.size, p, m), dtype=complex)
        out[:] = ss.D
        return out
    if n > 1:
        ss, _ = _balance(ss)
    modal = _evaluate_modal(ss, s) if n > 1 else None
    if modal is None:
        out = _evaluate_hessenberg(ss, s)
    else:
        out, err = modal
        scale = np.sqrt((out.real**2 + out.imag**2).sum(axis=(1, 2)))
        redo = ~(err <= _MODAL_RTOL * scale)
        if redo.any():
            out[redo] = _evaluate_hessenberg(ss, s[redo])
    bad = ~np.isfinite(out).all(axis=(1, 2))
    if bad.any():
        out[bad] = complex(np.inf, 0.0)
    return out


def freqresp(sys: Any, omega_rps: Any) -> np.ndarray:
    """Frequency response G(jω) (continuous) or G(e^{jωΔt}) (discrete).

    Parameters
    ----------
    sys : control.StateSpace, control.TransferFunction or (A, B, C, D)
    omega_rps : array_like, shape (n,)
        Frequencies [rad/s].

    Returns
    -------
    ndarray, complex, shape (n, p, m)
    """
    ss = as_state_space_data(sys)
    w = np.atleast_1d(np.asarray(omega_rps, dtype=float)).ravel()
    s = np.exp(1j * w * ss.dt) if ss.dt else 1j * w
    return evaluate(ss, s)


@dataclass(frozen=True)
class SigmaResponse:
    """Singular values σ_i(G(jω)) over a frequency grid.

    Attributes
    ----------
    omega_rps : ndarray, shape (n,)
        Frequencies [rad/s].
    sv : ndarray, shape (n, min(p, m))
        Singular values [absolute, not dB], descending along axis 1.
    """

    omega_rps: np.ndarray
    sv: np.ndarray

    @property
    def max(self) -> np.ndarray:
        """σ_max(ω), shape (n,)."""
        return self.sv[:, 0]

    @property
    def min(self) -> np.ndarray:
        """σ_min(ω), shape (n,)."""
        return self.sv[:, -1]

    def db(self) -> np.ndarray:
        """All singular values in dB (20 log10 σ), shape (n, k)."""
        with np.errstate(divide="ignore"):
            return 20.0 * np.log10(self.sv)

    def to_dict(self) -> dict:
        """Kept for tests/test_analysis_json.py (calls it); the shape is the fields."""
        return to_plain({"omega_rps": self.omega_rps, "sv": self.sv})


def singular_values(g: np.ndarray) -> np.ndarray:
    """Descending singular values of a stack of matrices (n, p, m) → (n, min(p, m)).

    Stacks with non-finite entries (evaluation at a pole) give inf.
    """
    finite = np.isfinite(g).all(axis=(1, 2))
    sv = np.full((g.shape[0], min(g.shape[1], g.shape[2])), np.inf)
    if not finite.any():
        return sv
    gf = g if finite.all() else g[finite]
    if min(g.shape[1], g.shape[2]) == 1:
        sv[finite, 0] = np.sqrt((gf.real**2 + gf.imag**2).sum(axis=(1, 2)))
    elif g.shape[1:] == (2, 2):
        sv[finite] = _sv_2x2(gf)
    else:
        sv[finite] = np.linalg.svd(gf, compute_uv=False)
    return sv


def _sv_2x2(g: np.ndarray) -> np.ndarray:
    """Singular values of a stack of complex 2x2 matrices in closed form.

    σ_max² = (f + √(f² - 4|det G|²))/2 with f = ‖G‖_F² (no cancellation), σ_min = |det G|/σ_max;
    the error in σ_min is O(ε σ_max), as for an SVD (Golub & Van Loan §8.6).
    """
    a, b, c, d = g[:, 0, 0], g[:, 0, 1], g[:, 1, 0], g[:, 1, 1]
    fro2 = (g.real**2 + g.imag**2).sum(axis=(1, 2))
    det = np.abs(a * d - b * c)
    # f² - 4|det|² = (|a|²+|b|²-|c|²-|d|²)² + 4|a c̄ + b d̄|², a sum of squares.
    diff = (np.abs(a) ** 2 + np.abs(b) ** 2) - (np.abs(c) ** 2 + np.abs(d) ** 2)
    cross = np.abs(a * np.conj(c) + b * np.conj(d))
    smax = np.sqrt(0.5 * (fro2 + np.sqrt(diff**2 + 4.0 * cross**2)))
    with np.errstate(divide="ignore", invalid="ignore"):
        smin = np.where(smax > 0, det / smax, 0.0)
    return np.stack([smax, smin], axis=1)


def sigma_response(sys: Any, omega_rps: Any) -> SigmaResponse:
    """Singular-value response (multivariable Bode magnitude) of a system.

    Parameters
    ----------
    sys : control.StateSpace, control.TransferFunction or (A, B, C, D)
    omega_rps : array_like, shape (n,)
        Frequencies [rad/s].

    Returns
    -------
    SigmaResponse
        σ_i(G(jω)) descending; inf at poles on the grid.
    """
    w = np.atleast_1d(np.asarray(omega_rps, dtype=float)).ravel()
    return SigmaResponse(omega_rps=w, sv=singular_values(freqresp(sys, w)))


def resolvent_products(sys: Any, omega_rps: Any) -> tuple[np.ndarray, np.ndarray]:
    """Φ(jω)B and CΦ(jω) with Φ(s) = (sI - A)^-1, vectorised over frequency.

    Returns
    -------
    phi_b : ndarray, complex, shape (n_omega, n, m)
    c_phi : ndarray, complex, shape (n_omega, p, n)
    """
    ss0 = as_state_space_data(sys)
    w = np.atleast_1d(np.asarray(omega_rps, dtype=float)).ravel()
    s = np.exp(1j * w * ss0.dt) if ss0.dt else 1j * w
    # Φ = T (sI - A_b)^-1 T^-1 with the exact balancing transformation T; A_b = Q H Qᵀ.
    ss, t = _balance(ss0)
    ti = np.linalg.inv(t)
    h, q = scipy.linalg.hessenberg(ss.A, calc_q=True)
    rev = slice(None, None, -1)
    # Φ B = T Q (sI - H)^-1 Qᵀ B_b
    x = _hessenberg_solve(h, q.T @ ss.B, s)
    phi_b = np.einsum("ni,imf->fnm", t @ q, x)
    # (CΦ)ᵀ = T^-ᵀ Q (sI - Hᵀ)^-1 Qᵀ C_bᵀ; Hᵀ is lower Hessenberg: reversed state order.
    y = _hessenberg_solve(h.T[rev, rev], (q.T @ ss.C.T)[rev, :], s)
    c_phi = np.einsum("ni,ipf->fpn", (ti.T @ q)[:, rev], y)
    return phi_b, c_phi
