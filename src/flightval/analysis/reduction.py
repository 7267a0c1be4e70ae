"""Model reduction by partial fractions (modal truncation with a dc-matching D matrix).

G(s) = Σ_i R_i/(s - λ_i) + D with residues R_i = c̃_i b̃_iᵀ (c̃ = CV, b̃ = V^-1 B). Keeping a set
of modes and replacing the others by their dc value gives D_r = D - Σ_neglected R_i/λ_i, so
G_r(0) = G(0) (docs/architecture.md, "Sources of m(ω)"). Complex pairs are kept in real
arithmetic through the block change of basis [Re v, Im v], in which the pair's block is
[[σ, ω], [-ω, σ]].
The multiplicative error of using G_r as the design model is M = (G - G_r) G_r^-1.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from flightval.analysis.sigma import as_state_space_data
from flightval.analysis.uncertainty import multiplicative_from_models
from flightval.errors import InputError
from flightval.lti import LinearSystem
from flightval.serialize import to_jsonable as to_plain

__all__ = ["ReducedModel", "modal_form", "modal_reduction"]


def modal_form(sys: Any) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Real block-diagonal modal form.

    Returns
    -------
    eigenvalues : ndarray complex (k,)
        One entry per block: real eigenvalues, and the one with positive imaginary part of each
        complex pair.
    A_m, B_m, C_m : ndarray
        Real matrices in the modal basis (1x1 and 2x2 diagonal blocks).
    blocks : ndarray int (k, 2)
        [start, size] of each block in the modal state.

    Raises
    ------
    InputError
        When A is defective (eigenvector matrix numerically singular).
    """
    ss = as_state_space_data(sys)
    lam, v = np.linalg.eig(ss.A)
    if not np.isfinite(np.linalg.cond(v)) or np.linalg.cond(v) > 1e10:
        raise InputError(
            "modal reduction: A is defective (repeated eigenvalues without a full set of "
            "eigenvectors); partial fractions need a diagonalisable A"
        )
    cols: list[np.ndarray] = []
    eigs: list[complex] = []
    blocks: list[tuple[int, int]] = []
    used = np.zeros(lam.size, bool)
    tol = 1e-9 * max(1.0, float(np.abs(lam).max()))
    order = np.argsort(np.abs(lam), kind="stable")
    for i in order:
        if used[i]:
            continue
        li = lam[i]
        if abs(li.imag) <= tol:
            used[i] = True
            vr = v[:, i].real
            cols.append(vr / np.linalg.norm(vr))
            eigs.append(complex(li.real, 0.0))
            blocks.append((len(cols) - 1, 1))
        else:
            cand = np.flatnonzero(~used & (np.abs(lam - np.conj(li)) <= 1e3 * tol + 1e-12))
            cand = cand[cand != i]
            if cand.size == 0:
                raise InputError("modal reduction: complex eigenvalue without its conjugate")
            j = cand[np.argmin(np.abs(lam[cand] - np.conj(li)))]
            used[i] = used[j] = True
            vi = v[:, i] if li.imag > 0 else v[:, j]
            cols.extend([vi.real, vi.imag])
            eigs.append(li if li.imag > 0 else lam[j])
            blocks.append((len(cols) - 2, 2))
    t = np.column_stack(cols)
    ti = np.linalg.inv(t)
    am = ti @ ss.A @ t
    # Zero the rounding outside the diagonal blocks so the form is exactly block diagonal.
    mask = np.zeros_like(am, dtype=bool)
    for s0, k in blocks:
        mask[s0 : s0 + k, s0 : s0 + k] = True
    am = np.where(mask, am, 0.0)
    return np.asarray(eigs), am, ti @ ss.B, ss.C @ t, np.asarray(blocks, dtype=int)


@dataclass(frozen=True)
class ReducedModel:
    """Reduced-order model from partial fractions.

    Attributes
    ----------
    system : LinearSystem
        Reduced model G_r (real, block-diagonal A; the full system's input and output names,
        states ``mode0, mode1, ...`` in the order of the kept blocks).
    kept_eigenvalues, neglected_eigenvalues : ndarray complex
        One entry per real eigenvalue or complex pair (positive imaginary part).
    D : ndarray
        D_r = D - Σ_neglected R_i/λ_i (dc gain kept).
    """

    system: LinearSystem
    kept_eigenvalues: np.ndarray
    neglected_eigenvalues: np.ndarray
    D: np.ndarray

    def multiplicative_error(self, full: Any, omega_rps: Any) -> np.ndarray:
        """m(ω) = σ_max((G - G_r) G_r^-1): the full model as a perturbation of G_r."""
        return multiplicative_from_models(self.system, full, omega_rps)

    def to_dict(self) -> dict:
        """Kept: state count and eigenvalue pairs, not the system; checks.py and tests call it."""

        def cl(z: np.ndarray) -> list:
            return [[float(x.real), float(x.imag)] for x in z]

        return to_plain(
            {
                "n_states": int(self.system.nstates),
                "kept_eigenvalues": cl(self.kept_eigenvalues),
                "neglected_eigenvalues": cl(self.neglected_eigenvalues),
                "D": self.D,
            }
        )


def modal_reduction(
    sys: Any,
    keep: Sequence[complex] | Callable[[complex], bool],
) -> ReducedModel:
    """Keep chosen modes of a system; the neglected ones contribute their dc gain to D.

    Parameters
    ----------
    sys : control.StateSpace or (A, B, C, D), diagonalisable A
    keep : sequence of eigenvalues, or predicate λ → bool
        Modes to keep. A complex eigenvalue keeps its conjugate pair. Listed eigenvalues are
        matched to A's within 1e-6 relative.

    Returns
    -------
    ReducedModel

    Raises
    ------
    InputError
        A listed eigenvalue is not an eigenvalue of A, a neglected mode is at the origin (its
        dc gain is infinite), or A is defective.
    """
    ss = as_state_space_data(sys)
    eigs, am, bm, cm, blocks = modal_form(ss)
    if callable(keep):
        kept = np.array([bool(keep(complex(e))) for e in eigs])
    else:
        kept = np.zeros(eigs.size, bool)
        for z in np.atleast_1d(np.asarray(keep, dtype=complex)):
            zz = complex(z.real, abs(z.imag))
            dist = np.abs(eigs - zz)
            k = int(np.argmin(dist))
            if dist[k] > 1e-6 * max(1.0, abs(zz)):
                raise InputError(
                    f"modal reduction: keep eigenvalue {z} is not an eigenvalue of A; "
                    f"eigenvalues are {', '.join(f'{e:.6g}' for e in eigs)}"
                )
            kept[k] = True
    idx_keep: list[int] = []
    idx_drop: list[int] = []
    for (s0, k), flag in zip(blocks, kept, strict=True):
        (idx_keep if flag else idx_drop).extend(range(s0, s0 + k))
    d = ss.D.copy()
    if idx_drop:
        an = am[np.ix_(idx_drop, idx_drop)]
        if np.any(np.abs(eigs[~kept]) <= 1e-12 * max(1.0, float(np.abs(eigs).max()))):
            raise InputError("modal reduction: a neglected mode is at the origin (pole at s=0)")
        # Σ_neglected -R_i/λ_i = -C_n A_n^-1 B_n
        d = d - cm[:, idx_drop] @ np.linalg.solve(an, bm[idx_drop, :])
    ik = np.asarray(idx_keep, dtype=int)
    red = LinearSystem(
        am[np.ix_(ik, ik)] if ik.size else np.zeros((0, 0)),
        bm[ik, :] if ik.size else np.zeros((0, ss.ninputs)),
        cm[:, ik] if ik.size else np.zeros((ss.noutputs, 0)),
        d,
        tuple(f"mode{i}" for i in range(ik.size)),
        ss.inputs,
        ss.outputs,
    )
    return ReducedModel(red, eigs[kept], eigs[~kept], d)
