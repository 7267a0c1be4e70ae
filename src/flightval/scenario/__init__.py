"""Scenario files: the key schema, strict validation with file:line errors, typed configuration.

A scenario is one TOML file that drives the whole chain. ``load_scenario`` reads and validates
it against ``SCHEMA`` (``schema``, ``schema_sim``; built from ``spec.Key`` and ``spec.Table``)
with ``validate``; the result, :class:`Scenario`, gives the validated data as nested dicts
(``sc["simulation"]["duration_s"]``) and as typed, frozen dataclasses (``sc.config``,
:class:`ScenarioConfig`, in ``config`` and ``sections``). ``markdown.schema_markdown`` writes the
README's key table.
"""

from flightval.scenario.choices import (
    MODELS,
    REQUIREMENT_GROUPS,
    SIM_BYTES_PER_SAMPLE,
    SIM_MEMORY_LIMIT_BYTES,
    CommandChannel,
    CommandKind,
    DiskMarginJudged,
    FlightPhase,
    GustLevel,
    GustOutput,
    ModelName,
    NodeTrims,
    NonsquareRule,
    ReportKind,
    RequirementGroup,
)
from flightval.scenario.config import (
    AircraftConfig,
    AutopilotConfig,
    BoundsConfig,
    CommandConfig,
    DesignConfig,
    EnvelopeConfig,
    LimitsConfig,
    OutputConfig,
    RequirementsConfig,
    ScenarioConfig,
    ScenarioInfo,
    ScheduleConfig,
    SimulationConfig,
)
from flightval.scenario.loader import Scenario, load_scenario
from flightval.scenario.markdown import schema_markdown
from flightval.scenario.schema import SCHEMA
from flightval.scenario.spec import Key, Table
from flightval.scenario.validate import locate_key

__all__ = [
    "MODELS",
    "REQUIREMENT_GROUPS",
    "SCHEMA",
    "SIM_BYTES_PER_SAMPLE",
    "SIM_MEMORY_LIMIT_BYTES",
    "AircraftConfig",
    "AutopilotConfig",
    "BoundsConfig",
    "CommandChannel",
    "CommandConfig",
    "CommandKind",
    "DesignConfig",
    "DiskMarginJudged",
    "EnvelopeConfig",
    "FlightPhase",
    "GustLevel",
    "GustOutput",
    "Key",
    "LimitsConfig",
    "ModelName",
    "NodeTrims",
    "NonsquareRule",
    "OutputConfig",
    "ReportKind",
    "RequirementGroup",
    "RequirementsConfig",
    "Scenario",
    "ScenarioConfig",
    "ScenarioInfo",
    "ScheduleConfig",
    "SimulationConfig",
    "Table",
    "load_scenario",
    "locate_key",
    "schema_markdown",
]
