"""Plain JSON data from results: the one converter every stage and the CLI use."""

from __future__ import annotations

import math
from dataclasses import field, fields, is_dataclass
from typing import Any

import numpy as np

__all__ = ["JSON_EXTRA", "finite_or_none", "json_field", "to_jsonable"]

#: Class attribute of a dataclass: names of properties written after its fields (e.g.
#: ``("poles", "stable")``), so a derived value is serialised without a hand-written method.
JSON_EXTRA = "__json_extra__"


def json_field(*, skip: bool = False, name: str | None = None, **kwargs: Any) -> Any:
    """A ``dataclasses.field`` with serialisation metadata.

    Parameters
    ----------
    skip : leave the field out of the JSON form (e.g. a cache or a large intermediate)
    name : JSON key when it differs from the field name
    kwargs : passed to ``dataclasses.field`` (``default``, ``default_factory``, ...)
    """
    metadata = dict(kwargs.pop("metadata", None) or {})
    metadata["json_skip"] = skip
    if name is not None:
        metadata["json_name"] = name
    return field(metadata=metadata, **kwargs)


def finite_or_none(value: float) -> float | None:
    """A float, or None when it is not finite (JSON has no NaN or infinity)."""
    value = float(value)
    return value if math.isfinite(value) else None


def _dataclass_data(obj: Any) -> dict[str, Any]:
    out: dict[str, Any] = {}
    for f in fields(obj):
        if f.metadata.get("json_skip"):
            continue
        out[f.metadata.get("json_name", f.name)] = to_jsonable(getattr(obj, f.name))
    for name in getattr(type(obj), JSON_EXTRA, ()):
        out[name] = to_jsonable(getattr(obj, name))
    return out


def to_jsonable(obj: Any) -> Any:
    """Convert dataclasses, numpy arrays and scalars, tuples and paths to plain JSON data.

    A dataclass becomes its fields (recursively; ``json_field(skip=..., name=...)`` metadata
    honoured) followed by the properties named in its ``__json_extra__``; an object with a
    ``to_dict`` method (a shape that is not its fields) uses that. Non-finite floats become
    ``None`` (JSON has no NaN or infinity).
    """
    if hasattr(obj, "to_dict") and callable(obj.to_dict):
        return to_jsonable(obj.to_dict())
    if is_dataclass(obj) and not isinstance(obj, type):
        return _dataclass_data(obj)
    if isinstance(obj, dict):
        return {str(k): to_jsonable(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [to_jsonable(v) for v in obj]
    if isinstance(obj, np.ndarray):
        if np.iscomplexobj(obj):
            return {"real": to_jsonable(obj.real), "imag": to_jsonable(obj.imag)}
        return to_jsonable(obj.tolist())
    if isinstance(obj, (np.bool_, bool)):
        return bool(obj)
    if isinstance(obj, (np.integer, int)):
        return int(obj)
    if isinstance(obj, (np.floating, float)):
        value = float(obj)
        return value if math.isfinite(value) else None
    if isinstance(obj, complex):
        return {"real": obj.real, "imag": obj.imag}
    if obj is None or isinstance(obj, str):
        return obj
    return str(obj)
