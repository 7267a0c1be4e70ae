"""Typed scenario configuration: the validated data as frozen dataclasses.

:class:`ScenarioConfig` mirrors ``SCHEMA`` table by table (the section classes are in
``flightval.scenario.sections``). It is built *after* validation from the validated plain data,
which already has every default filled in, so the defaults live in ``SCHEMA`` alone; building
fails loudly when a table's keys and its dataclass's fields differ. ``to_dict`` gives the
validated plain data back, equal to what the scenario file validated to.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from dataclasses import dataclass
from types import MappingProxyType
from typing import Any, TypeVar, get_args, get_origin, get_type_hints

from flightval.scenario.schema_uncertainty import UncertaintyConfig
from flightval.scenario.sections import (
    AircraftConfig,
    AutopilotConfig,
    BoundsConfig,
    CommandConfig,
    DesignConfig,
    EnvelopeConfig,
    LimitsConfig,
    OutputConfig,
    RequirementsConfig,
    ScenarioInfo,
    ScheduleConfig,
    SimulationConfig,
)
from flightval.scenario.worst_case import WorstCaseConfig

__all__ = [
    "AircraftConfig",
    "AutopilotConfig",
    "BoundsConfig",
    "CommandConfig",
    "DesignConfig",
    "EnvelopeConfig",
    "LimitsConfig",
    "OutputConfig",
    "RequirementsConfig",
    "ScenarioConfig",
    "ScenarioInfo",
    "ScheduleConfig",
    "SimulationConfig",
    "UncertaintyConfig",
    "WorstCaseConfig",
    "to_plain",
]

_T = TypeVar("_T")


@dataclass(frozen=True)
class ScenarioConfig:
    """A validated scenario as typed, frozen data (``Scenario.config``).

    Attributes
    ----------
    scenario : ``[scenario]``
    aircraft : ``[aircraft]``
    envelope : ``[envelope]``
    design : the ``[[design]]`` entries, in file order
    bounds : ``[bounds]``
    requirements : ``[requirements]``
    schedule : ``[schedule]``
    simulation : ``[simulation]`` with its ``[[simulation.command]]`` entries
    output : ``[output]``
    worst_case : ``[worst_case]`` (the worst-case search, ``flightval worst-case``)
    uncertainty : ``[uncertainty]`` (parameter dispersions, docs/uncertainty.md)
    """

    scenario: ScenarioInfo
    aircraft: AircraftConfig
    envelope: EnvelopeConfig
    design: tuple[DesignConfig, ...]
    bounds: BoundsConfig
    requirements: RequirementsConfig
    schedule: ScheduleConfig
    simulation: SimulationConfig
    output: OutputConfig
    worst_case: WorstCaseConfig
    uncertainty: UncertaintyConfig

    @classmethod
    def from_validated(cls, data: Mapping[str, Any]) -> ScenarioConfig:
        """Build from validated scenario data (``flightval.scenario.load_scenario``).

        Parameters
        ----------
        data : the nested plain data of a validated scenario, every key present

        Raises
        ------
        ValueError
            When a table's keys are not exactly its dataclass's fields (the schema and the
            dataclasses disagree: a programming error, not bad input).
        """
        return _build(cls, data, "")

    def to_dict(self) -> dict[str, Any]:
        """The validated plain data again: tables as dicts, arrays as lists, values unchanged.

        Written over the dataclass fields rather than with ``dataclasses.asdict`` (which
        deep-copies the read-only ``params`` mappings and cannot) or
        ``flightval.serialize.to_jsonable`` (which would turn a non-finite recipe parameter
        into ``None``): the result equals the validated data exactly.
        """
        plain = to_plain(self)
        assert isinstance(plain, dict)
        return plain

    def __reduce__(self) -> tuple[Any, tuple[dict[str, Any]]]:
        # Pickled (and deep-copied) as its plain data: mapping proxies do not pickle.
        return (ScenarioConfig.from_validated, (self.to_dict(),))


def _field_names(cls: type) -> tuple[str, ...]:
    return tuple(f.name for f in dataclasses.fields(cls))


def _build(cls: type[_T], data: Mapping[str, Any], where: str) -> _T:
    """A dataclass from a validated table, converting each value by its field's type."""
    names = _field_names(cls)
    if set(data) != set(names):
        raise ValueError(
            f"scenario table '{where or '<top>'}': keys {sorted(data)} are not the fields "
            f"{sorted(names)} of {cls.__name__}"
        )
    hints = get_type_hints(cls)
    prefix = f"{where}." if where else ""
    return cls(**{n: _convert(hints[n], data[n], f"{prefix}{n}") for n in names})


def _convert(hint: Any, value: Any, where: str) -> Any:
    """One validated value as its field type: tables as dataclasses, arrays as tuples, free
    tables as read-only mappings; scalars (already checked) as they are."""
    if isinstance(hint, type) and dataclasses.is_dataclass(hint):
        return _build(hint, value, where)
    origin = get_origin(hint)
    if origin is tuple:
        item = get_args(hint)[0]  # tuple[X, ...]
        return tuple(_convert(item, v, f"{where}[{i}]") for i, v in enumerate(value))
    if origin is Mapping:
        return _freeze(value)
    return value


def _freeze(value: Any) -> Any:
    """Free TOML data made read-only: tables as mapping proxies, arrays as tuples."""
    if isinstance(value, Mapping):
        return MappingProxyType({k: _freeze(v) for k, v in value.items()})
    if isinstance(value, list):
        return tuple(_freeze(v) for v in value)
    return value


def to_plain(value: Any) -> Any:
    """Typed configuration back as plain data: dataclasses and mappings as dicts, tuples as
    lists, other values unchanged (e.g. a read-only ``DesignConfig.params`` as the dict it was
    validated as; plain data pickles, mapping proxies do not)."""
    if dataclasses.is_dataclass(value) and not isinstance(value, type):
        return {f.name: to_plain(getattr(value, f.name)) for f in dataclasses.fields(value)}
    if isinstance(value, Mapping):
        return {k: to_plain(v) for k, v in value.items()}
    if isinstance(value, (tuple, list)):
        return [to_plain(v) for v in value]
    return value
