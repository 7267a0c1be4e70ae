"""The verdict of one stated requirement: what was required, what was measured, by how much.

Every verdict flightval reports (``results.json``, ``--json``, the report) has this shape
(docs/requirements.md): ``name``, ``passed``, ``required``, ``measured``, ``unit``, ``margin``
(distance to the requirement in ``unit``, positive when met), ``requirement`` (one line: what,
where and the comparison), ``source`` (the standard, the book or the scenario) and ``severity``
(``fail``: a failed verdict fails the run; ``warn``: it is reported as WARN and does not).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from typing import Any, Literal

from flightval.serialize import finite_or_none
from flightval.serialize import to_jsonable as to_plain

__all__ = ["Comparison", "RequirementVerdict", "Severity", "judge"]

Severity = Literal["fail", "warn"]
#: How ``measured`` is compared with ``required``: ``">="`` (at least), ``"<="`` (at most).
Comparison = Literal[">=", "<="]


@dataclass(frozen=True)
class RequirementVerdict:
    """One requirement judged at one place.

    Attributes
    ----------
    name : str
        Verdict name, e.g. ``"margin_phase_input_elevator"`` or ``"fq_short_period_zeta"``.
    passed : bool
        Whether ``measured`` meets ``required`` (False when nothing could be measured).
    required : float
        The limit [unit].
    measured : float
        The measured value [unit] (nan when it could not be measured; ±inf allowed, e.g. an
        infinite gain margin).
    unit : str
        Unit of ``required``, ``measured`` and ``margin``.
    margin : float
        Distance to the requirement [unit], positive when met: ``measured - required`` for
        ``">="``, ``required - measured`` for ``"<="``.
    requirement : str
        One line: what, where, and the comparison.
    source : str
        Where the requirement comes from (standard and paragraph, book section, or the scenario
        key that set it).
    severity : {"fail", "warn"}
        ``fail``: a failed verdict fails the run; ``warn``: reported as WARN only.
    comparison : {">=", "<="}
        The comparison made.
    point, design, model : str
        Where it was judged (envelope point label, design name, model name; "" when not
        applicable).
    note : str
        Why a verdict only warns, how a quantity was identified, or why it could not be measured.
    details : dict
        Extra plain data (frequencies, the full margin set, ...).
    """

    name: str
    passed: bool
    required: float
    measured: float
    unit: str
    margin: float
    requirement: str
    source: str
    severity: Severity = "fail"
    comparison: Comparison = ">="
    point: str = ""
    design: str = ""
    model: str = ""
    note: str = ""
    details: dict[str, Any] = field(default_factory=dict)

    @property
    def status(self) -> Literal["PASS", "FAIL", "WARN"]:
        """``PASS`` when met, else ``FAIL`` or ``WARN`` by severity."""
        if self.passed:
            return "PASS"
        return "FAIL" if self.severity == "fail" else "WARN"

    @property
    def fails_run(self) -> bool:
        return not self.passed and self.severity == "fail"

    def at(self, *, point: str = "", design: str = "", model: str = "") -> RequirementVerdict:
        """The same verdict with its place filled in."""
        return replace(
            self,
            point=point or self.point,
            design=design or self.design,
            model=model or self.model,
        )

    def with_severity(self, severity: Severity, note: str = "") -> RequirementVerdict:
        return replace(self, severity=severity, note=note or self.note)

    def summary(self) -> str:
        """One line: status, name, where, measured against required, source."""
        where = " ".join(x for x in (self.design, self.point, self.model) if x)
        cmp = "<=" if self.comparison == "<=" else ">="
        return (
            f"{self.status} {self.name}"
            + (f" ({where})" if where else "")
            + f": measured {_num(self.measured)} {self.unit}, required {cmp} "
            f"{_num(self.required)} {self.unit} [{self.source}]"
            + (f"; {self.note}" if self.note else "")
        )

    def to_dict(self) -> dict[str, Any]:
        """Plain JSON data (non-finite numbers become None; ``measured_text`` keeps ±inf)."""
        out: dict[str, Any] = {
            "name": self.name,
            "passed": bool(self.passed),
            "status": self.status,
            "required": finite_or_none(self.required),
            "measured": finite_or_none(self.measured),
            "unit": self.unit,
            "margin": finite_or_none(self.margin),
            "requirement": self.requirement,
            "source": self.source,
            "severity": self.severity,
            "comparison": self.comparison,
        }
        if not math.isfinite(self.measured):
            out["measured_text"] = "nan" if math.isnan(self.measured) else f"{self.measured}"
        for key in ("point", "design", "model", "note"):
            if getattr(self, key):
                out[key] = getattr(self, key)
        if self.details:
            out["details"] = to_plain(self.details)
        return out


def _num(x: float) -> str:
    return f"{x:.4g}" if math.isfinite(x) else str(x)


def judge(
    name: str,
    measured: float,
    required: float,
    comparison: Comparison,
    unit: str,
    requirement: str,
    source: str,
    *,
    severity: Severity = "fail",
    note: str = "",
    details: dict[str, Any] | None = None,
) -> RequirementVerdict:
    """Compare ``measured`` with ``required`` and build the verdict.

    A nan measurement fails (nothing measured cannot meet a requirement); +inf meets ``">="``.

    Parameters
    ----------
    name, unit, requirement, source, severity, note, details
        As in :class:`RequirementVerdict`.
    measured, required : float
        Measured value and limit [unit].
    comparison : {">=", "<="}
        ``">="``: measured must be at least ``required``; ``"<="``: at most.
    """
    if comparison not in (">=", "<="):
        raise ValueError(f"comparison={comparison!r}; allowed: '>=', '<='")
    m, r = float(measured), float(required)
    if math.isnan(m):
        margin, passed = math.nan, False
    else:
        margin = m - r if comparison == ">=" else r - m
        passed = bool(margin >= 0.0)
    return RequirementVerdict(
        name=name,
        passed=passed,
        required=r,
        measured=m,
        unit=unit,
        margin=margin,
        requirement=requirement,
        source=source,
        severity=severity,
        comparison=comparison,
        note=note,
        details=dict(details or {}),
    )
