"""The results of a schedule check: nodes (:class:`PointDesign`), neighbour pairs
(:class:`PairCheck`) and the whole checked schedule (:class:`ScheduleResult`)."""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from flightval.analysis.verdict import BoundCheck
from flightval.schedule.gains import GainSchedule
from flightval.schedule.settings import ScheduleSettings

__all__ = ["PairCheck", "PointDesign", "ScheduleResult"]


@dataclass(frozen=True)
class PointDesign:
    """One envelope node: designed or not, and why.

    Attributes
    ----------
    vt_fps, alt_ft : the node [ft/s], [ft]
    ok : trimmed, linearised and designed with a stable nominal loop
    message : why not, or ''
    gains : scheduled gains by name
    nominal_max_real : largest real part of the nominal closed-loop eigenvalues [1/s]
    nominal_disk_margin : disk margin α of the nominal loop at the plant input [-]
    alpha_deg, throttle, elevator_deg : trim values (NaN when not trimmed)
    model_form : CasADi-vs-JSBSim result (plain data) or None when not asked
    round : refinement round that added the node (0: initial grid)
    """

    vt_fps: float
    alt_ft: float
    ok: bool
    message: str
    gains: dict[str, float]
    nominal_max_real: float
    nominal_disk_margin: float
    alpha_deg: float
    throttle: float
    elevator_deg: float
    model_form: dict | None = None
    round: int = 0

    @property
    def model_form_passed(self) -> bool | None:
        """None when not checked (not asked or JSBSim did not trim), else the verdict."""
        mf = self.model_form
        if not mf or not mf.get("trimmed") or "check" not in mf:
            return None
        if mf["kind"] != "multiplicative" and mf.get("nonsquare_rule", "exact") == "exact":
            return bool(mf["exact"]["stable"])
        return bool(mf["check"]["passed"] and mf["exact"]["stable"])

    def to_dict(self) -> dict:
        """Kept: model_form without its curves, with its verdict; tests call it."""
        mf = None
        if self.model_form is not None:
            mf = {k: v for k, v in self.model_form.items() if k not in ("m", "sigma_Q")}
            if "exact" in mf:
                mf["exact"] = {k: v for k, v in mf["exact"].items() if k != "eigenvalues"}
            mf["passed"] = self.model_form_passed
        return {
            "vt_fps": self.vt_fps,
            "alt_ft": self.alt_ft,
            "ok": self.ok,
            "message": self.message,
            "gains": dict(self.gains),
            "nominal_max_real": self.nominal_max_real,
            "nominal_disk_margin": self.nominal_disk_margin,
            "alpha_deg": self.alpha_deg,
            "throttle": self.throttle,
            "elevator_deg": self.elevator_deg,
            "model_form": mf,
            "round": self.round,
        }


@dataclass(frozen=True)
class PairCheck:
    """Controller of node i checked against neighbour j.

    Attributes
    ----------
    i, j : nodes (vt_fps, alt_ft)
    axis : 'vt' or 'alt' (the axis along which they are neighbours)
    kind : 'multiplicative' (σ_max(T_i) < 1/m_ij) or 'additive' (fallback, non-square/singular)
    note : why the fallback was used, or ''
    first_order, exact : σ-bound verdicts (``flightval.analysis.verdict.BoundCheck``) with ΔG
        to first order and exact
    segment_first_order, segment_exact : the segment test ρ(T_i Δ) < 1 for the same ΔG
        (:func:`flightval.schedule.check.segment_checks`; None for the additive kind)
    neighbour, midpoint : exact checks {'stable', 'max_real', 'disk_margin', 'gain_margin_db',
        'phase_margin_deg'}; midpoint None when it could not be trimmed
    passed : the verdict (exact checks stable, and for the multiplicative kind both bounds)
    omega_rps, sigma_q, m_first_order, m_exact : curves for the plots (not in to_dict)
    """

    i: tuple[float, float]
    j: tuple[float, float]
    axis: str
    kind: str
    note: str
    first_order: BoundCheck
    exact: BoundCheck
    neighbour: dict
    midpoint: dict | None
    midpoint_message: str
    passed: bool
    omega_rps: np.ndarray = field(repr=False, default_factory=lambda: np.zeros(0))
    sigma_q: np.ndarray = field(repr=False, default_factory=lambda: np.zeros(0))
    m_first_order: np.ndarray = field(repr=False, default_factory=lambda: np.zeros(0))
    m_exact: np.ndarray = field(repr=False, default_factory=lambda: np.zeros(0))
    segment_first_order: BoundCheck | None = None
    segment_exact: BoundCheck | None = None

    @property
    def sigma_margin_db(self) -> float:
        """The smaller of the first-order and exact-ΔG σ-bound margins [dB]."""
        return min(self.first_order.worst_margin_db, self.exact.worst_margin_db)

    @property
    def segment_margin_db(self) -> float:
        """The smaller of the first-order and exact-ΔG segment-test margins, -20 log10 ρ [dB]
        (-inf when not computed)."""
        if self.segment_first_order is None or self.segment_exact is None:
            return -math.inf
        return min(self.segment_first_order.worst_margin_db, self.segment_exact.worst_margin_db)

    @property
    def worst_margin_db(self) -> float:
        """Margin of the pair's bound [dB]: the better of the two sufficient conditions (σ
        bound, segment test), each taken at its worse ΔG (first order or exact)."""
        return max(self.sigma_margin_db, self.segment_margin_db)

    def to_dict(self) -> dict:
        """Kept: nodes as {vt_fps, alt_ft}, curves left out, worst margin added."""

        def strip(d):
            return None if d is None else {k: v for k, v in d.items() if k != "eigenvalues"}

        return {
            "i": {"vt_fps": self.i[0], "alt_ft": self.i[1]},
            "j": {"vt_fps": self.j[0], "alt_ft": self.j[1]},
            "axis": self.axis,
            "kind": self.kind,
            "note": self.note,
            "first_order": self.first_order.to_dict(),
            "exact": self.exact.to_dict(),
            "segment_first_order": (
                None if self.segment_first_order is None else self.segment_first_order.to_dict()
            ),
            "segment_exact": None if self.segment_exact is None else self.segment_exact.to_dict(),
            "sigma_margin_db": self.sigma_margin_db,
            "segment_margin_db": self.segment_margin_db,
            "neighbour": strip(self.neighbour),
            "midpoint": strip(self.midpoint),
            "midpoint_message": self.midpoint_message,
            "passed": self.passed,
            "worst_margin_db": self.worst_margin_db,
        }


@dataclass(frozen=True)
class ScheduleResult:
    """A checked gain schedule.

    Attributes
    ----------
    settings : what was asked
    schedule : the gain table over the final grid
    points : every node of the final grid (designed or not)
    pairs : every checked neighbour pair, both directions
    rounds : refinement rounds run
    unresolved : failing cells that refinement could not fix (min spacing reached), as text
    passed : every pair check (and model-form check, when asked) passed (an estimator recipe,
        with no loop to check, passes with a note)
    plots : files written
    note : why nothing was checked, or ''
    nodes : the node results of the final grid (``flightval.schedule.points.NodeResult``, VT-major),
        with their linearisations and designs
    """

    settings: ScheduleSettings
    schedule: GainSchedule
    points: tuple[PointDesign, ...]
    pairs: tuple[PairCheck, ...]
    rounds: int
    unresolved: tuple[str, ...]
    passed: bool
    plots: tuple[str, ...] = ()
    note: str = ""
    nodes: tuple[Any, ...] = ()

    @property
    def failed_pairs(self) -> tuple[PairCheck, ...]:
        return tuple(p for p in self.pairs if not p.passed)

    def worst_pairs(self, n: int = 3) -> tuple[PairCheck, ...]:
        """The n pairs with the smallest bound margin."""
        return tuple(sorted(self.pairs, key=lambda p: p.worst_margin_db)[:n])

    def to_dict(self) -> dict:
        """Kept: counts and grids derived from the fields; pipeline, cli and tests call it."""
        return {
            "recipe": self.settings.recipe,
            "name": self.settings.label,
            "xcg": self.settings.xcg,
            "passed": self.passed,
            "settings": self.settings.to_dict(),
            "grid": {
                "vt_fps": self.schedule.vt_fps.tolist(),
                "alt_ft": self.schedule.alt_ft.tolist(),
            },
            "rounds": self.rounds,
            "unresolved": list(self.unresolved),
            "note": self.note,
            "n_points": len(self.points),
            "n_points_designed": sum(p.ok for p in self.points),
            "n_pairs": len(self.pairs),
            "n_pairs_failed": len(self.failed_pairs),
            "points": [p.to_dict() for p in self.points],
            "pairs": [p.to_dict() for p in self.pairs],
            "schedule": self.schedule.to_dict(),
            "plots": list(self.plots),
        }
