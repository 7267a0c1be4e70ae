"""Exact parameter sensitivities of a CasADi model's linearisation (docs/uncertainty.md).

At a fixed operating point (x0, u0) — the trim — the linear model of ``CasadiF16`` is
A(p) = ∂f/∂x (x0, u0, p), B(p) = ∂f/∂u, C(p), D(p) (outputs: the 13 states then nz, ny,
qbar, mach, as in ``flightval.linearize.linearize_casadi``). ``linear_sensitivities`` returns
∂A/∂p_i, ∂B/∂p_i, ∂C/∂p_i, ∂D/∂p_i (and the wind matrices' ones) from CasADi Jacobians of
the Jacobians: exact partial derivatives **at the fixed trim**, not total derivatives (a
dispersed parameter also moves the trim, x0(p), u0(p)). ``total_sensitivities`` adds that
shift by the implicit function theorem: dA/dp_i = ∂A/∂p_i + Σ_j ∂A/∂x_j dx0_j/dp_i +
Σ_k ∂A/∂u_k du0_k/dp_i with (dx0/dp, du0/dp) from ``CasadiTrimmer.trim_derivatives``; the
trim-shift term is a central difference of the exact Jacobians along (dx0/dp_i, du0/dp_i)
(step ``_STEP`` in the largest component): CasADi's second derivatives of a ``'linear'``
interpolant are zero, including the cross term of the bilinear interpolation, so an exact
Jacobian of the Jacobian would miss e.g. ∂²Cl/∂α∂β. Along the line the bilinear tables are
quadratic, so the central difference of their Jacobian is exact inside a table cell.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from flightval.conventions import INPUT_NAMES, OUTPUT_NAMES, STATE_NAMES, WIND_NAMES
from flightval.linearize import Linearization, linearize_casadi
from flightval.models.parameters import CASADI_PARAMETERS
from flightval.trim import TrimResult

#: Step of the trim-shift central difference in its largest component [state / control unit].
_STEP = 1e-5

__all__ = ["LinearSensitivities", "linear_sensitivities", "linearize_at", "total_sensitivities"]


@dataclass(frozen=True)
class LinearSensitivities:
    """∂(A, B, C, D, Bw, Dw)/∂p_i at one trim and one parameter vector.

    Attributes
    ----------
    parameters : parameter names (``CASADI_PARAMETERS`` order), one per leading index
    p : the parameter vector they were evaluated at
    dA, dB, dC, dD, dBw, dDw : arrays (n_p, rows, cols); units: those of the matrix per unit
        of the parameter (per unit multiplier, or per fraction of cbar for ``xcg_shift``)
    states, inputs, outputs, wind_inputs : names of the rows and columns
    total : False: partial derivatives at the fixed trim; True: total derivatives including
        the trim shift (``total_sensitivities``)
    dx0, du0 : with ``total``, the trim shift dx0/dp (13, n_p) and du0/dp (4, n_p)
    """

    parameters: tuple[str, ...]
    p: np.ndarray
    dA: np.ndarray
    dB: np.ndarray
    dC: np.ndarray
    dD: np.ndarray
    dBw: np.ndarray
    dDw: np.ndarray
    states: tuple[str, ...] = STATE_NAMES
    inputs: tuple[str, ...] = INPUT_NAMES
    outputs: tuple[str, ...] = STATE_NAMES + OUTPUT_NAMES
    wind_inputs: tuple[str, ...] = WIND_NAMES
    total: bool = False
    dx0: np.ndarray | None = None
    du0: np.ndarray | None = None

    def index(self, name: str) -> int:
        """Leading index of a parameter (KeyError naming the allowed ones)."""
        if name not in self.parameters:
            raise KeyError(f"parameter {name!r}; allowed: {', '.join(self.parameters)}")
        return self.parameters.index(name)

    def shifted(self, lin: Linearization, delta: np.ndarray) -> Linearization:
        """``lin`` plus the first-order change Σ δ_i ∂(A, B, C, D, Bw, Dw)/∂p_i.

        Parameters
        ----------
        lin : the linearisation these sensitivities were taken at (same names)
        delta : parameter changes (n_p,) [parameter units]
        """
        d = np.asarray(delta, float)

        def add(base: np.ndarray, sens: np.ndarray) -> np.ndarray:
            return np.asarray(base, float) + np.tensordot(d, sens, axes=1)

        return replace(
            lin, A=add(lin.A, self.dA), B=add(lin.B, self.dB), C=add(lin.C, self.dC),
            D=add(lin.D, self.dD), Bw=add(lin.Bw, self.dBw), Dw=add(lin.Dw, self.dDw), modes=(),
        )  # fmt: skip


def _unvec(col_major: np.ndarray, rows: int, cols: int) -> np.ndarray:
    """(rows*cols, n_p) Jacobian of a column-major vec -> (n_p, rows, cols)."""
    j = np.asarray(col_major, float)
    return np.stack([j[:, k].reshape((rows, cols), order="F") for k in range(j.shape[1])])


def linear_sensitivities(model, trim: TrimResult, p=None) -> LinearSensitivities:
    """Exact ∂A/∂p_i, ∂B/∂p_i, ∂C/∂p_i, ∂D/∂p_i at a fixed trim (module docstring).

    Parameters
    ----------
    model : a ``CasadiF16`` (uses ``model.sensitivities``, built once per model)
    trim : the operating point (x0, u0, xcg); calm air
    p : parameter vector the derivatives are taken at (None: nominal)

    Returns
    -------
    LinearSensitivities
        C and D cover the 17 outputs of ``linearize_casadi`` (the 13 state rows of C are the
        identity, so their sensitivities are zero).
    """
    pv = model.p_nominal if p is None else np.asarray(p, float)
    n, m, nw = len(STATE_NAMES), len(INPUT_NAMES), len(WIND_NAMES)
    ny = len(OUTPUT_NAMES)
    out = model.sensitivities(trim.x, trim.u, np.zeros(nw), trim.condition.xcg, pv)
    d_a, d_b, d_bw, d_cy, d_dy, d_dyw = out
    n_p = pv.size
    d_c = np.concatenate([np.zeros((n_p, n, n)), _unvec(d_cy, ny, n)], axis=1)
    d_d = np.concatenate([np.zeros((n_p, n, m)), _unvec(d_dy, ny, m)], axis=1)
    d_dw = np.concatenate([np.zeros((n_p, n, nw)), _unvec(d_dyw, ny, nw)], axis=1)
    return LinearSensitivities(
        parameters=tuple(q.name for q in CASADI_PARAMETERS), p=pv.copy(),
        dA=_unvec(d_a, n, n), dB=_unvec(d_b, n, m), dC=d_c, dD=d_d, dBw=_unvec(d_bw, n, nw),
        dDw=d_dw,
    )  # fmt: skip


def linearize_at(model, trim: TrimResult, p) -> Linearization:
    """The exact linearisation A(p), B(p), C(p), D(p) at the same (x0, u0) with parameters p
    (not re-trimmed: the relinearisation of the parameter-box exact check); modes not named."""
    return linearize_casadi(model, trim, p=p, modes=False)


def total_sensitivities(model, trim: TrimResult, p=None) -> LinearSensitivities:
    """Total dA/dp_i .. dD/dp_i including the trim shift (module docstring).

    Parameters
    ----------
    model : a ``CasadiF16``
    trim : a converged trim of ``model`` at ``p`` (no control or alpha/beta bound active)
    p : parameter vector (None: nominal)

    Returns
    -------
    LinearSensitivities
        With ``total=True`` and the trim shift ``dx0``, ``du0``; the wind matrices' entries
        (dBw, dDw) are the partial ones.
    """
    part = linear_sensitivities(model, trim, p)
    dx0, du0 = model.trimmer().trim_derivatives(trim, part.p)
    calm, xcg = np.zeros(len(WIND_NAMES)), trim.condition.xcg
    n = len(STATE_NAMES)
    shift = {k: np.zeros_like(getattr(part, k)) for k in ("dA", "dB", "dC", "dD")}
    for i in range(part.p.size):
        size = max(np.max(np.abs(dx0[:, i])), np.max(np.abs(du0[:, i])))
        if size == 0.0:
            continue
        t = _STEP / size
        mats = []
        for sign in (1.0, -1.0):
            x, u = trim.x + sign * t * dx0[:, i], trim.u + sign * t * du0[:, i]
            a, b, _, cy, dy, _ = (np.asarray(v) for v in model.jacobians_p(x, u, calm, xcg, part.p))
            mats.append((a, b, cy, dy))
        (a1, b1, c1, d1), (a2, b2, c2, d2) = mats
        shift["dA"][i] = (a1 - a2) / (2 * t)
        shift["dB"][i] = (b1 - b2) / (2 * t)
        shift["dC"][i, n:] = (c1 - c2) / (2 * t)
        shift["dD"][i, n:] = (d1 - d2) / (2 * t)
    return replace(
        part,
        dA=part.dA + shift["dA"],
        dB=part.dB + shift["dB"],
        dC=part.dC + shift["dC"],
        dD=part.dD + shift["dD"],
        total=True,
        dx0=dx0,
        du0=du0,
    )
