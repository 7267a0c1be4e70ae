"""Both aircraft model backends satisfy ``AircraftModel``; ``ModelSession`` owns what is reused."""

from __future__ import annotations

from pathlib import Path

from flightval.models.casadi_f16 import CasadiF16
from flightval.models.jsbsim_f16 import JSBSimF16
from flightval.models.protocol import AircraftModel, CasadiLoopModel
from flightval.models.session import ModelSession
from flightval.trim import FlightCondition


def test_both_backends_are_aircraft_models(f16):
    with ModelSession() as session:
        jsb = session.model("jsbsim", dt_s=0.01)
        models: list[AircraftModel] = [f16, jsb]  # checked by mypy as well
        for m in models:
            assert isinstance(m, AircraftModel)
        assert isinstance(f16, CasadiLoopModel) and not isinstance(jsb, CasadiLoopModel)
        assert isinstance(jsb, JSBSimF16) and isinstance(f16, CasadiF16)


def test_session_reuses_models_trims_and_removes_its_folders():
    cond = FlightCondition(vt_fps=502.0, alt_ft=0.0, xcg=0.35)
    with ModelSession() as session:
        cas = session.model("casadi")
        assert session.model("casadi") is cas
        assert session.model("casadi", mass_slug=670.0) is not cas
        t = session.trim(cas, cond, ("casadi", ()))
        assert session.trim(cas, cond, ("casadi", ())) is t and t.converged
        jsb = session.model("jsbsim", dt_s=0.01)
        assert session.model("jsbsim", dt_s=0.01) is jsb
        folder = session.jsbsim_aircraft_dir()
        assert (folder / "f16" / "f16.xml").is_file()
        jit = Path(session.jit_dir())
        assert jit.is_dir()
        assert session.cached("k", lambda: [1]) is session.cached("k", lambda: [2])
    assert session.closed and not folder.exists() and not jit.exists()
