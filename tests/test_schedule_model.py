"""Gain schedules with the real CasADi F-16 and the real design recipes."""

from __future__ import annotations

import json

import numpy as np
import pytest

from flightval.analysis.uncertainty import parameter_variation
from flightval.design.controller import LinearController
from flightval.design.lateral_ltr import lateral_plant
from flightval.design.plant import physical_plant, plant_template
from flightval.design.recipes import design_recipe
from flightval.lti import close_loop
from flightval.schedule import ScheduleSettings, run_schedule
from flightval.schedule.nodes import get_cached_model, trim_and_linearize
from flightval.serialize import to_jsonable

OMEGA = tuple(np.logspace(-2, 3, 30))


def _settings(**kw) -> ScheduleSettings:
    base = {"vt_fps": (300.0, 500.0, 700.0), "alt_ft": (0.0, 10000.0),
            "recipe": "pitch_rate_cas", "omega_rps": OMEGA}  # fmt: skip
    return ScheduleSettings(**{**base, **kw})


@pytest.fixture(scope="module")
def result_3x2(tmp_path_factory):
    out = tmp_path_factory.mktemp("sched")
    return run_schedule(_settings(), workers=1, out_dir=out), out


def _lin(vt, alt):
    model = get_cached_model("casadi")
    _, lin, msg = trim_and_linearize(model, vt, alt, 0.35, 0.0)
    assert lin is not None, msg
    return lin


def _abcd(p):
    return tuple(p)


@pytest.mark.slow
def test_schedule_3x2_end_to_end(result_3x2):
    res, out = result_3x2
    assert len(res.points) == 6 and all(p.ok for p in res.points)
    # 3 x 2 grid: 4 VT-neighbour and 3 altitude-neighbour pairs, each in both directions
    assert len(res.pairs) == 14
    for c in res.pairs:
        assert c.kind == "additive" and "non-square" in c.note  # 2 measurements, 1 command
        assert np.isfinite(c.first_order.worst_margin_db) and np.isfinite(c.exact.worst_margin_db)
        assert c.neighbour["stable"] and c.midpoint is not None
    # the exact checks decide for a non-square plant, and they pass on this grid
    assert res.passed
    data = json.loads(json.dumps(to_jsonable(res.to_dict())))
    assert data["n_pairs"] == 14 and data["passed"] is True
    files = {p.rsplit("/", 1)[-1] for p in res.plots}
    assert "schedule_pitch_rate_cas_margins.png" in files
    assert (out / "schedule_pitch_rate_cas_sigma_1.png").stat().st_size > 10_000
    saved = json.loads((out / "schedule_pitch_rate_cas_result.json").read_text())
    assert saved["n_points_designed"] == 6
    # scheduling variables at the nodes; sea level (Stevens & Lewis atmosphere):
    # qbar = ½ 0.002377 slug/ft³ V², Mach = V / sqrt(1.4 · 1716.3 · 519.0 °R)
    sched = res.schedule
    iv, ia = list(sched.vt_fps).index(500.0), list(sched.alt_ft).index(0.0)
    assert sched.qbar_psf[iv, ia] == pytest.approx(0.5 * 0.002377 * 500.0**2, rel=1e-4)
    assert sched.mach[iv, ia] == pytest.approx(500.0 / np.sqrt(1.4 * 1716.3 * 519.0), rel=1e-4)


@pytest.mark.slow
def test_interpolated_gains_equal_design_gains_at_design_points(result_3x2):
    res, out = result_3x2
    from flightval.schedule import GainSchedule

    sched = GainSchedule.from_file(out / "schedule_pitch_rate_cas.json")
    for p in res.points:
        # independent: the recipe run again at the node gives the same gains
        design = design_recipe("pitch_rate_cas", _lin(p.vt_fps, p.alt_ft))
        looked = sched.lookup(p.vt_fps, p.alt_ft)
        assert looked.flags == ()
        for name, value in design.controller.gains.items():
            assert looked.gains[name] == pytest.approx(value, rel=1e-9, abs=1e-12)


@pytest.mark.slow
def test_rebuilt_plant_and_closed_loop_match_the_design(result_3x2):
    """The plant rebuilt by name equals the recipe's own physical block, and closing the
    controller around it gives the recipe's closed-loop poles (computed by the design stage)."""
    lin = _lin(500.0, 10000.0)
    design = design_recipe("pitch_rate_cas", lin)
    plant = physical_plant(lin, plant_template(design.plant))
    np.testing.assert_allclose(plant.A, design.plant.Ap, rtol=0, atol=1e-12)
    np.testing.assert_allclose(plant.B, design.plant.Bp, rtol=0, atol=1e-12)
    np.testing.assert_allclose(plant.C, design.plant.Cp, rtol=0, atol=1e-12)
    ctrl = LinearController.from_dict(design.controller.to_dict())
    got = np.sort_complex(close_loop(plant, ctrl).poles)
    np.testing.assert_allclose(got, np.sort_complex(design.poles), rtol=1e-8, atol=1e-10)


def test_first_order_and_exact_m_agree_close_and_diverge_apart():
    """m_ij from the first-order ΔG vs the exact G_j - G_i on the square lateral plant.

    The first-order ΔG misses terms of second order in ΔA, ΔB, so the relative difference of
    the two m(ω) grows linearly with the spacing: x4 spacing → about x4 difference.
    """
    w = np.logspace(-2, 2, 9)
    lin_i = _lin(500.0, 10000.0)
    template = plant_template(lateral_plant(lin_i))
    pi = physical_plant(lin_i, template)
    rel = {}
    for dv in (1.0, 4.0, 16.0, 200.0):
        pj = physical_plant(_lin(500.0 + dv, 10000.0), template)
        pv = parameter_variation(_abcd(pi), _abcd(pj), w)
        rel[dv] = float(np.max(np.abs(pv.m_first_order - pv.m_exact) / pv.m_exact))
    assert rel[1.0] < 0.01
    assert 3.0 < rel[4.0] / rel[1.0] < 5.0
    assert 3.0 < rel[16.0] / rel[4.0] < 5.0
    assert rel[200.0] > 0.2


def test_coarse_grid_fails_the_first_order_bound_and_refinement_fixes_it():
    kw = {"vt_fps": (500.0, 700.0), "alt_ft": (0.0,), "nonsquare_rule": "additive",
          "min_spacing_vt_fps": 25.0}  # fmt: skip
    coarse = run_schedule(_settings(refine=False, **kw))
    assert not coarse.passed
    assert any(not c.first_order.passed for c in coarse.pairs)
    assert coarse.unresolved and "refinement off" in coarse.unresolved[0]
    refined = run_schedule(_settings(refine=True, **kw))
    assert refined.rounds >= 1 and len(refined.schedule.vt_fps) > 2
    spacing = np.diff(refined.schedule.vt_fps)
    assert spacing.min() >= 25.0
    if refined.passed:
        assert all(c.first_order.passed and c.exact.passed for c in refined.pairs)
    else:
        assert any("minimum spacing" in u for u in refined.unresolved)
    # the pair that failed on the coarse grid is gone, and the new pairs have better margins
    worst_coarse = min(c.first_order.worst_margin_db for c in coarse.pairs)
    assert min(c.first_order.worst_margin_db for c in refined.pairs) > worst_coarse


@pytest.mark.slow
def test_results_do_not_depend_on_workers(result_3x2):
    res1, _ = result_3x2
    res2 = run_schedule(_settings(), workers=2)
    d1 = to_jsonable(res1.to_dict())
    d2 = to_jsonable(res2.to_dict())
    d1.pop("plots")
    d2.pop("plots")
    assert d1 == d2


def test_model_form_check_against_jsbsim():
    res = run_schedule(_settings(vt_fps=(500.0,), alt_ft=(10000.0,), model_form=True))
    (p,) = res.points
    mf = p.to_dict()["model_form"]
    assert mf["trimmed"], mf["message"]
    # the two F-16 models differ: the exact-ΔG bound is finite and the JSBSim plant is
    # closed with the CasADi-point controller
    assert np.isfinite(mf["check"]["worst_margin_db"])
    assert isinstance(mf["exact"]["stable"], bool)
    assert p.model_form_passed == mf["exact"]["stable"]  # non-square: exact decides


@pytest.mark.slow
def test_square_plant_multiplicative_bound_matches_independent_computation():
    """Lateral turn coordinator (aileron, rudder → φ, β: square): m_ij = σ_max((G_j - G_i) G_i^-1)
    and σ_max(T_i) against python-control's own interconnection of the design's loop."""
    import control

    from flightval.analysis.sigma import singular_values
    from flightval.checks import design_loop

    w = np.logspace(-1, 1, 5)
    res = run_schedule(
        ScheduleSettings(
            vt_fps=(500.0, 520.0),
            alt_ft=(0.0,),
            recipe="lateral_ltr",
            omega_rps=tuple(w),
            refine=False,
        )
    )
    assert all(p.ok for p in res.points)
    c = next(p for p in res.pairs if p.i == (500.0, 0.0))
    assert c.kind == "multiplicative" and c.note == ""
    d_i = design_recipe("lateral_ltr", _lin(500.0, 0.0))
    d_j = design_recipe("lateral_ltr", _lin(520.0, 0.0))
    (gi, ki), (gj, _) = design_loop(d_i), design_loop(d_j)
    gi_ss, gj_ss, k_ss = control.ss(*gi), control.ss(*gj), control.ss(*ki)

    def resp(sys):
        return np.moveaxis(sys.frequency_response(w).complex, -1, 0)

    g_i, g_j = resp(gi_ss), resp(gj_ss)
    m_exact = singular_values((g_j - g_i) @ np.linalg.inv(g_i))[:, 0]
    np.testing.assert_allclose(c.m_exact, m_exact, rtol=1e-8)
    t = control.feedback(gi_ss * k_ss, np.eye(2))
    np.testing.assert_allclose(c.sigma_q, singular_values(resp(t))[:, 0], rtol=1e-8)
    expected_db = -20 * np.log10(np.max(c.sigma_q * m_exact))
    assert c.exact.worst_margin_db == pytest.approx(expected_db, rel=1e-9)


def test_untrimmable_point_is_reported_and_left_out():
    # 150 ft/s at 40 000 ft cannot be trimmed level (needs more lift than the tables give)
    res = run_schedule(_settings(vt_fps=(150.0, 500.0), alt_ft=(0.0, 40000.0), refine=False))
    bad = [p for p in res.points if not p.ok]
    assert [(p.vt_fps, p.alt_ft) for p in bad] == [(150.0, 40000.0)]
    assert "trim did not converge" in bad[0].message
    # the two pairs that touch the missing node are not checked; the other two both ways
    assert len(res.pairs) == 4
    assert all((150.0, 40000.0) not in (c.i, c.j) for c in res.pairs)
    assert np.isnan(res.schedule.gains["k_q"][0, 1])
    looked = res.schedule.lookup(150.0, 40000.0)
    assert "missing_corner" in looked.flags
    # A node that cannot be designed is a hole in the schedule: it fails, as `flightval run`
    # fails an untrimmable point, and says which node and why.
    assert not res.passed
    assert any("vt 150 ft/s, alt 40000 ft not designed" in u for u in res.unresolved)
    assert all(c.passed for c in res.pairs)  # the pairs that were checked still pass


def test_estimator_recipe_has_no_loop_to_check():
    res = run_schedule(_settings(vt_fps=(500.0,), alt_ft=(0.0,), recipe="aoa_estimator"))
    (p,) = res.points
    assert not p.ok and p.message.startswith("not a feedback controller")
    assert res.pairs == () and res.passed and "estimator" in res.note
