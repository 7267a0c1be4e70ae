"""Property-based fuzzing of the scenario input (hypothesis): mutated bundled scenarios run
through the real CLI must end with exit 0, 1 or 2, never a traceback; exit 2 names FILE:LINE or
``(--set)``; nothing is written outside the log folder.

``FLIGHTVAL_FUZZ_EXAMPLES=N`` sets the number of mutants (default 25) and
``FLIGHTVAL_FUZZ_RANDOM=1`` draws new ones instead of the fixed sequence CI runs."""

from __future__ import annotations

import copy
import math
import os
import subprocess
import sys
import tempfile
import tomllib
from pathlib import Path
from typing import Any

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

ROOT = Path(__file__).resolve().parents[1]
#: Small bundled scenarios (the main job is too long to fuzz), shortened so a mutant that
#: validates runs in seconds.
BASES = ("pitch_rate_cas.toml", "pitch_rate_cas_fixed_gains.toml", "model_reduction.toml")
SHORT = {"duration_s": 1.0, "seeds": [1], "models": ["casadi"]}


def _toml_value(v: Any) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        if math.isnan(v):
            return "nan"
        if math.isinf(v):
            return "inf" if v > 0 else "-inf"
        return repr(v)
    if isinstance(v, str):
        return '"' + v.replace("\\", "\\\\").replace('"', '\\"').replace("\n", "\\n") + '"'
    if isinstance(v, list):
        return "[" + ", ".join(_toml_value(x) for x in v) + "]"
    if isinstance(v, dict):
        return "{" + ", ".join(f"{_key(k)} = {_toml_value(x)}" for k, x in v.items()) + "}"
    raise TypeError(type(v))


def _key(k: str) -> str:
    return k if k and all(c.isalnum() or c in "_-" for c in k) else _toml_value(k)


def to_toml(data: dict, prefix: str = "") -> str:
    """A small TOML writer for the tests (tables, arrays of tables, scalars, lists)."""
    lines, tables = [], []
    for k, v in data.items():
        if isinstance(v, dict):
            tables.append((k, v, False))
        elif isinstance(v, list) and v and all(isinstance(x, dict) for x in v):
            tables.append((k, v, True))
        else:
            lines.append(f"{_key(k)} = {_toml_value(v)}")
    out = "\n".join(lines) + ("\n" if lines else "")
    for k, v, many in tables:
        name = f"{prefix}{_key(k)}"
        if many:
            for entry in v:
                out += f"\n[[{name}]]\n" + to_toml(entry, name + ".")
        else:
            out += f"\n[{name}]\n" + to_toml(v, name + ".")
    return out


def _paths(data: Any, path: tuple = ()) -> list[tuple]:
    out = [path]
    if isinstance(data, dict):
        for k, v in data.items():
            out += _paths(v, (*path, k))
    elif isinstance(data, list):
        for i, v in enumerate(data):
            out += _paths(v, (*path, i))
    return out


def _get(data: Any, path: tuple) -> Any:
    for p in path:
        data = data[p]
    return data


ODD_VALUES = st.one_of(
    st.none(),
    st.booleans(),
    st.integers(min_value=-(10**12), max_value=10**12),
    st.floats(allow_nan=True, allow_infinity=True),
    st.text(max_size=40),
    st.sampled_from(["../../x", "/tmp/abs", "a/b", "x" * 300, "", " ", "é☃", "..", "con"]),
    st.lists(st.integers(-3, 5), max_size=4),
    st.lists(st.floats(allow_nan=True, allow_infinity=True), max_size=4),
    st.dictionaries(st.text(min_size=1, max_size=6), st.integers(), max_size=2),
)


@st.composite
def mutated(draw) -> tuple[str, dict]:
    base = draw(st.sampled_from(BASES))
    data = tomllib.loads((ROOT / "scenarios" / base).read_text())
    data.setdefault("simulation", {}).update(copy.deepcopy(SHORT))
    data["envelope"]["models"] = ["casadi"]
    for _ in range(draw(st.integers(1, 3))):
        paths = [p for p in _paths(data) if p]
        path = draw(st.sampled_from(paths))
        parent = _get(data, path[:-1])
        op = draw(st.sampled_from(["replace", "delete", "add_key", "duplicate", "empty"]))
        last = path[-1]
        if op == "replace":
            parent[last] = draw(ODD_VALUES)
        elif op == "delete":
            del parent[last]
        elif op == "add_key" and isinstance(parent, dict):
            parent[draw(st.text(min_size=1, max_size=8))] = draw(ODD_VALUES)
        elif op == "duplicate" and isinstance(parent[last], list) and parent[last]:
            parent[last] = [*parent[last], parent[last][0]]
        elif op == "empty" and isinstance(parent[last], (list, dict)):
            parent[last] = type(parent[last])()
    return base, data


def _files(root: Path) -> set[Path]:
    return {p for p in root.rglob("*")}


@pytest.mark.slow
@settings(
    max_examples=int(os.environ.get("FLIGHTVAL_FUZZ_EXAMPLES", "25")),
    deadline=None,
    # The same examples on every CI run (FLIGHTVAL_FUZZ_RANDOM=1 explores new ones).
    derandomize=os.environ.get("FLIGHTVAL_FUZZ_RANDOM", "") != "1",
    suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow],
)
@given(case=mutated())
def test_mutated_scenarios_exit_cleanly_and_stay_in_the_log_folder(tmp_path, case):
    base, data = case
    try:
        text = to_toml(data)
        tomllib.loads(text)
    except (TypeError, ValueError, tomllib.TOMLDecodeError):
        return  # a mutant TOML cannot express (e.g. None) is not a scenario file
    work = Path(tempfile.mkdtemp(dir=tmp_path))
    scenario = work / "scenario.toml"
    scenario.write_text(text)
    logs = work / "logs"
    before = _files(tmp_path)
    log_args = ("--log-dir", str(logs))
    proc = subprocess.run(
        [sys.executable, "-m", "flightval", "run", str(scenario), "--no-progress", *log_args],
        capture_output=True,
        text=True,
        timeout=300,
        cwd=work,
    )
    assert proc.returncode in (0, 1, 2), (base, text, proc.stderr[-3000:])
    assert "Traceback" not in proc.stderr, (base, text, proc.stderr[-3000:])
    if proc.returncode == 2:
        last = proc.stderr.strip().splitlines()[-1]
        assert "scenario.toml:" in last or "(--set)" in last, (text, last)
    created = _files(tmp_path) - before
    outside = sorted(p for p in created if logs not in p.parents and p != logs)
    assert outside == [], (text, outside)
