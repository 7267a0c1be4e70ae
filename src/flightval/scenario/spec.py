"""Building blocks of the scenario schema: :class:`Key`, :class:`Table` and their description.

A :class:`Key` is one scalar or list value of a scenario table with its type, default, range
and allowed choices; a :class:`Table` groups keys (``[name]``) or is an array of tables
(``[[name]]``). ``flightval.scenario.schema`` assembles them into ``SCHEMA``.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import Any

#: Marks a key without a default (the key is required).
MISSING: Any = object()


@dataclass(frozen=True)
class Key:
    """One scalar or list key of a scenario table.

    Attributes
    ----------
    kind : 'float', 'int', 'bool', 'str', 'list[float]', 'list[int]', 'list[str]', or 'any'
        ('any' takes a value checked by ``check``)
    default : value used when the key is absent (absent and no default: required)
    choices : allowed values (for 'str' and 'list[str]')
    min, max : inclusive range (for numbers and number lists)
    positive : require > 0 (numbers)
    doc : one line for the README / --help
    check : extra validation; returns an error text or None
    nonempty : (lists) at least one entry
    unique : (lists) no entry twice
    """

    kind: str
    default: Any = MISSING
    choices: tuple | None = None
    min: float | None = None
    max: float | None = None
    positive: bool = False
    doc: str = ""
    check: Callable[[Any], str | None] | None = None
    nonempty: bool = False
    unique: bool = False


@dataclass(frozen=True)
class Table:
    """A TOML table of known keys; ``many`` for an array of tables ``[[name]]``.

    ``free`` tables accept any keys (validated later by the stage that uses them, e.g. the
    keyword parameters of a design recipe).
    """

    keys: Mapping[str, Key | Table] = field(default_factory=dict)
    many: bool = False
    required: bool = False
    free: bool = False
    doc: str = ""


def describe(spec: Key) -> str:
    """The allowed values of a key in one line, as the bad-input errors print them."""
    parts = [" | ".join(map(str, spec.choices))] if spec.choices else [spec.kind]
    if spec.min is not None or spec.max is not None or spec.positive:
        lo = (
            "(0"
            if spec.positive and spec.min is None
            else ("(-inf" if spec.min is None else f"[{spec.min:g}")
        )
        hi = "inf)" if spec.max is None else f"{spec.max:g}]"
        parts.append(f"in {lo}, {hi}")
    parts += [w for w, on in (("non-empty", spec.nonempty), ("unique", spec.unique)) if on]
    if spec.doc:
        parts.append(f"({spec.doc})")
    return " ".join(parts)
