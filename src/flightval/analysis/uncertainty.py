"""Multiplicative uncertainty bounds m(ω) for the stability-robustness test σ_max(T) < 1/m.

Output multiplicative uncertainty: G' = (I + M) G, so M = (G' - G) G^-1 and m(ω) = σ_max(M(jω))
(docs/architecture.md, "Multivariable frequency analysis"; Doyle & Stein, IEEE TAC 26(1), 1981). The
sources implemented here: two models (exact), an additive ΔG, a neglected flexible mode, plant
parameter variation (first-order formula and exact difference) and a user-given function.
Model reduction lives in :mod:`flightval.analysis.reduction`.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from flightval.analysis.sigma import (
    as_state_space_data,
    freqresp,
    resolvent_products,
    singular_values,
)
from flightval.errors import InputError
from flightval.serialize import to_jsonable as to_plain

__all__ = [
    "ParameterVariation",
    "SingularPlantError",
    "first_order_delta_g",
    "flexible_mode",
    "from_function",
    "multiplicative_from_additive",
    "multiplicative_from_models",
    "output_multiplicative",
    "parameter_variation",
]

#: σ_min/σ_max below which G(jω) is treated as singular (cannot be inverted meaningfully).
SINGULAR_RCOND = 1e-12


class SingularPlantError(InputError):
    """The nominal transfer matrix is non-square or singular at some frequency.

    ``omega_rps`` is the first offending frequency [rad/s] (None for a non-square plant).
    """

    def __init__(self, message: str, omega_rps: float | None = None) -> None:
        super().__init__(message)
        self.omega_rps = omega_rps


def _response(g: Any, omega_rps: np.ndarray, name: str) -> np.ndarray:
    """Frequency response of a system, or a precomputed (n, p, m) array checked for shape."""
    if isinstance(g, np.ndarray) and g.ndim == 3:
        if g.shape[0] != omega_rps.size:
            raise InputError(
                f"{name}: frequency-response array has {g.shape[0]} frequencies, "
                f"omega_rps has {omega_rps.size}"
            )
        return g.astype(complex)
    return freqresp(g, omega_rps)


def output_multiplicative(
    g_nominal: np.ndarray, delta_g: np.ndarray, omega_rps: np.ndarray
) -> np.ndarray:
    """M(jω) = ΔG(jω) G(jω)^-1 for stacks of responses (n, p, p).

    Raises
    ------
    SingularPlantError
        If G is non-square or σ_min/σ_max < 1e-12 (or non-finite) at some ω.
    """
    _, p, m = g_nominal.shape
    if p != m:
        raise SingularPlantError(
            f"G_nominal is non-square ({p} outputs x {m} inputs); the output multiplicative "
            "uncertainty (G' - G) G^-1 needs a square plant"
        )
    if delta_g.shape != g_nominal.shape:
        raise InputError(
            f"perturbation: shape {delta_g.shape[1:]} differs from G_nominal {g_nominal.shape[1:]}"
        )
    sv = singular_values(g_nominal)
    with np.errstate(invalid="ignore", divide="ignore"):
        rc = sv[:, -1] / sv[:, 0]
    bad = ~np.isfinite(sv).all(axis=1) | ~(rc >= SINGULAR_RCOND)
    if bad.any():
        k = int(np.flatnonzero(bad)[0])
        raise SingularPlantError(
            f"G_nominal is singular at ω={omega_rps[k]:.6g} rad/s "
            f"(σ_min/σ_max={rc[k]:.3g}, limit {SINGULAR_RCOND:g}); "
            "cannot form (G' - G) G^-1 there",
            omega_rps=float(omega_rps[k]),
        )
    # M = ΔG G^-1  ⇔  Gᵀ Mᵀ = ΔGᵀ
    mt = np.linalg.solve(np.swapaxes(g_nominal, 1, 2), np.swapaxes(delta_g, 1, 2))
    return np.swapaxes(mt, 1, 2)


def multiplicative_from_models(G_nominal: Any, G_perturbed: Any, omega_rps: Any) -> np.ndarray:
    """m(ω) = σ_max((G_perturbed - G_nominal) G_nominal^-1), output multiplicative.

    Parameters
    ----------
    G_nominal, G_perturbed : control.StateSpace, control.TransferFunction, (A, B, C, D) or
        a precomputed complex response array of shape (n, p, p)
    omega_rps : array_like, shape (n,)
        Frequencies [rad/s].

    Returns
    -------
    ndarray, shape (n,)

    Raises
    ------
    SingularPlantError (an InputError)
        When G_nominal is non-square, or singular at some ω (message names the ω).
    """
    w = np.atleast_1d(np.asarray(omega_rps, dtype=float)).ravel()
    g0 = _response(G_nominal, w, "G_nominal")
    g1 = _response(G_perturbed, w, "G_perturbed")
    return singular_values(output_multiplicative(g0, g1 - g0, w))[:, 0]


def multiplicative_from_additive(G_nominal: Any, delta_G: Any, omega_rps: Any) -> np.ndarray:
    """m(ω) = σ_max(ΔG G^-1) from an additive perturbation ΔG (system or (n, p, p) array)."""
    w = np.atleast_1d(np.asarray(omega_rps, dtype=float)).ravel()
    g0 = _response(G_nominal, w, "G_nominal")
    dg = _response(delta_G, w, "delta_G")
    return singular_values(output_multiplicative(g0, dg, w))[:, 0]


def flexible_mode(omega_n_rps: float, zeta: float, omega_rps: Any) -> np.ndarray:
    """m(ω) of a neglected flexible mode G' = G F, F(s) = ωn²/(s² + 2ζωn s + ωn²).

    M = F - 1 = -(s² + 2ζωn s)/(s² + 2ζωn s + ωn²) times I, so m(ω) = |F(jω) - 1|.

    Parameters
    ----------
    omega_n_rps : float
        Natural frequency of the mode [rad/s], > 0.
    zeta : float
        Damping ratio [-], ≥ 0.
    omega_rps : array_like
        Frequencies [rad/s].
    """
    if not omega_n_rps > 0 or not zeta >= 0:
        raise InputError(
            f"flexible mode: omega_n_rps={omega_n_rps}, zeta={zeta}; "
            "need omega_n_rps > 0, zeta >= 0"
        )
    s = 1j * np.atleast_1d(np.asarray(omega_rps, dtype=float)).ravel()
    num = s * s + 2.0 * zeta * omega_n_rps * s
    with np.errstate(divide="ignore", invalid="ignore"):
        m = np.abs(num / (num + omega_n_rps**2))
    return np.where(np.isnan(m), np.inf, m)


def from_function(bound: Any, omega_rps: Any) -> np.ndarray:
    """m(ω) from a user-given bound.

    Parameters
    ----------
    bound : control.TransferFunction / StateSpace / (A, B, C, D), or callable ω → m(ω)
        A system gives m(ω) = σ_max(bound(jω)), e.g. ``control.tf([1, 2], [20])`` for (s+2)/20
        (improper transfer functions are evaluated from their polynomials). A callable is called
        with the frequency array [rad/s] and must return non-negative values of the same shape.
    omega_rps : array_like
        Frequencies [rad/s].
    """
    import control

    w = np.atleast_1d(np.asarray(omega_rps, dtype=float)).ravel()
    if isinstance(bound, control.TransferFunction):
        resp = np.asarray(bound(1j * w, squeeze=False)).reshape(
            bound.noutputs, bound.ninputs, w.size
        )
        return singular_values(np.moveaxis(resp, -1, 0))[:, 0]
    if isinstance(bound, (control.StateSpace, tuple)):
        return singular_values(freqresp(bound, w))[:, 0]
    if callable(bound):
        m = np.asarray(bound(w), dtype=float)
        if m.shape != w.shape or not (m >= 0).all():
            raise InputError(
                f"m(ω) callable returned shape {m.shape} (values ≥ 0 required), expected {w.shape}"
            )
        return m
    raise InputError(
        f"m(ω) bound: got {type(bound).__name__}; allowed: control.TransferFunction, "
        "control.StateSpace, (A, B, C, D) or a callable of omega_rps"
    )


def first_order_delta_g(
    sys: Any,
    omega_rps: Any,
    dA: Any = None,
    dB: Any = None,
    dC: Any = None,
    dD: Any = None,
) -> np.ndarray:
    """First-order transfer-matrix change from state-space perturbations.

    ΔG = CΦΔB + ΔCΦB + CΦΔAΦB (+ ΔD), Φ = (jωI - A)^-1 (docs/architecture.md, parameter variation).

    Returns
    -------
    ndarray, complex, shape (n_omega, p, m)
    """
    ss = as_state_space_data(sys)
    n, p, m = ss.nstates, ss.noutputs, ss.ninputs
    da = np.zeros((n, n)) if dA is None else np.asarray(dA, dtype=float)
    db = np.zeros((n, m)) if dB is None else np.asarray(dB, dtype=float)
    dc = np.zeros((p, n)) if dC is None else np.asarray(dC, dtype=float)
    dd = np.zeros((p, m)) if dD is None else np.asarray(dD, dtype=float)
    for name, arr, shape in (("dA", da, (n, n)), ("dB", db, (n, m)), ("dC", dc, (p, n)),
                             ("dD", dd, (p, m))):  # fmt: skip
        if arr.shape != shape:
            raise InputError(f"parameter variation: {name} has shape {arr.shape}, need {shape}")
    phi_b, c_phi = resolvent_products(ss, omega_rps)
    return c_phi @ db + np.einsum("pn,fnm->fpm", dc, phi_b) + c_phi @ da @ phi_b + dd


@dataclass(frozen=True)
class ParameterVariation:
    """Transfer-matrix change between two operating points i → j.

    Attributes
    ----------
    omega_rps : ndarray (n,)
        Frequencies [rad/s].
    delta_g_first_order, delta_g_exact : ndarray complex (n, p, m)
        CΦΔB + ΔCΦB + CΦΔAΦB + ΔD at model i, and G_j - G_i.
    m_first_order, m_exact : ndarray (n,) or None
        σ_max(ΔG G_i^-1) for each ΔG (None when G_i is non-square).
    """

    omega_rps: np.ndarray
    delta_g_first_order: np.ndarray
    delta_g_exact: np.ndarray
    m_first_order: np.ndarray | None
    m_exact: np.ndarray | None

    def to_dict(self) -> dict:
        """Kept: σ_max curves instead of the complex ΔG (tests call it)."""

        def mag(x: np.ndarray) -> list:
            return singular_values(x)[:, 0].tolist()

        return to_plain(
            {
                "omega_rps": self.omega_rps,
                "sigma_max_delta_g_first_order": mag(self.delta_g_first_order),
                "sigma_max_delta_g_exact": mag(self.delta_g_exact),
                "m_first_order": self.m_first_order,
                "m_exact": self.m_exact,
            }
        )


def parameter_variation(G_i: Any, G_j: Any, omega_rps: Any) -> ParameterVariation:
    """ΔG between two linearisations (same state/input/output sets), first-order and exact.

    ΔA = A_j - A_i etc.; the first-order ΔG is evaluated at model i.
    """
    si = as_state_space_data(G_i)
    sj = as_state_space_data(G_j)
    if (si.A.shape, si.B.shape, si.C.shape) != (sj.A.shape, sj.B.shape, sj.C.shape):
        raise InputError(
            f"parameter variation: models differ in size (A {si.A.shape} vs {sj.A.shape}, "
            f"B {si.B.shape} vs {sj.B.shape}, C {si.C.shape} vs {sj.C.shape})"
        )
    w = np.atleast_1d(np.asarray(omega_rps, dtype=float)).ravel()
    dg1 = first_order_delta_g(si, w, sj.A - si.A, sj.B - si.B, sj.C - si.C, sj.D - si.D)
    gi = freqresp(si, w)
    dge = freqresp(sj, w) - gi
    m1 = me = None
    if si.noutputs == si.ninputs:
        m1 = singular_values(output_multiplicative(gi, dg1, w))[:, 0]
        me = singular_values(output_multiplicative(gi, dge, w))[:, 0]
    return ParameterVariation(w, dg1, dge, m1, me)
