"""The scenario's ``[requirements]`` table as typed settings, and which verdicts fail a run.

Every verdict belongs to one group (``group_of``); ``requirements.fail_on`` lists the groups
whose failures fail the run, the others are reported as WARN. Closed-loop stability always
fails. Verdicts judged on a model not in ``requirements.judged_models`` (by default JSBSim's
plant, which the designs were not made on) warn as well, except the limits of a transition
flight (group ``transition``: nonlinear flights, judged on every model flown).
docs/requirements.md lists the names.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, replace
from typing import Any, Literal

from flightval.requirements.verdict import RequirementVerdict

__all__ = ["RequirementSettings", "apply_policy", "group_of"]

Category = Literal["A", "B", "C"]


@dataclass(frozen=True)
class RequirementSettings:
    """The ``[requirements]`` table (defaults: MIL-F-9490D margins, MIL-F-8785C Class IV
    Category A Level 1; see the scenario schema for each key's unit)."""

    gain_margin_db: float = 6.0
    phase_margin_deg: float = 45.0
    margin_bands: bool = False
    structural_mode_hz: float = 0.0
    disk_margin_alpha: float = 0.667
    disk_margin_judged: Literal["loop_independent", "full_complex"] = "loop_independent"
    flight_phase: Category = "A"
    combat: bool = False
    level: int = 1
    rise_time_max_s: float = 1.5
    overshoot_max_pct: float = 30.0
    settling_time_max_s: float = 5.0
    steady_state_error_max: float = 0.05
    gust_rms_alpha_max_rad: float = 0.0
    gust_rms_q_max_rps: float = 0.0
    gust_rms_nz_max_g: float = 0.0
    surface_position_max_frac: float = 1.0
    surface_rate_max_frac: float = 1.0
    monte_carlo_p_exceed_max: float = 0.0
    fail_on: tuple[str, ...] = ("bounds", "margins", "disk_margins", "fq_level", "schedule")
    judged_models: tuple[str, ...] = ("casadi",)
    model_form_required: bool = False

    @classmethod
    def from_tables(
        cls, requirements: Mapping[str, Any] | None = None, bounds: Mapping[str, Any] | None = None
    ) -> RequirementSettings:
        """From a scenario's ``[requirements]`` (and ``[bounds]`` for model_form_required).

        Raises
        ------
        InputError
            For a key the ``[requirements]`` table does not have.
        """
        from flightval.errors import InputError
        from flightval.scenario import SCHEMA

        spec = SCHEMA.keys["requirements"].keys  # type: ignore[union-attr]
        given = dict(requirements or {})
        unknown = sorted(set(given) - set(spec))
        if unknown:
            raise InputError(f"requirements {unknown}: unknown; allowed: {', '.join(spec)}")
        values = {k: given.get(k, f.default) for k, f in spec.items()}  # type: ignore[union-attr]
        values["fail_on"] = tuple(values["fail_on"])
        values["judged_models"] = tuple(values["judged_models"])
        values["model_form_required"] = bool((bounds or {}).get("model_form_required", False))
        return cls(**values)


_GROUP_PREFIXES = (
    ("closed_loop_stability", "stability"),
    ("model_form", "model_form"),
    ("margin_", "margins"),
    ("disk_margin_", "disk_margins"),
    ("fq_level", "fq_level"),
    ("fq_", "flying_qualities"),
    ("command_", "command_response"),
    ("gust_response_", "gust_response"),
    ("schedule_", "schedule"),
    ("transition_", "transition"),
    ("monte_carlo_", "monte_carlo"),
)


def group_of(name: str) -> str:
    """The requirement group of a verdict name (frequency-domain bounds are ``bounds``)."""
    for prefix, group in _GROUP_PREFIXES:
        if name.startswith(prefix):
            return group
    return "bounds"


def apply_policy(v: RequirementVerdict, settings: RequirementSettings) -> RequirementVerdict:
    """Set the severity of a verdict from the scenario's policy, saying why it only warns."""
    group = group_of(v.name)
    if group == "stability":
        fails = v.model in ("", *settings.judged_models)
    elif group == "model_form":
        fails = settings.model_form_required or "model_form" in settings.fail_on
    elif group in ("transition", "monte_carlo"):  # nonlinear flights: every model flown
        fails = group in settings.fail_on
    else:
        fails = group in settings.fail_on and v.model in ("", *settings.judged_models)
    if fails:
        return replace(v, severity="fail")
    if group in settings.fail_on or group == "stability":
        why = (
            f"warns: judged on the {v.model} plant; requirements.judged_models = "
            f"{list(settings.judged_models)}"
        )
    elif group == "model_form":
        why = "warns: bounds.model_form_required = false"
    else:
        why = f"warns: group {group!r} is not in requirements.fail_on"
    note = f"{v.note}; {why}" if v.note else why
    return replace(v, severity="warn", note=note)
