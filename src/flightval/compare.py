"""Model-form comparison: CasADi Stevens & Lewis F-16 against JSBSim's F-16, point by point.

At one flight condition both models are trimmed and linearised. The report holds the trims
side by side (alpha, theta, elevator, throttle, with JSBSim minus CasADi), every mode of both
matched by name, and the multiplicative model-form uncertainty

    m(omega) = sigma_max((G_jsbsim(j omega) - G_casadi(j omega)) G_casadi(j omega)^-1)

(output multiplicative, docs/architecture.md "Sources of m(omega)"; Doyle & Stein 1981) for a square
input/output set. Default set: (elevator, aileron) -> (q, p), the pitch- and roll-rate inner
loops that the controllers close on the bare airframe; both have non-zero gain over the
default grid 0.1..100 rad/s, so G_casadi is invertible there. Any square choice of our input
names and output names common to both models can be passed.

Notes on what differs by construction: JSBSim's F-16 has its own mass model (xcg is not
applied to it), its own engine (F100 deck, quasi-static in its linearisation: no power state),
and its aileron also deflects the flaperons (drag and lift from aileron).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from flightval.conventions import RAD2DEG, STATE_INDEX
from flightval.errors import CheckFailed, InputError
from flightval.linearize import Linearization, Mode
from flightval.serialize import to_jsonable
from flightval.trim import FlightCondition, TrimResult

DEFAULT_INPUTS: tuple[str, ...] = ("elevator", "aileron")
DEFAULT_OUTPUTS: tuple[str, ...] = ("q", "p")
#: Default frequency grid [rad/s].
DEFAULT_OMEGA_RPS: np.ndarray = np.logspace(-1.0, 2.0, 121)

#: Trim quantities compared: (label, unit, getter from TrimResult).
_TRIM_ITEMS = (
    ("alpha", "deg", lambda t: t.x[STATE_INDEX["alpha"]] * RAD2DEG),
    ("theta", "deg", lambda t: t.x[STATE_INDEX["theta"]] * RAD2DEG),
    ("elevator", "deg", lambda t: t.u[1]),
    ("throttle", "fraction", lambda t: t.u[0]),
)


@dataclass(frozen=True)
class TrimRow:
    """One trim quantity of both models; difference = jsbsim - casadi [unit]."""

    name: str
    unit: str
    casadi: float
    jsbsim: float

    __json_extra__ = ("difference",)

    @property
    def difference(self) -> float:
        return self.jsbsim - self.casadi


@dataclass(frozen=True)
class ModeRow:
    """One named mode of both models (None where a model has no mode of that name).

    ``d_wn`` [rad/s] and ``d_zeta`` [-] are jsbsim - casadi, None when one side is missing.
    """

    name: str
    casadi: Mode | None
    jsbsim: Mode | None

    __json_extra__ = ("d_wn", "d_zeta")

    @property
    def d_wn(self) -> float | None:
        if self.casadi is None or self.jsbsim is None:
            return None
        return self.jsbsim.wn - self.casadi.wn

    @property
    def d_zeta(self) -> float | None:
        if self.casadi is None or self.jsbsim is None:
            return None
        return self.jsbsim.zeta - self.casadi.zeta


@dataclass(frozen=True)
class ModelComparison:
    """CasADi vs JSBSim at one flight condition.

    Attributes
    ----------
    condition : the flight condition
    casadi_trim, jsbsim_trim : both trims
    trim_rows : alpha [deg], theta [deg], elevator [deg], throttle [fraction] side by side
    modes : every mode name of either model, matched by name (and order within a name)
    inputs, outputs : the square set of m(omega)
    omega_rps : frequency grid [rad/s]
    m : multiplicative model-form bound m(omega) [-], shape like omega_rps
    notes : what differs by construction
    """

    condition: FlightCondition
    casadi_trim: TrimResult
    jsbsim_trim: TrimResult
    trim_rows: tuple[TrimRow, ...]
    modes: tuple[ModeRow, ...]
    inputs: tuple[str, ...]
    outputs: tuple[str, ...]
    omega_rps: np.ndarray
    m: np.ndarray
    notes: tuple[str, ...] = field(default_factory=tuple)

    @property
    def m_peak(self) -> float:
        """max m(omega) over the grid [-]."""
        return float(np.max(self.m))

    @property
    def omega_at_peak_rps(self) -> float:
        return float(self.omega_rps[int(np.argmax(self.m))])

    @property
    def omega_m_below_one_rps(self) -> float | None:
        """Highest grid frequency below which m(omega) < 1 holds from the low end, or None."""
        above = np.flatnonzero(self.m >= 1.0)
        if above.size == 0:
            return float(self.omega_rps[-1])
        return None if above[0] == 0 else float(self.omega_rps[above[0] - 1])

    def trim_row(self, name: str) -> TrimRow:
        for row in self.trim_rows:
            if row.name == name:
                return row
        raise KeyError(name)

    def to_dict(self) -> dict:
        """Not the fields: the frequency-domain part nests under ``model_form``, trims by model."""
        return {
            "condition": self.condition.to_dict(),
            "trims": {"casadi": self.casadi_trim.to_dict(), "jsbsim": self.jsbsim_trim.to_dict()},
            "trim_comparison": [to_jsonable(r) for r in self.trim_rows],
            "modes": [to_jsonable(r) for r in self.modes],
            "model_form": {
                "definition": "sigma_max((G_jsbsim - G_casadi) G_casadi^-1), output multiplicative",
                "inputs": list(self.inputs),
                "outputs": list(self.outputs),
                "omega_rps": [float(w) for w in self.omega_rps],
                "m": [float(v) for v in self.m],
                "m_peak": self.m_peak,
                "omega_at_peak_rps": self.omega_at_peak_rps,
                "omega_m_below_one_rps": self.omega_m_below_one_rps,
            },
            "notes": list(self.notes),
        }


def match_modes(casadi: Sequence[Mode], jsbsim: Sequence[Mode]) -> tuple[ModeRow, ...]:
    """Pair modes by name; several modes of one name pair in order of decreasing wn."""
    names: list[str] = []
    for m in (*casadi, *jsbsim):
        if m.name not in names:
            names.append(m.name)
    rows: list[ModeRow] = []
    for name in names:
        a = sorted((m for m in casadi if m.name == name), key=lambda m: -m.wn)
        b = sorted((m for m in jsbsim if m.name == name), key=lambda m: -m.wn)
        for k in range(max(len(a), len(b))):
            rows.append(ModeRow(name, a[k] if k < len(a) else None, b[k] if k < len(b) else None))
    return tuple(rows)


def _check_io(lin_c: Linearization, lin_j: Linearization, inputs, outputs) -> None:
    if len(inputs) != len(outputs) or not inputs:
        raise InputError(
            f"model-form set: {len(inputs)} inputs {list(inputs)} and {len(outputs)} outputs "
            f"{list(outputs)}; allowed: a square set (as many outputs as inputs)"
        )
    common_in = set(lin_c.inputs) & set(lin_j.inputs)
    common_out = set(lin_c.outputs) & set(lin_j.outputs)
    for kind, names, have in (("input", inputs, common_in), ("output", outputs, common_out)):
        bad = [n for n in names if n not in have]
        if bad:
            raise InputError(
                f"model-form {kind}(s) {bad}: not in both models; allowed: {sorted(have)}"
            )


def _models() -> tuple[Any, Any]:
    """Both models, built for this comparison (they own their files until collected)."""
    from flightval.models import get_model

    return get_model("casadi"), get_model("jsbsim")


def compare_models(
    condition: FlightCondition,
    inputs: Sequence[str] = DEFAULT_INPUTS,
    outputs: Sequence[str] = DEFAULT_OUTPUTS,
    omega_rps: Sequence[float] | np.ndarray | None = None,
    models: tuple | None = None,
) -> ModelComparison:
    """Trim and linearise both models at ``condition`` and compare them.

    Parameters
    ----------
    condition : the flight condition
    inputs, outputs : square set of our input and output names for m(omega)
    omega_rps : frequency grid [rad/s] (default 0.1..100, 121 points)
    models : (casadi_model, jsbsim_model) to reuse; built with ``get_model`` when None

    Raises
    ------
    CheckFailed
        When either model cannot trim; the message says which, ``result`` holds both trims.
    InputError
        For a non-square or unknown input/output set.
    """
    from flightval.analysis.model_form import model_form_error

    cas, jsb = models if models is not None else _models()
    t_c = cas.trim(condition)
    t_j = jsb.trim(condition)
    failed = [(n, t) for n, t in (("casadi", t_c), ("jsbsim", t_j)) if not t.converged]
    if failed:
        raise CheckFailed(
            "cannot compare: "
            + "; ".join(f"{n} cannot trim ({t.message or 'did not converge'})" for n, t in failed),
            result={
                "failed_models": [n for n, _ in failed],
                "trims": {"casadi": t_c.to_dict(), "jsbsim": t_j.to_dict()},
            },
        )
    lin_c = cas.linearize(t_c)
    lin_j = jsb.linearize(t_j)
    inputs, outputs = tuple(inputs), tuple(outputs)
    _check_io(lin_c, lin_j, inputs, outputs)
    w = DEFAULT_OMEGA_RPS if omega_rps is None else np.asarray(omega_rps, dtype=float).ravel()
    g_c = lin_c.select(inputs=inputs, outputs=outputs)
    g_j = lin_j.select(inputs=inputs, outputs=outputs)
    mf = model_form_error((g_c.A, g_c.B, g_c.C, g_c.D), (g_j.A, g_j.B, g_j.C, g_j.D), w, "raise")
    m = mf.m
    rows = tuple(TrimRow(n, unit, float(get(t_c)), float(get(t_j))) for n, unit, get in _TRIM_ITEMS)
    notes = (
        f"xcg={condition.xcg:g} applies to the CasADi model only; JSBSim's F-16 uses its own "
        "mass model",
        "JSBSim is linearised quasi-statically (FGLinearization): no power state, engine "
        "and actuators settled",
        "throttle: our scale (0.77 military, 1.0 maximum) for both; JSBSim's command is "
        "mapped piecewise linearly",
    )
    return ModelComparison(
        condition=condition,
        casadi_trim=t_c,
        jsbsim_trim=t_j,
        trim_rows=rows,
        modes=match_modes(lin_c.modes, lin_j.modes),
        inputs=inputs,
        outputs=outputs,
        omega_rps=w,
        m=np.asarray(m, dtype=float),
        notes=notes,
    )


@dataclass(frozen=True)
class GridEntry:
    """One envelope point of ``compare_grid``: the comparison, or why there is none."""

    condition: FlightCondition
    comparison: ModelComparison | None
    message: str = ""

    __json_extra__ = ("ok",)

    @property
    def ok(self) -> bool:
        """Whether the point was compared (both models trimmed and linearised)."""
        return self.comparison is not None


def compare_grid(
    vt_list: Sequence[float],
    alt_list: Sequence[float],
    xcg: float = 0.35,
    inputs: Sequence[str] = DEFAULT_INPUTS,
    outputs: Sequence[str] = DEFAULT_OUTPUTS,
    omega_rps: Sequence[float] | np.ndarray | None = None,
) -> tuple[GridEntry, ...]:
    """``compare_models`` over an envelope grid (altitude-major order), models built once.

    A point where a model cannot trim gives an entry with ``comparison=None`` and the reason.
    """
    models = _models()
    out: list[GridEntry] = []
    for alt in alt_list:
        for vt in vt_list:
            cond = FlightCondition(vt_fps=float(vt), alt_ft=float(alt), xcg=float(xcg))
            try:
                cmp_ = compare_models(cond, inputs, outputs, omega_rps, models=models)
            except CheckFailed as exc:
                out.append(GridEntry(cond, None, str(exc)))
            else:
                out.append(GridEntry(cond, cmp_))
    return tuple(out)


__all__ = [
    "DEFAULT_INPUTS",
    "DEFAULT_OMEGA_RPS",
    "DEFAULT_OUTPUTS",
    "GridEntry",
    "ModeRow",
    "ModelComparison",
    "TrimRow",
    "compare_grid",
    "compare_models",
    "match_modes",
]
