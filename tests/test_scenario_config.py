"""The typed scenario configuration mirrors SCHEMA and the validated data exactly."""

from __future__ import annotations

import copy
import dataclasses
import json
import pickle
from collections.abc import Mapping
from pathlib import Path
from typing import Any, Literal, get_args, get_origin, get_type_hints

import pytest

from flightval.models import MODEL_BACKENDS
from flightval.scenario import (
    SCHEMA,
    Key,
    ModelName,
    ScenarioConfig,
    Table,
    load_scenario,
)

ROOT = Path(__file__).resolve().parents[1]
BUNDLED = sorted((ROOT / "scenarios").glob("*.toml"))
_KIND_TYPES = {"float": float, "int": int, "bool": bool, "str": str}


def _pairs(table: Table, cls: type, prefix: str = ""):
    """(dotted key, schema entry, field type) for every key of a table and its dataclass,
    walking sub-tables; fails on a key without a field or a field without a key."""
    hints = get_type_hints(cls)
    fields = [f.name for f in dataclasses.fields(cls)]
    assert sorted(fields) == sorted(table.keys), (prefix or "<top>", cls.__name__)
    for name, sub in table.keys.items():
        dotted = f"{prefix}.{name}" if prefix else name
        hint = hints[name]
        yield dotted, sub, hint
        if isinstance(sub, Table) and not sub.free:
            inner = get_args(hint)[0] if sub.many else hint
            assert get_origin(hint) is (tuple if sub.many else None), dotted
            yield from _pairs(sub, inner, f"{dotted}[]" if sub.many else dotted)


PAIRS = list(_pairs(SCHEMA, ScenarioConfig))


def test_every_schema_key_is_a_field_of_its_kind():
    keys = [(d, s, h) for d, s, h in PAIRS if isinstance(s, Key)]
    assert len(keys) >= 70
    for dotted, key, hint in keys:
        is_list = key.kind.startswith("list[")
        if is_list:
            assert get_origin(hint) is tuple and get_args(hint)[1] is Ellipsis, dotted
            hint = get_args(hint)[0]
        if get_origin(hint) is Literal:
            base = key.kind[5:-1] if is_list else key.kind
            assert base == "str" and all(isinstance(v, str) for v in get_args(hint)), dotted
        else:
            assert hint is _KIND_TYPES[key.kind[5:-1] if is_list else key.kind], dotted
    free = [(d, h) for d, s, h in PAIRS if isinstance(s, Table) and s.free]
    assert free == [("design[].params", Mapping[str, Any])]


def test_literal_fields_carry_exactly_the_schema_choices():
    seen = 0
    for dotted, key, hint in PAIRS:
        if not isinstance(key, Key):
            continue
        if get_origin(hint) is tuple:
            hint = get_args(hint)[0]
        if key.choices is None:
            assert get_origin(hint) is not Literal, dotted
            continue
        assert get_origin(hint) is Literal, dotted
        assert get_args(hint) == tuple(key.choices), dotted
        seen += 1
    assert seen == 20  # 13 + simulation.log, monte_carlo_log, uncertainty (2), worst_case (3)
    assert get_args(ModelName) == tuple(MODEL_BACKENDS)


@pytest.mark.parametrize("path", BUNDLED, ids=lambda p: p.stem)
def test_config_equals_the_validated_data(path):
    sc = load_scenario(path)
    cfg = sc.config
    assert cfg is sc.config  # built once
    assert cfg.to_dict() == sc.data
    assert json.dumps(cfg.to_dict(), sort_keys=True) == json.dumps(sc.data, sort_keys=True)
    assert sc.to_json() == json.dumps(sc.data, sort_keys=True)
    assert sc.to_dict() == {"path": str(path), **sc.data}
    for dotted, key, _ in PAIRS:
        if isinstance(key, Key) and "[]" not in dotted:
            value, expected = cfg, sc.data
            for part in dotted.split("."):  # tables, sub-tables, the key
                value, expected = getattr(value, part), expected[part]
            assert (list(value) if isinstance(value, tuple) else value) == expected, dotted
    assert [d.recipe for d in cfg.design] == [d["recipe"] for d in sc["design"]]
    for d, raw in zip(cfg.design, sc["design"], strict=True):
        assert dict(d.params).keys() == raw["params"].keys()
    commands = sc["simulation"]["command"]
    assert [c.kind for c in cfg.simulation.command] == [c["kind"] for c in commands]


def test_config_is_frozen_and_read_only(tmp_path):
    path = tmp_path / "s.toml"
    path.write_text(
        '[scenario]\nname = "s"\n[envelope]\nvt_fps = [502.0]\n'
        '[[design]]\nrecipe = "pitch_rate_cas"\n[design.params]\nq = [1.0, 2.0]\n'
        "[design.params.sub]\nk = 1\n"
    )
    cfg = load_scenario(path).config
    for obj in [
        cfg,
        cfg.scenario,
        cfg.envelope,
        cfg.design[0],
        cfg.requirements,
        cfg.simulation,
        cfg.output,
    ]:
        assert dataclasses.is_dataclass(obj) and type(obj).__dataclass_params__.frozen
        name = dataclasses.fields(obj)[0].name
        with pytest.raises(dataclasses.FrozenInstanceError):
            setattr(obj, name, getattr(obj, name))
    params = cfg.design[0].params
    assert params["q"] == (1.0, 2.0) and params["sub"]["k"] == 1
    with pytest.raises(TypeError):
        params["q"] = 3.0  # type: ignore[index]
    with pytest.raises(TypeError):
        params["sub"]["k"] = 2  # type: ignore[index]
    assert isinstance(cfg.envelope.vt_fps, tuple) and isinstance(cfg.simulation.command, tuple)
    assert cfg.to_dict()["design"][0]["params"] == {"q": [1.0, 2.0], "sub": {"k": 1}}


def test_a_table_that_disagrees_with_its_dataclass_is_refused():
    data = load_scenario(BUNDLED[0]).data
    broken = {**data, "output": {**data["output"], "extra": 1}}
    with pytest.raises(ValueError, match=r"'output'.*OutputConfig"):
        ScenarioConfig.from_validated(broken)


def test_scenario_and_config_pickle_and_copy():
    sc = load_scenario(BUNDLED[0])
    cfg = sc.config  # cached on the instance
    assert pickle.loads(pickle.dumps(cfg)) == cfg == copy.deepcopy(cfg)
    again = pickle.loads(pickle.dumps(sc))
    assert again.data == sc.data and again.config == cfg
