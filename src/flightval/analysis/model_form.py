"""The model-form error: one model's linear plant about another's, m(ω) (docs/architecture.md,
"Sources of m(ω)": the difference of the CasADi and JSBSim linearisations at one point).

One function for the three callers (``flightval.compare``, ``flightval.checks``,
``flightval.schedule.check``). For a square plant with G_ref regular on the grid every caller
uses the output multiplicative form m(ω) = σ_max((G_other - G_ref) G_ref^-1) (Doyle & Stein,
IEEE TAC 26(1), 1981); a square G_ref singular on the grid raises ``SingularPlantError`` for
every caller. For a non-square plant that form does not exist and the callers differ, by the
``nonsquare`` rule:

* ``'raise'`` — ``flightval.compare``: the comparison is asked for a square input/output set;
  anything else is an input error (raised).
* ``'skip'`` — ``flightval.checks``: no model-form bound (m is None); the exact check (JSBSim's
  plant closed by the controller must be stable) decides, as the scenario's verdicts say.
* ``'additive'`` — ``flightval.schedule.check``: the additive small-gain form
  m(ω) = σ_max(G_other - G_ref) is reported (tested against σ_max(K S)) so that every schedule
  node has a bound to plot (Zhou, Doyle & Glover, *Robust and Optimal Control*, 1996, ch. 9).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Literal

import numpy as np

from flightval.analysis.sigma import as_state_space_data, freqresp, singular_values
from flightval.analysis.uncertainty import output_multiplicative

__all__ = ["ModelFormError", "NonSquareRule", "model_form_error"]

NonSquareRule = Literal["raise", "skip", "additive"]


@dataclass(frozen=True)
class ModelFormError:
    """m(ω) of one plant about another.

    Attributes
    ----------
    omega_rps : frequencies [rad/s]
    kind : 'multiplicative' (σ_max(ΔG G_ref^-1) [-]), 'additive' (σ_max(ΔG), plant units) or
        'none' (no bound: non-square plant under the 'skip' rule)
    m : the bound m(ω), or None for kind 'none'
    delta_g : ΔG(jω) = G_other(jω) - G_ref(jω), shape (n, p, m)
    note : why the multiplicative form was not used ('' when it was)
    """

    omega_rps: np.ndarray
    kind: Literal["multiplicative", "additive", "none"]
    m: np.ndarray | None
    delta_g: np.ndarray
    note: str = ""


def model_form_error(
    g_ref: Any, g_other: Any, omega_rps: Any, nonsquare: NonSquareRule = "raise"
) -> ModelFormError:
    """m(ω) of ``g_other`` about ``g_ref`` (same inputs and outputs), by the ``nonsquare`` rule.

    ΔG = G_other - G_ref (both evaluated by ``flightval.analysis.sigma.freqresp``);
    multiplicative m = σ_max(ΔG G_ref^-1), additive m = σ_max(ΔG).

    Parameters
    ----------
    g_ref, g_other : systems (``LinearSystem``, (A, B, C, D), ``control.StateSpace``)
    omega_rps : frequency grid [rad/s]
    nonsquare : rule where the multiplicative form does not exist (module docstring)

    Raises
    ------
    SingularPlantError (an InputError)
        A square G_ref singular on the grid; a non-square one under 'raise'.
    """
    w = np.atleast_1d(np.asarray(omega_rps, dtype=float)).ravel()
    g0 = freqresp(as_state_space_data(g_ref), w)
    dg = freqresp(as_state_space_data(g_other), w) - g0
    p, m = g0.shape[1:]
    if p == m or nonsquare == "raise":  # output_multiplicative raises when non-square/singular
        mult = singular_values(output_multiplicative(g0, dg, w))[:, 0]
        return ModelFormError(w, "multiplicative", mult, dg)
    note = (
        f"plant is non-square ({p} measurements x {m} commands): no output "
        "multiplicative form; additive bound reported"
    )
    if nonsquare == "skip":
        return ModelFormError(w, "none", None, dg, note)
    return ModelFormError(w, "additive", singular_values(dg)[:, 0], dg, note)
