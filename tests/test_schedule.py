"""Gain schedule table and the closed-loop/loop algebra of the schedule checks (no model)."""

from __future__ import annotations

import json

import control
import numpy as np
import pytest

from flightval.analysis.sigma import singular_values
from flightval.design.controller import LinearController
from flightval.errors import InputError
from flightval.lti import LinearSystem, close_loop
from flightval.schedule import GainSchedule
from flightval.schedule.check import _loop, loop_responses


def _bilinear(v, a):
    return 1.0 + 2e-3 * v - 3e-5 * a + 4e-8 * v * a


def _schedule() -> GainSchedule:
    vt = np.array([300.0, 500.0, 700.0])
    alt = np.array([0.0, 10000.0])
    vv, aa = np.meshgrid(vt, alt, indexing="ij")
    return GainSchedule("demo", vt, alt, {"k": _bilinear(vv, aa), "c": np.full((3, 2), 2.5)})


def test_lookup_equals_table_at_nodes_and_is_bilinear_between():
    s = _schedule()
    for i, v in enumerate(s.vt_fps):
        for j, a in enumerate(s.alt_ft):
            g = s.lookup(v, a)
            assert g.gains["k"] == s.gains["k"][i, j]
            assert g.flags == ()
    # A bilinear function is reproduced exactly by bilinear interpolation (analytic).
    for v, a in [(350.0, 2500.0), (612.5, 9000.0), (500.0, 5000.0)]:
        assert s.lookup(v, a).gains["k"] == pytest.approx(_bilinear(v, a), rel=1e-13)
        assert s.lookup(v, a).gains["c"] == pytest.approx(2.5, rel=1e-15)


def test_edge_rule_clamps_and_flags():
    s = _schedule()
    g = s.lookup(900.0, -500.0)
    assert set(g.flags) == {"clamped_vt", "clamped_alt"}
    assert g.gains["k"] == s.gains["k"][2, 0]
    g = s.lookup(100.0, 5000.0)
    assert g.flags == ("clamped_vt",)
    assert g.gains["k"] == pytest.approx(_bilinear(300.0, 5000.0), rel=1e-13)


def test_missing_corner_uses_nearest_designed_node():
    s = _schedule()
    k = s.gains["k"].copy()
    k[1, 1] = np.nan
    t = GainSchedule("demo", s.vt_fps, s.alt_ft, {"k": k})
    g = t.lookup(490.0, 6000.0)
    assert "missing_corner" in g.flags
    # in grid units the query is (0.95, 0.6): squared distance 0.3625 to (500, 0), 1.0625 to
    # (300, 10000), 1.2625 to (700, 10000)
    assert g.gains["k"] == k[1, 0]


def test_file_round_trip(tmp_path):
    s = _schedule()
    k = s.gains["k"].copy()
    k[0, 1] = np.nan
    s = GainSchedule("demo", s.vt_fps, s.alt_ft, {"k": k}, xcg=0.3, units={"k": "deg/deg"},
                     mach=np.arange(6.0).reshape(3, 2))  # fmt: skip
    path = s.to_file(tmp_path / "sched.json")
    data = json.loads(path.read_text())
    assert data["gains"]["k"][0][1] is None
    back = GainSchedule.from_file(path)
    np.testing.assert_array_equal(back.vt_fps, s.vt_fps)
    np.testing.assert_array_equal(back.gains["k"], k)
    assert back.xcg == 0.3 and back.units == {"k": "deg/deg"}
    np.testing.assert_array_equal(back.mach, s.mach)
    assert back.qbar_psf is None
    bad = tmp_path / "bad.json"
    bad.write_text(json.dumps({"format": "other"}))
    with pytest.raises(InputError, match="format"):
        GainSchedule.from_file(bad)


def test_grid_must_be_ascending():
    with pytest.raises(InputError, match="ascending"):
        GainSchedule("x", np.array([2.0, 1.0]), np.array([0.0]), {"k": np.zeros((2, 1))})


def _random_loop(seed: int):
    rng = np.random.default_rng(seed)
    ap = rng.normal(size=(4, 4)) - 3 * np.eye(4)
    plant = {"A": ap, "B": rng.normal(size=(4, 2)), "C": rng.normal(size=(2, 4)),
             "D": np.zeros((2, 2))}  # fmt: skip
    ctrl = {"A": -2 * np.eye(1), "B": np.hstack([rng.normal(size=(1, 2)), np.ones((1, 1))]),
            "C": rng.normal(size=(2, 1)), "D": np.hstack([0.3 * rng.normal(size=(2, 2)),
            np.zeros((2, 1))]), "measurements": ["y1", "y2"], "references": ["r"],
            "commands": ["u1", "u2"], "state_names": ["xc"]}  # fmt: skip
    k = LinearController.from_dict(ctrl)
    return LinearSystem(**plant, inputs=k.commands, outputs=k.measurements), k


def test_closed_loop_matches_python_control_feedback():
    plant, ctrl = _random_loop(1)
    g = control.ss(plant.A, plant.B, plant.C, plant.D)
    k = control.ss(ctrl.A, ctrl.B[:, :2], ctrl.C, ctrl.D[:, :2])
    # u = K y is positive feedback of K around G (python-control: sign=+1).
    cl = control.feedback(g, k, sign=1)
    expected = np.sort_complex(np.linalg.eigvals(cl.A))
    got = np.sort_complex(close_loop(*_loop(plant, ctrl)).poles)
    np.testing.assert_allclose(got, expected, rtol=1e-9, atol=1e-9)


def test_loop_responses_match_python_control():
    plant, ctrl = _random_loop(2)
    w = np.logspace(-1, 2, 7)
    res = loop_responses(plant, ctrl, w)
    g = control.ss(plant.A, plant.B, plant.C, plant.D)
    k = control.ss(ctrl.A, ctrl.B[:, :2], ctrl.C, ctrl.D[:, :2])
    # Output T of the loop L = -G K: T = feedback(-G K, I) (independent realisation)
    t = control.feedback(-g * k, np.eye(2))
    resp = np.moveaxis(t.frequency_response(w).complex, -1, 0)
    np.testing.assert_allclose(res["sigma_T"], singular_values(resp)[:, 0], rtol=1e-9)
    ks = k * control.feedback(np.eye(2), -g * k)
    resp = np.moveaxis(ks.frequency_response(w).complex, -1, 0)
    np.testing.assert_allclose(res["sigma_KS"], singular_values(resp)[:, 0], rtol=1e-9)


def test_settings_from_scenario_one_per_design_and_cg(tmp_path):
    from flightval.scenario import load_scenario
    from flightval.schedule import settings_from_scenario

    path = tmp_path / "s.toml"
    path.write_text(
        '[scenario]\nname = "x"\n[envelope]\nvt_fps = [600.0, 400.0]\nalt_ft = [0.0]\n'
        "gamma_deg = 3.0\n"
        '[[design]]\nrecipe = "pitch_rate_cas"\n[[design]]\nrecipe = "lateral_ltr"\n'
        "[design.params]\nr_f = 5.0\n[schedule]\nxcg = [0.3, 0.35]\n"
    )
    settings = settings_from_scenario(load_scenario(path))
    assert [(s.recipe, s.xcg) for s in settings] == [
        ("pitch_rate_cas", 0.3), ("pitch_rate_cas", 0.35), ("lateral_ltr", 0.3),
        ("lateral_ltr", 0.35),
    ]  # fmt: skip
    assert settings[0].label == "schedule_pitch_rate_cas_xcg0.3"
    assert settings[0].vt_fps == (400.0, 600.0)
    assert settings[2].params == {"r_f": 5.0}
    assert settings[0].gamma_rad == pytest.approx(np.radians(3.0), rel=1e-15)
    path.write_text('[scenario]\nname = "x"\n[envelope]\nvt_fps = [500.0]\n')
    with pytest.raises(InputError, match="design"):
        settings_from_scenario(load_scenario(path))
