"""Reduced-order compensators: partial-fraction reduction of an LQG compensator, loop re-checked.

The controller u = K(s) y (``flightval.design.lqg.lqg_controller``) is reduced by
``flightval.analysis.reduction.modal_reduction`` (keep chosen modes, neglected ones replaced by
their dc contribution, so K_r(0) = K(0)); the closed loop of the design plant with K_r is then
formed again (``flightval.lti.close_loop``) and its stability reported.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np

from flightval.analysis.reduction import modal_reduction
from flightval.analysis.sigma import as_state_space_data
from flightval.design.lqg import _matrices, lqg_controller
from flightval.lti import LinearSystem, close_loop, loop_transfer

__all__ = ["ReducedCompensator", "reduce_compensator", "reduce_design"]


@dataclass(frozen=True)
class ReducedCompensator:
    """A reduced compensator and the re-checked closed loop.

    Attributes
    ----------
    compensator : reduced K_r(s) from y to -u, the negative-feedback factor
        (:func:`flightval.lti.loop_transfer` of the reduced controller)
    full : the full-order compensator, same form
    kept_eigenvalues, neglected_eigenvalues : compensator modes (one per real mode or pair)
    closed_loop_A : closed loop of the plant with K_r, states [x; x_r]
    poles : its eigenvalues [1/s]; stable : all in the open left half plane
    """

    compensator: LinearSystem
    full: LinearSystem
    kept_eigenvalues: np.ndarray
    neglected_eigenvalues: np.ndarray
    closed_loop_A: np.ndarray
    poles: np.ndarray
    stable: bool

    def to_dict(self) -> dict:
        """Kept: state counts instead of the systems; tests/test_design_recipes.py calls it."""

        def cl(z):
            return {"real": np.real(z).tolist(), "imag": np.imag(z).tolist()}

        return {
            "n_states": int(self.compensator.A.shape[0]),
            "n_states_full": int(self.full.A.shape[0]),
            "kept_eigenvalues": cl(self.kept_eigenvalues),
            "neglected_eigenvalues": cl(self.neglected_eigenvalues),
            "poles": cl(self.poles),
            "stable": self.stable,
        }


def reduce_compensator(
    A, B, C, K, L, keep: Sequence[complex] | Callable[[complex], bool] | int, D=None
) -> ReducedCompensator:
    """Reduce the LQG compensator of (A, B, C; K, L) and re-check the closed loop.

    Parameters
    ----------
    A, B, C, D : design plant
    K, L : regulator and observer gains
    keep : eigenvalues to keep, a predicate λ → bool, or an int n: keep the n slowest modes
        (by |λ|; a complex pair counts once)
    """
    full = lqg_controller(A, B, C, K, L, D)
    if isinstance(keep, (int, np.integer)):
        ev = np.linalg.eigvals(full.A)
        modes = sorted({complex(round(e.real, 12), abs(round(e.imag, 12))) for e in ev}, key=abs)
        keep = modes[: int(keep)]
    red = modal_reduction(full, keep)
    r = as_state_space_data(red.system)
    comp = LinearSystem(r.A, r.B, r.C, r.D, (), full.inputs, full.outputs)
    plant = LinearSystem(*_matrices(A, B, C, D))
    cl = close_loop(plant, comp)
    acl = cl.A
    poles = cl.poles
    return ReducedCompensator(
        compensator=loop_transfer(plant, comp, "input")[0],
        full=loop_transfer(plant, full, "input")[0],
        kept_eigenvalues=red.kept_eigenvalues,
        neglected_eigenvalues=red.neglected_eigenvalues,
        closed_loop_A=acl,
        poles=poles,
        stable=bool(np.max(poles.real) < 0),
    )


def reduce_design(design, keep) -> ReducedCompensator:
    """Reduce the observer-based compensator of an LQG or LQG/LTR ``Design`` (see above)."""
    from flightval.errors import InputError

    if "L" not in design.gains or "K" not in design.gains:
        raise InputError(
            f"reduce_design: design {design.name!r} ({design.method}) has no observer; "
            "allowed: designs with gains K and L (lqg, lqg-ltr-*)"
        )
    p = design.plant
    return reduce_compensator(p.A, p.B, p.C, design.gains["K"], design.gains["L"], keep, p.D)
