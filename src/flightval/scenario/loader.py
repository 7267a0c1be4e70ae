"""Scenario files: strict TOML validation with file:line errors, defaults filled in.

A scenario is one TOML file that drives the whole chain (see ``flightval.scenario.schema`` and
the README for every key, its unit and its default). Validation happens before any work
starts: an unknown key, a wrong type, a value out of range or a missing required key raises
:class:`flightval.errors.InputError` whose one-line message names the file, the line, the dotted
key, what was given and what is allowed.
"""

from __future__ import annotations

import json
import re
import tomllib
from collections.abc import Mapping
from dataclasses import dataclass
from functools import cached_property
from pathlib import Path
from typing import Any

from flightval.errors import InputError
from flightval.scenario.config import ScenarioConfig
from flightval.scenario.schema import SCHEMA
from flightval.scenario.validate import fail, locate_key, overridden, set_dotted, validate_table


@dataclass(frozen=True)
class Scenario:
    """A validated scenario: every key present (defaults filled in).

    ``sc["simulation"]["duration_s"]`` reads the validated plain data; ``sc.config`` is the
    same data as typed, frozen dataclasses (:class:`ScenarioConfig`).

    Attributes
    ----------
    path : the file it was read from
    data : nested plain data, as in the file plus defaults
    text : the file's text (stored in every log)
    overrides : the dotted keys set by ``--set`` (their errors say ``FILE (--set)``)
    """

    path: Path
    data: dict
    text: str
    overrides: tuple[str, ...] = ()

    @cached_property
    def config(self) -> ScenarioConfig:
        """The validated data as typed, frozen dataclasses (built once per scenario)."""
        return ScenarioConfig.from_validated(self.data)

    @property
    def name(self) -> str:
        return self.config.scenario.name

    def __getitem__(self, key: str) -> Any:
        return self.data[key]

    def to_dict(self) -> dict:
        return {"path": str(self.path), **self.config.to_dict()}

    def to_json(self) -> str:
        return json.dumps(self.config.to_dict(), sort_keys=True)

    def locate(self, dotted_key: str) -> int | None:
        """Line number (1-based) of a dotted key in the file, if it can be found."""
        return locate_key(self.text, dotted_key)

    def error(self, dotted_key: str, problem: str, allowed: str) -> InputError:
        """The one-line bad-input error for a key of this file (FILE:LINE: key ...; allowed),
        ``FILE (--set): key ...`` when the key's value came from ``--set``."""
        if overridden(dotted_key, self.overrides):
            return InputError(
                f"{self.path} (--set): key '{dotted_key}': {problem}; allowed: {allowed}"
            )
        return fail(self.path, self.text, dotted_key, problem, allowed)


def load_scenario(path: str | Path, overrides: Mapping[str, Any] | None = None) -> Scenario:
    """Read and validate a scenario file.

    Parameters
    ----------
    path : the TOML file
    overrides : dotted keys to set after reading (e.g. {'simulation.duration_s': 2.0}),
        validated like the file's own keys

    Raises
    ------
    InputError
        One line: ``FILE:LINE: key 'a.b': <what is wrong>; allowed: <...>``.
    """
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise InputError(f"{path}: scenario file not found") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise InputError(f"{path}: cannot read scenario file: {exc}") from None
    try:
        raw = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise InputError(f"{path}: not valid TOML: {exc}") from None
    for dotted, value in (overrides or {}).items():
        set_dotted(raw, dotted, value, path)
    try:
        data = validate_table(SCHEMA, raw, "", path, text)
    except InputError as exc:
        message = str(exc)
        named = re.search(r": key '([^']*)'", message)
        if named and overridden(named.group(1), tuple(overrides or {})):
            where = re.escape(str(path)) + r"(:\d+)?: "
            raise InputError(re.sub(where, f"{path} (--set): ", message, count=1)) from None
        raise
    return Scenario(path=path, data=data, text=text, overrides=tuple(overrides or {}))
