"""Stated requirements and their verdicts: stability margins (MIL-F-9490D), flying qualities
(MIL-F-8785C / MIL-HDBK-1797) and command response (docs/requirements.md)."""

from flightval.requirements.verdict import RequirementVerdict, judge

__all__ = ["RequirementVerdict", "judge"]
