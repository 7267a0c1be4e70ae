"""Validation of raw TOML data against ``SCHEMA``, ``--set`` overrides and locating keys.

Every bad input raises :class:`flightval.errors.InputError` with a one-line message
``FILE:LINE: key 'a.b': <what is wrong>; allowed: <...>``.
"""

from __future__ import annotations

import difflib
import math
import re
from collections.abc import Callable
from pathlib import Path
from typing import Any

from flightval.errors import InputError
from flightval.scenario.schema import SCHEMA
from flightval.scenario.spec import MISSING, Key, Table, describe


def overridden(dotted: str, overrides: tuple[str, ...]) -> bool:
    """Whether the value of key ``dotted`` came from one of the ``--set`` keys: the key itself,
    a key inside a value set (``simulation.command[0].kind`` of ``simulation.command``), or
    the table a set key was aimed into (``simulation.foo`` of ``simulation.foo.x``)."""
    for o in overrides:
        if o == dotted or o.startswith((f"{dotted}.", f"{dotted}[")):
            return True
        if dotted.startswith((f"{o}.", f"{o}[")):
            return True
    return False


def set_dotted(data: dict, dotted: str, value: Any, path: Path | None = None) -> None:
    """Set ``a.b.c`` (tables) or ``design[0].params.gains`` (an entry of an array of tables).

    Raises
    ------
    InputError
        ``FILE (--set): key ...`` when an index names an entry the array of tables does not
        have, or a part of the key is a value (``simulation.duration_s.x``) or an array of
        tables without an index (``design.recipe``) rather than a table.
    """

    def bad(problem: str, allowed: str) -> InputError:
        where = f"{path} (--set)" if path is not None else "--set"
        return InputError(f"{where}: key '{dotted}': {problem}; allowed: {allowed}")

    *parents, last = dotted.split(".")
    spec: Key | Table | None = SCHEMA
    done: list[str] = []
    for part in parents:
        m = re.fullmatch(r"([A-Za-z_][A-Za-z0-9_]*)\[(\d+)\]", part)
        name = part if m is None else m.group(1)
        prefix = ".".join([*done, name])
        spec = spec.keys.get(name) if isinstance(spec, Table) and not spec.free else None
        if isinstance(spec, Key):
            raise bad(
                f"'{prefix}' is a {spec.kind} value, not a table of keys",
                f"--set {prefix}=VALUE with VALUE {describe(spec)}",
            )
        if m is None:
            if name not in data and isinstance(spec, Table) and spec.many:
                data[name] = []
            current = data.setdefault(name, {})
            if isinstance(current, list) and all(isinstance(e, dict) for e in current):
                n = len(current)
                raise bad(
                    f"'{prefix}' is an array of tables [[{prefix}]]; an entry needs an index",
                    f"{name}[0]..{name}[{n - 1}]" if n else f"no [[{prefix}]] entries exist",
                )
            if not isinstance(current, dict):
                raise bad(f"'{prefix}' is {current!r}, not a table", f"--set {prefix}=VALUE")
            data = current
            done.append(name)
            continue
        index = int(m.group(2))
        entries = data.get(name)
        if not isinstance(entries, list) or index >= len(entries):
            n = len(entries) if isinstance(entries, list) else 0
            allowed = f"{name}[0]..{name}[{n - 1}]" if n else f"no [[{name}]] entries exist"
            raise bad(f"no entry {part}", allowed)
        if not isinstance(entries[index], dict):
            raise bad(
                f"'{prefix}[{index}]' is {entries[index]!r}, not a table",
                f"--set {prefix}=[...]",
            )
        data = entries[index]
        done.append(part)
    data[last] = value


def fail(path: Path, text: str, dotted: str, problem: str, allowed: str) -> InputError:
    line = locate_key(text, dotted)
    where = f"{path}:{line}" if line else f"{path}"
    return InputError(f"{where}: key '{dotted}': {problem}; allowed: {allowed}")


def validate_table(spec: Table, raw: Any, prefix: str, path: Path, text: str) -> dict:
    if not isinstance(raw, dict):
        raise fail(path, text, prefix, f"expected a table, got {raw!r}", "a TOML table")
    if spec.free:
        return dict(raw)
    out: dict[str, Any] = {}
    for key in raw:
        if key not in spec.keys:
            dotted = f"{prefix}.{key}" if prefix else key
            close = difflib.get_close_matches(key, list(spec.keys), n=1)
            hint = f" (did you mean '{close[0]}'?)" if close else ""
            raise fail(path, text, dotted, f"unknown key{hint}", ", ".join(spec.keys))
    for key, sub in spec.keys.items():
        dotted = f"{prefix}.{key}" if prefix else key
        if isinstance(sub, Table):
            if key not in raw:
                if sub.required:
                    raise fail(path, text, dotted, "missing required table", f"[{dotted}]")
                out[key] = [] if sub.many else validate_table(sub, {}, dotted, path, text)
            elif sub.many:
                items = raw[key] if isinstance(raw[key], list) else [raw[key]]
                out[key] = [
                    validate_table(sub, item, f"{dotted}[{i}]", path, text)
                    for i, item in enumerate(items)
                ]
            else:
                out[key] = validate_table(sub, raw[key], dotted, path, text)
            continue
        if key not in raw:
            if sub.default is MISSING:
                raise fail(path, text, dotted, "missing required key", describe(sub))
            out[key] = sub.default
            continue
        out[key] = _validate_value(sub, raw[key], dotted, path, text)
    return out


def _validate_value(spec: Key, value: Any, dotted: str, path: Path, text: str) -> Any:
    def bad(problem: str) -> InputError:
        return fail(path, text, dotted, problem, describe(spec))

    if spec.kind == "any":
        checked = value
    elif spec.kind.startswith("list["):
        item_kind = spec.kind[5:-1]
        if not isinstance(value, list):
            raise bad(f"expected a list of {item_kind}, got {value!r}")
        checked = [_scalar(item_kind, v, bad) for v in value]
        if spec.nonempty and not checked:
            raise bad("empty list (nothing would run)")
        if spec.unique:
            repeated = [v for i, v in enumerate(checked) if v in checked[:i]]
            if repeated:
                raise bad(f"{repeated[0]!r} given more than once in {value!r}")
    else:
        checked = _scalar(spec.kind, value, bad)
    for v in checked if isinstance(checked, list) else [checked]:
        if spec.choices is not None and v not in spec.choices:
            raise bad(f"{v!r} is not an allowed value")
        if isinstance(v, (int, float)) and not isinstance(v, bool):
            if spec.min is not None and v < spec.min:
                raise bad(f"{v!r} is below the minimum")
            if spec.max is not None and v > spec.max:
                raise bad(f"{v!r} is above the maximum")
            if spec.positive and not v > 0:
                raise bad(f"{v!r} must be > 0")
    if spec.check is not None:
        problem = spec.check(checked)
        if problem:
            raise bad(problem)
    return checked


def _scalar(kind: str, value: Any, bad: Callable[[str], InputError]) -> Any:
    if kind == "float":
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise bad(f"expected a number, got {value!r}")
        if not math.isfinite(value):
            raise bad(f"expected a finite number, got {value!r}")
        return float(value)
    if kind == "int":
        if isinstance(value, bool) or not isinstance(value, int):
            raise bad(f"expected an integer, got {value!r}")
        return value
    if kind == "bool":
        if not isinstance(value, bool):
            raise bad(f"expected true or false, got {value!r}")
        return value
    if kind == "str":
        if not isinstance(value, str):
            raise bad(f"expected a string, got {value!r}")
        return value
    raise AssertionError(f"unknown schema kind {kind}")


_HEADER = re.compile(r"^\s*(\[\[?)\s*([A-Za-z0-9_.\-\s\"']+?)\s*\]\]?\s*(#.*)?$")
_ASSIGN = re.compile(r"^\s*([A-Za-z0-9_\-.\"' ]+?)\s*=")


def locate_key(text: str, dotted: str) -> int | None:
    """Best-effort line number of a dotted key (``a.b[1].c``) in TOML text.

    Finds the key's own line, else the line of its nearest enclosing table header or key.
    """
    target = re.sub(r"\[(\d+)\]", r".#\1", dotted).split(".") if dotted else []
    best: tuple[int, int] | None = None  # (matched parts, line)
    table: list[str] = []
    counts: dict[str, int] = {}
    for lineno, line in enumerate(text.splitlines(), start=1):
        header = _HEADER.match(line)
        if header:
            names = [p.strip().strip("\"'") for p in header.group(2).split(".")]
            if header.group(1) == "[[":
                name = ".".join(names)
                index = counts.get(name, -1) + 1
                counts[name] = index
                table = [*names, f"#{index}"]
            else:  # [a.b] after [[a]] is a sub-table of the last entry of a
                table = []
                for i, part in enumerate(names):
                    table.append(part)
                    if i < len(names) - 1 and ".".join(names[: i + 1]) in counts:
                        table.append(f"#{counts['.'.join(names[: i + 1])]}")
            path = table
        else:
            assign = _ASSIGN.match(line)
            if not assign:
                continue
            path = table + [p.strip().strip("\"'") for p in assign.group(1).split(".")]
        matched = 0
        for a, b in zip(path, target, strict=False):
            if a != b:
                break
            matched += 1
        if matched == len(path) and matched > 0 and (best is None or matched > best[0]):
            best = (matched, lineno)
            if matched == len(target):
                return lineno
    return best[1] if best else None
