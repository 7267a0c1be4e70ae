"""``import flightval as fv``: every advertised name resolves, to the object its module defines."""

import importlib
import subprocess
import sys

import flightval as fv


def test_every_exported_name_resolves_to_its_defining_module():
    for name in fv.__all__:
        if name == "__version__":
            continue
        target = fv._EXPORTS[name]
        module, _, attr = target.partition(":")
        assert getattr(fv, name) is getattr(importlib.import_module(module), attr or name), name


def test_unknown_name_is_an_attribute_error():
    try:
        fv.no_such_thing  # noqa: B018
    except AttributeError as exc:
        assert "no_such_thing" in str(exc)
    else:
        raise AssertionError("fv.no_such_thing resolved")


def test_import_is_lazy():
    """``import flightval`` loads none of the heavy stages (the CLI starts fast)."""
    heavy = "('casadi', 'jsbsim', 'control')"
    code = f"import sys, flightval; print(sorted(m for m in {heavy} if m in sys.modules))"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "[]"
