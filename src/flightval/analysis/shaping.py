"""Plant shaping: integrators in each control channel and a dc-balancing precompensator.

docs/architecture.md, "Balancing and type 1": integrators make the steady-state step error zero; a
constant
precompensator P = γ H(0)^-1 with H(0) = C(-A)^-1 B + D makes all singular values of H(0)P equal
to γ at dc, and after integrators the loop σ_i all follow γ/ω at low frequency (-20 dB/decade).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from flightval.analysis.sigma import as_state_space_data
from flightval.errors import InputError

__all__ = ["add_integrators", "dc_balancing_precompensator", "dc_gain", "with_precompensator"]


def dc_gain(sys: Any) -> np.ndarray:
    """H(0) = D - C A^-1 B [output units per input unit].

    Raises
    ------
    InputError
        When A has a pole at the origin (H(0) infinite).
    """
    ss = as_state_space_data(sys)
    if ss.nstates == 0:
        return ss.D.copy()
    lam = np.linalg.eigvals(ss.A)
    scale = max(1.0, float(np.abs(lam).max()))
    at0 = np.abs(lam) <= 1e-10 * scale
    if at0.any() or np.linalg.cond(ss.A) > 1e14:
        raise InputError(
            f"dc gain: A has {int(at0.sum()) or 'a'} pole(s) at the origin (|λ| ≤ "
            f"{1e-10 * scale:.1g}); H(0) = C(-A)^-1 B is infinite; balance the plant before "
            "adding integrators"
        )
    return ss.D - ss.C @ np.linalg.solve(ss.A, ss.B)


def dc_balancing_precompensator(sys: Any, gamma: float = 1.0) -> np.ndarray:
    """P = γ H(0)^-1, so that all singular values of H(0) P equal γ.

    Parameters
    ----------
    sys : square system (p = m)
    gamma : float
        Common dc singular value [absolute], > 0.

    Raises
    ------
    InputError
        H non-square, A with a pole at the origin, or H(0) singular.
    """
    if not gamma > 0:
        raise InputError(f"dc balancing: gamma={gamma}; need > 0")
    ss = as_state_space_data(sys)
    if ss.noutputs != ss.ninputs:
        raise InputError(
            f"dc balancing: H is {ss.noutputs}x{ss.ninputs}; P = gamma H(0)^-1 needs a square plant"
        )
    h0 = dc_gain(ss)
    sv = np.linalg.svd(h0, compute_uv=False)
    if sv[-1] <= 1e-12 * max(sv[0], 1e-300):
        raise InputError(
            f"dc balancing: H(0) is singular (singular values {', '.join(f'{x:.3g}' for x in sv)});"
            " the plant has a transmission zero at s=0, so P = gamma H(0)^-1 does not exist"
        )
    return gamma * np.linalg.inv(h0)


def add_integrators(sys: Any) -> Any:
    """G(s)/s in every control channel: x_i' = u, x' = Ax + B x_i, y = Cx + D x_i.

    Returns
    -------
    control.StateSpace
        States [x, x_i] (n + m), same inputs and outputs.
    """
    import control

    ss = as_state_space_data(sys)
    n, m, p = ss.nstates, ss.ninputs, ss.noutputs
    a = np.block([[ss.A, ss.B], [np.zeros((m, n)), np.zeros((m, m))]])
    b = np.vstack([np.zeros((n, m)), np.eye(m)])
    c = np.hstack([ss.C, ss.D])
    return control.ss(a, b, c, np.zeros((p, m)))


def with_precompensator(sys: Any, P: Any) -> Any:
    """Series connection G(s) P (P constant, m x m'), as control.StateSpace."""
    import control

    ss = as_state_space_data(sys)
    pp = np.atleast_2d(np.asarray(P, dtype=float))
    if pp.shape[0] != ss.ninputs:
        raise InputError(f"precompensator: P has {pp.shape[0]} rows; plant has {ss.ninputs} inputs")
    return control.ss(ss.A, ss.B @ pp, ss.C, ss.D @ pp)
