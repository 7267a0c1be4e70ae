"""Flying qualities (MIL-F-8785C / MIL-HDBK-1797, Class IV): Level tables at their edges, modes of
analytic closed loops, CAP, low-order equivalent systems and the verdicts."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from flightval.errors import InputError
from flightval.linearize import identify_modes
from flightval.requirements.flying_qualities import (
    G0_FPS2,
    assess_flying_qualities,
    cap_level,
    control_anticipation_parameter,
    dutch_roll_level,
    dutch_roll_wn_level,
    dutch_roll_zeta_level,
    dutch_roll_zeta_wn_level,
    equivalent_delay_level,
    fit_pitch_loes,
    flying_qualities_verdicts,
    identify_flying_modes,
    loes_mismatch,
    loes_omega_grid,
    n_alpha_g_per_rad,
    phugoid_level,
    pitch_loes_response,
    roll_tau_level,
    short_period_level,
    short_period_wn_level,
    short_period_zeta_level,
    spiral_level,
    time_to_double_s,
)
from flightval.serialize import to_jsonable

# -- analytic closed loops ----------------------------------------------------------------------


def _pair(wn: float, zeta: float) -> np.ndarray:
    """x1' = x2, x2' = -wn² x1 - 2 zeta wn x2: poles of s² + 2 zeta wn s + wn²."""
    return np.array([[0.0, 1.0], [-(wn**2), -2.0 * zeta * wn]])


def _closed_loop(names, blocks, coupling=0.05, seed=1):
    """Block-diagonal modes on the named states, mixed by a dense similarity T (same poles)."""
    idx = {n: i for i, n in enumerate(names)}
    d = np.zeros((len(names), len(names)))
    for states, blk in blocks:
        ii = [idx[s] for s in states]
        d[np.ix_(ii, ii)] = blk
    t = np.eye(len(names)) + coupling * np.random.default_rng(seed).standard_normal(d.shape)
    return t @ d @ np.linalg.inv(t)


NAMES = (
    "vt", "alpha", "beta", "phi", "theta", "psi", "p", "q", "r",
    "elevator_actuator", "q_integral", "aileron_actuator", "rudder_actuator",
)  # fmt: skip
TRUTH = {"sp": (3.2, 0.62), "ph": (0.07, 0.08), "dr": (2.6, 0.31), "roll": -2.5, "spiral": -0.03}
BLOCKS = [
    (("alpha", "q"), _pair(*TRUTH["sp"])),
    (("vt", "theta"), _pair(*TRUTH["ph"])),
    (("beta", "r"), _pair(*TRUTH["dr"])),
    (("p",), [[TRUTH["roll"]]]),
    (("phi",), [[TRUTH["spiral"]]]),
    (("psi",), [[-0.001]]),
    (("elevator_actuator",), [[-20.2]]),
    (("q_integral",), [[-0.8]]),
    (("aileron_actuator",), [[-20.5]]),
    (("rudder_actuator",), [[-21.0]]),
]


@pytest.fixture(scope="module")
def closed_loop():
    return _closed_loop(NAMES, BLOCKS)


def test_identified_modes_match_the_analytic_pairs(closed_loop):
    fm = identify_flying_modes(closed_loop, NAMES)
    for mode, key in ((fm.short_period, "sp"), (fm.phugoid, "ph"), (fm.dutch_roll, "dr")):
        wn, zeta = TRUTH[key]
        assert mode.found and mode.oscillatory
        assert mode.wn_rps == pytest.approx(wn, rel=1e-9)
        assert mode.zeta == pytest.approx(zeta, rel=1e-9)
        assert mode.t_double_s == math.inf
        assert math.isnan(mode.tau_s)
    assert "alpha+q" in fm.short_period.how and "'short period'" in fm.short_period.how
    assert "vt+theta" in fm.phugoid.how and "beta+r" in fm.dutch_roll.how
    assert fm.roll.tau_s == pytest.approx(-1.0 / TRUTH["roll"], rel=1e-9)
    assert fm.roll.eigenvalue.real == pytest.approx(TRUTH["roll"], rel=1e-9)
    assert fm.spiral.tau_s == pytest.approx(-1.0 / TRUTH["spiral"], rel=1e-9)
    assert fm.spiral.t_double_s == math.inf and not fm.spiral.oscillatory
    # participation of the airframe states only, and the full identify_modes list beside
    assert fm.short_period.participation["alpha"] + fm.short_period.participation["q"] > 0.9
    assert "elevator_actuator" not in fm.short_period.participation
    assert len(fm.modes) == len(identify_modes(closed_loop, NAMES))
    json.dumps(fm.to_dict())


def test_identification_is_independent_of_units_and_state_order(closed_loop):
    # vt in kt instead of ft/s, angles in deg (diagonal similarity), states reversed
    scale = np.ones(len(NAMES))
    scale[NAMES.index("vt")] = 1 / 1.68781
    for s in ("alpha", "beta", "phi", "theta", "p", "q", "r"):
        scale[NAMES.index(s)] = 180 / math.pi
    a = np.diag(scale) @ closed_loop @ np.diag(1 / scale)
    order = list(reversed(range(len(NAMES))))
    fm = identify_flying_modes(a[np.ix_(order, order)], [NAMES[i].upper() for i in order])
    ref = identify_flying_modes(closed_loop, NAMES)
    for m, r in zip(fm.present(), ref.present(), strict=True):
        assert m.name == r.name
        np.testing.assert_allclose(m.eigenvalues, r.eigenvalues, rtol=1e-9)


def test_short_period_found_when_filter_states_dominate_its_eigenvector():
    names = ["vt", "alpha", "theta", "q", "filter_1", "filter_2"]
    d = np.zeros((6, 6))
    d[np.ix_([1, 3], [1, 3])] = _pair(3.0, 0.6)
    d[np.ix_([0, 2], [0, 2])] = _pair(0.08, 0.1)
    d[4:, 4:] = _pair(15.0, 0.5)
    t = np.eye(6)
    t[3, 4], t[3, 5], t[4, 3] = 2.0, 0.2, 0.6
    a = t @ d @ np.linalg.inv(t)
    # identify_modes groups the short period with the filter ('other') and calls the phugoid
    # the short period; the airframe participation over all poles does not
    assert next(m for m in identify_modes(a, names) if m.name == "short period").wn < 0.1
    fm = identify_flying_modes(a, names)
    assert fm.short_period.wn_rps == pytest.approx(3.0, rel=1e-9)
    assert fm.short_period.zeta == pytest.approx(0.6, rel=1e-9)
    assert "identify_modes: 'other'" in fm.short_period.how
    assert fm.phugoid.wn_rps == pytest.approx(0.08, rel=1e-9)


def test_overdamped_phugoid_is_reported_with_zeta_one():
    names = ["vt", "alpha", "theta", "q", "elevator_actuator"]
    a = _closed_loop(
        names,
        [
            (("alpha", "q"), _pair(4.0, 0.7)),
            (("vt", "theta"), [[-0.05, 0.0], [0.3, -0.2]]),
            (("elevator_actuator",), [[-20.2]]),
        ],
    )
    ph = identify_flying_modes(a, names).phugoid
    assert ph.found and not ph.oscillatory
    assert ph.zeta == 1.0
    assert ph.wn_rps == pytest.approx(0.1, rel=1e-9)  # sqrt(0.05 * 0.2)
    assert sorted(ev.real for ev in ph.eigenvalues) == pytest.approx([-0.2, -0.05], rel=1e-9)
    assert "overdamped phugoid" in ph.note and "equivalent ζ = 1.25" in ph.note
    assert phugoid_level(ph.zeta, ph.t_double_s) == 1


def test_diverging_short_period_and_unstable_spiral():
    names = ["alpha", "q", "beta", "phi", "p", "r"]
    sp = [[0.1, 0.0], [1.0, -1.9]]  # real poles +0.1 and -1.9 (relaxed static stability)
    a = _closed_loop(
        names,
        [
            (("alpha", "q"), sp),
            (("beta", "r"), _pair(2.0, 0.2)),
            (("p",), [[-3.0]]),
            (("phi",), [[0.05]]),
        ],
    )
    fm = identify_flying_modes(a, names)
    assert fm.phugoid is None  # vt, theta absent
    assert fm.short_period.found and not fm.short_period.oscillatory
    assert math.isnan(fm.short_period.wn_rps) and math.isnan(fm.short_period.zeta)
    assert fm.short_period.t_double_s == pytest.approx(math.log(2) / 0.1, rel=1e-9)
    assert "aperiodic divergence" in fm.short_period.note
    t2 = fm.spiral.t_double_s
    assert t2 == pytest.approx(math.log(2) / 0.05, rel=1e-9)  # 13.86 s
    assert fm.spiral.tau_s == pytest.approx(-20.0, rel=1e-9)
    assert (spiral_level(t2, "A"), spiral_level(t2, "B"), spiral_level(t2, "C")) == (1, 2, 1)
    v = {x.name: x for x in assess_flying_qualities(fm).verdicts}
    assert not v["fq_short_period_zeta"].passed and v["fq_short_period_zeta"].details["level"] == 4
    assert v["fq_spiral_t2_s"].passed


def test_roll_spiral_oscillation_leaves_no_roll_mode():
    names = ["beta", "phi", "p", "r", "aileron_actuator"]
    a = _closed_loop(
        names,
        [
            (("beta", "r"), _pair(2.5, 0.25)),
            (("phi", "p"), _pair(0.6, 0.4)),
            (("aileron_actuator",), [[-20.2]]),
        ],
    )
    fm = identify_flying_modes(a, names)
    assert fm.dutch_roll.wn_rps == pytest.approx(2.5, rel=1e-9)
    assert not fm.roll.found and "roll-spiral" in fm.roll.note
    # No real pole is phi-dominated: the spiral requirement (no slow divergence in bank) is
    # judged on the pole set with the largest phi participation, here the stable coupled pair.
    assert fm.spiral.found and fm.spiral.t_double_s == math.inf
    assert fm.spiral.eigenvalues[0] == pytest.approx(complex(-0.24, 0.6 * math.sqrt(1 - 0.16)))
    v = {x.name: x for x in assess_flying_qualities(fm).verdicts}
    assert not v["fq_roll_tau_s"].passed and math.isnan(v["fq_roll_tau_s"].measured)


def test_modes_of_an_absent_axis_are_not_returned():
    names = ["vt", "alpha", "theta", "q"]
    a = _closed_loop(names, [(("alpha", "q"), _pair(3.0, 0.5)), (("vt", "theta"), _pair(0.1, 0.1))])
    fm = identify_flying_modes(a, names)
    assert (fm.dutch_roll, fm.roll, fm.spiral) == (None, None, None)
    assert [m.name for m in fm.present()] == ["short period", "phugoid"]
    names_v = {v.name for v in assess_flying_qualities(fm).verdicts}
    assert names_v == {
        "fq_short_period_wn_rps", "fq_short_period_zeta", "fq_phugoid_zeta", "fq_level",
    }  # fmt: skip
    with pytest.raises(InputError):
        identify_flying_modes(a, names[:3])


# -- CAP and Level boundaries -------------------------------------------------------------------


def test_cap_hand_computed():
    cap = control_anticipation_parameter(3.0, 15.0)
    assert cap == pytest.approx(0.6, rel=1e-15)
    assert cap_level(cap, "A") == 1
    assert short_period_level(3.0, 0.6, 15.0, "A") == 1
    assert short_period_level(3.0, 0.6, 40.0, "A") == 2  # CAP 0.225 < 0.28
    assert n_alpha_g_per_rad(502.0, 1.2) == pytest.approx(502.0 * 1.2 / G0_FPS2, rel=1e-15)
    assert time_to_double_s(complex(0.1, 2.0)) == pytest.approx(math.log(2) / 0.1)
    assert time_to_double_s(-0.1) == math.inf


# (value, expected Level) at every edge and just beyond, per category
SP_ZETA = {
    "A": [(1.30, 1), (1.3001, 2), (0.35, 1), (0.3499, 2), (2.0, 2), (2.0001, 3), (0.25, 2),
          (0.2499, 3), (0.15, 3), (0.1499, 4), (5.0, 3)],
    "B": [(2.0, 1), (2.0001, 3), (0.30, 1), (0.2999, 2), (0.20, 2), (0.1999, 3), (0.15, 3),
          (0.1499, 4)],
    "C": [(1.30, 1), (1.3001, 2), (0.35, 1), (0.3499, 2), (2.0, 2), (2.0001, 3), (0.25, 2),
          (0.2499, 3), (0.15, 3), (0.1499, 4)],
}  # fmt: skip
CAP = {
    "A": [(0.28, 1), (0.2799, 2), (3.6, 1), (3.6001, 2), (0.16, 2), (0.1599, 3), (10.0, 2),
          (10.001, 3)],
    "B": [(0.085, 1), (0.0849, 2), (3.6, 1), (3.6001, 2), (0.038, 2), (0.0379, 3), (10.0, 2),
          (10.001, 3)],
    "C": [(0.16, 1), (0.1599, 2), (3.6, 1), (3.6001, 2), (0.05, 2), (0.0499, 3), (10.0, 2),
          (10.001, 3)],
}  # fmt: skip
SP_WN = {
    "A": [(1.0, 1), (0.9999, 2), (0.6, 2), (0.5999, 3), (math.nan, 4)],
    "B": [(0.01, 1), (math.nan, 4)],
    "C": [(0.87, 1), (0.8699, 2), (0.6, 2), (0.5999, 3)],
}
DR_ZETA = {
    "A": [(0.19, 1), (0.1899, 2), (0.02, 2), (0.0199, 3), (0.0, 3), (-0.0001, 4)],
    "B": [(0.08, 1), (0.0799, 2), (0.02, 2), (0.0199, 3), (0.0, 3), (-0.0001, 4)],
    "C": [(0.08, 1), (0.0799, 2), (0.02, 2), (0.0199, 3), (0.0, 3), (-0.0001, 4)],
}
DR_ZETA_WN = {
    "A": [(0.35, 1), (0.3499, 2), (0.05, 2), (0.0499, 3)],
    "B": [(0.15, 1), (0.1499, 2), (0.05, 2), (0.0499, 3)],
    "C": [(0.15, 1), (0.1499, 2), (0.05, 2), (0.0499, 3)],
}
DR_WN = {
    "A": [(1.0, 1), (0.9999, 2), (0.4, 2), (0.3999, 4)],
    "B": [(0.4, 1), (0.3999, 4)],
    "C": [(1.0, 1), (0.9999, 2), (0.4, 2), (0.3999, 4)],
}
ROLL = {
    "A": [(1.0, 1), (1.0001, 2), (1.4, 2), (1.4001, 3), (10.0, 3), (10.001, 4), (-0.5, 4)],
    "B": [(1.4, 1), (1.4001, 2), (3.0, 2), (3.0001, 3), (10.0, 3), (10.001, 4)],
    "C": [(1.0, 1), (1.0001, 2), (1.4, 2), (1.4001, 3), (10.0, 3), (10.001, 4)],
}
SPIRAL = {
    "A": [(12.0, 1), (11.999, 2), (8.0, 2), (7.999, 3), (4.0, 3), (3.999, 4), (math.inf, 1)],
    "B": [(20.0, 1), (19.999, 2), (8.0, 2), (7.999, 3), (4.0, 3), (3.999, 4), (math.inf, 1)],
    "C": [(12.0, 1), (11.999, 2), (8.0, 2), (7.999, 3), (4.0, 3), (3.999, 4), (math.nan, 4)],
}
CASES = [
    (fn, cat, x, lv)
    for fn, table in (
        (short_period_zeta_level, SP_ZETA), (cap_level, CAP), (short_period_wn_level, SP_WN),
        (dutch_roll_zeta_level, DR_ZETA), (dutch_roll_zeta_wn_level, DR_ZETA_WN),
        (dutch_roll_wn_level, DR_WN), (roll_tau_level, ROLL), (spiral_level, SPIRAL),
    )
    for cat, rows in table.items()
    for x, lv in rows
]  # fmt: skip


@pytest.mark.parametrize(("fn", "category", "value", "level"), CASES)
def test_level_boundaries_are_inclusive(fn, category, value, level):
    assert fn(value, category) == level


def test_level_boundaries_without_category():
    # Dutch roll, Cat A combat / ground attack: ζd >= 0.4 for Level 1
    assert dutch_roll_zeta_level(0.4, "A", combat=True) == 1
    assert dutch_roll_zeta_level(0.3999, "A", combat=True) == 2
    assert dutch_roll_zeta_level(0.3999, "B", combat=True) == 1  # Cat A only
    assert dutch_roll_level(3.0, 0.3, "A") == 1
    assert dutch_roll_level(3.0, 0.3, "A", combat=True) == 2
    # phugoid 3.2.1.2
    assert [phugoid_level(z) for z in (0.04, 0.0399, 0.0)] == [1, 2, 2]
    assert phugoid_level(-0.0001, 55.0) == 3
    assert phugoid_level(-0.0001, 54.999) == 4
    assert phugoid_level(-0.0001) == 4  # diverging, no time to double given
    assert phugoid_level(math.nan, 80.0) == 3  # aperiodic divergence, slow
    # equivalent time delay
    assert [equivalent_delay_level(t) for t in (0.10, 0.1001, 0.20, 0.2001, 0.25, 0.2501)] == [
        1, 2, 2, 3, 3, 4,
    ]  # fmt: skip
    with pytest.raises(InputError):
        cap_level(1.0, "D")
    with pytest.raises(InputError):
        spiral_level(-5.0)


# -- low-order equivalent systems ---------------------------------------------------------------

LOES = {"gain": 16.0 / 1.2, "wn_rps": 4.0, "zeta": 0.7, "inv_t_theta2_rps": 1.2, "tau_e_s": 0.06}


def test_loes_recovers_a_low_order_system_with_delay():
    w = loes_omega_grid()
    assert (w[0], w[-1]) == pytest.approx((0.1, 10.0))
    g = pitch_loes_response(w, **LOES)
    fit = fit_pitch_loes(w, g)
    for key, value in LOES.items():
        assert getattr(fit, key) == pytest.approx(value, rel=1e-4), key
    assert fit.mismatch < 1e-6 and fit.good_fit
    assert fit.mismatch == pytest.approx(loes_mismatch(g, fit.response()), abs=1e-12)
    # 1/Tθ2 fixed to the airframe value
    fixed = fit_pitch_loes(w, g, inv_t_theta2_fixed=1.2)
    assert fixed.inv_t_theta2_fixed and fixed.inv_t_theta2_rps == 1.2
    assert fixed.wn_rps == pytest.approx(4.0, rel=1e-4)
    assert fixed.tau_e_s == pytest.approx(0.06, rel=1e-4)
    # a negative gain is fitted as such
    assert fit_pitch_loes(w, -g).gain == pytest.approx(-LOES["gain"], rel=1e-4)
    json.dumps(to_jsonable(fit))


def test_loes_of_a_high_order_system_has_the_lags_as_delay():
    w = loes_omega_grid()
    s = 1j * w
    lags = 20.0 / (s + 20.0) * 10.0 / (s + 10.0)  # actuator and filter
    base = fit_pitch_loes(w, pitch_loes_response(w, **LOES))
    fit = fit_pitch_loes(w, pitch_loes_response(w, **LOES) * lags, wn_guess_rps=4.0)
    lag_sum = 1 / 20 + 1 / 10
    assert fit.tau_e_s == pytest.approx(LOES["tau_e_s"] + lag_sum, rel=0.3)
    # on 0.1-10 rad/s a lag T looks like a delay shorter than T
    assert 0.5 * lag_sum < fit.tau_e_s - base.tau_e_s < lag_sum
    assert fit.mismatch < 3.0 and fit.good_fit
    assert fit.wn_rps == pytest.approx(4.0, rel=0.2)


# -- verdicts -----------------------------------------------------------------------------------

ALL_NAMES = [
    "fq_short_period_wn_rps", "fq_short_period_zeta", "fq_cap", "fq_phugoid_zeta",
    "fq_dutch_roll_wn_rps", "fq_dutch_roll_zeta", "fq_dutch_roll_zeta_wn", "fq_roll_tau_s",
    "fq_spiral_t2_s", "fq_equivalent_delay_s", "fq_level",
]  # fmt: skip
LEVEL_1 = {
    "sp_wn_rps": 3.0, "sp_zeta": 0.6, "n_alpha_g_per_rad": 15.0, "phugoid_zeta": 0.1,
    "dutch_roll_wn_rps": 2.5, "dutch_roll_zeta": 0.3, "roll_tau_s": 0.5,
    "spiral_t_double_s": math.inf, "tau_e_s": 0.08,
}  # fmt: skip


def _by_name(verdicts):
    return {v.name: v for v in verdicts}


def test_verdict_names_units_and_sources():
    vs = flying_qualities_verdicts(**LEVEL_1)
    assert [v.name for v in vs] == ALL_NAMES
    assert all(v.passed for v in vs)
    v = _by_name(vs)
    assert v["fq_cap"].unit == "g^-1 s^-2" and v["fq_cap"].measured == pytest.approx(0.6)
    assert v["fq_short_period_wn_rps"].unit == "rad/s" and v["fq_roll_tau_s"].unit == "s"
    assert v["fq_short_period_zeta"].unit == "-"
    assert (
        v["fq_dutch_roll_zeta"].source == "MIL-F-8785C 3.3.1.1, Table VI (Class IV, Cat A, Level 1)"
    )
    assert v["fq_roll_tau_s"].source == "MIL-F-8785C 3.3.1.2, Table IX (Class IV, Cat A, Level 1)"
    assert v["fq_dutch_roll_zeta_wn"].measured == pytest.approx(0.75)
    assert v["fq_spiral_t2_s"].margin == math.inf
    assert all(x.details["level"] == 1 for x in vs)
    assert all(">=" in x.requirement or "<=" in x.requirement for x in vs)
    json.dumps([x.to_dict() for x in vs])


def test_two_sided_verdicts_judge_the_nearer_bound():
    v = _by_name(flying_qualities_verdicts(sp_zeta=1.25, sp_wn_rps=3.0, n_alpha_g_per_rad=15.0))
    z = v["fq_short_period_zeta"]
    assert (z.required, z.comparison, z.passed) == (1.30, "<=", True)
    assert z.margin == pytest.approx(0.05)
    assert (z.details["lower"], z.details["upper"]) == (0.35, 1.30)
    cap = v["fq_cap"]  # 0.6: nearer 0.28 than 3.6
    assert (cap.required, cap.comparison) == (0.28, ">=")
    assert cap.margin == pytest.approx(0.32)
    low = _by_name(flying_qualities_verdicts(sp_zeta=0.3))["fq_short_period_zeta"]
    assert (low.required, low.comparison, low.passed) == (0.35, ">=", False)
    assert low.margin == pytest.approx(-0.05)


def test_fq_level_fails_on_a_level_2_criterion_unless_level_2_is_required():
    # ζd 0.1 < 0.19: Level 2 (Cat A); ζd ωd = 0.4 and ωd = 4 stay Level 1
    worse = {**LEVEL_1, "dutch_roll_zeta": 0.1, "dutch_roll_wn_rps": 4.0}
    v1 = _by_name(flying_qualities_verdicts(**worse, required_level=1))
    assert not v1["fq_dutch_roll_zeta"].passed and v1["fq_dutch_roll_zeta"].details["level"] == 2
    assert not v1["fq_level"].passed
    assert (v1["fq_level"].measured, v1["fq_level"].required, v1["fq_level"].comparison) == (
        2.0, 1.0, "<=",
    )  # fmt: skip
    assert v1["fq_level"].details["worst"] == ["fq_dutch_roll_zeta"]
    v2 = _by_name(flying_qualities_verdicts(**worse, required_level=2))
    assert v2["fq_level"].passed and v2["fq_dutch_roll_zeta"].passed
    assert v2["fq_dutch_roll_zeta"].required == 0.02
    assert "Level 2" in v2["fq_dutch_roll_zeta"].source
    # the same ζd is Level 1 in Category B
    vb = _by_name(flying_qualities_verdicts(**worse, category="B"))
    assert vb["fq_level"].passed and vb["fq_dutch_roll_zeta"].required == 0.08


def test_verdict_options_and_missing_values():
    combat = _by_name(flying_qualities_verdicts(dutch_roll_zeta=0.3, combat=True))
    assert combat["fq_dutch_roll_zeta"].required == 0.4 and not combat["fq_level"].passed
    # absent values are not judged; nan is judged, fails and is Level 4
    v = _by_name(flying_qualities_verdicts(roll_tau_s=math.nan, tau_e_s=0.15))
    assert list(v) == ["fq_roll_tau_s", "fq_equivalent_delay_s", "fq_level"]
    assert not v["fq_roll_tau_s"].passed and v["fq_level"].measured == 4.0
    assert flying_qualities_verdicts() == []
    # an unstable roll mode (τR < 0) fails
    assert not flying_qualities_verdicts(roll_tau_s=-2.0)[0].passed
    # Category B has no ωsp minimum: only measured
    wn_b = flying_qualities_verdicts(sp_wn_rps=0.3, category="B")[0]
    assert wn_b.passed and wn_b.required == 0.0 and "no ωsp minimum" in wn_b.note
    # Level 3 of the phugoid bounds the time to double
    ph3 = flying_qualities_verdicts(phugoid_zeta=-0.05, phugoid_t_double_s=60.0, required_level=3)
    assert (ph3[0].unit, ph3[0].required, ph3[0].passed) == ("s", 55.0, True)
    with pytest.raises(InputError):
        flying_qualities_verdicts(sp_zeta=0.5, required_level=4)


def test_assessment_uses_the_loes_short_period(closed_loop):
    fm = identify_flying_modes(closed_loop, NAMES)
    w = loes_omega_grid()
    g = pitch_loes_response(w, **{**LOES, "tau_e_s": 0.15})
    loes = fit_pitch_loes(w, g, wn_guess_rps=fm.short_period.wn_rps)
    fq = assess_flying_qualities(fm, loes=loes, n_alpha_g_per_rad=20.0)
    v = _by_name(fq.verdicts)
    assert [x.name for x in fq.verdicts] == ALL_NAMES
    assert v["fq_short_period_wn_rps"].measured == pytest.approx(4.0, rel=1e-4)  # not 3.2 modal
    assert v["fq_equivalent_delay_s"].measured == pytest.approx(0.15, rel=1e-4)
    assert v["fq_equivalent_delay_s"].details["level"] == 2
    assert "LOES" in v["fq_short_period_zeta"].note
    assert fq.level == 2 and not fq.passed
    modal = assess_flying_qualities(fm, n_alpha_g_per_rad=20.0, required_level=2)
    assert _by_name(modal.verdicts)["fq_short_period_wn_rps"].measured == pytest.approx(3.2)
    assert "fq_equivalent_delay_s" not in _by_name(modal.verdicts) and modal.passed
    out = json.loads(json.dumps(to_jsonable(fq)))
    assert out["level"] == 2 and out["loes"]["good_fit"] is True
    assert out["modes"]["short_period"]["found"] is True
    assert [x["name"] for x in out["verdicts"]] == ALL_NAMES


@pytest.mark.parametrize("zeta, stable", [(0.6, True), (-0.1, False)])
def test_spiral_of_a_bank_holding_loop_is_judged_on_the_bank_pole_set(zeta, stable):
    """Bank-angle hold ties φ to its error integrator: no real pole is φ-dominated. The
    spiral is then judged on the pole set with the largest φ participation."""
    names = ["beta", "phi", "p", "r", "phi_error_integral", "aileron_actuator"]
    a = _closed_loop(
        names,
        [
            (("beta", "r"), _pair(3.0, 0.4)),
            (("phi", "phi_error_integral"), _pair(2.0, zeta)),
            (("p",), [[-4.0]]),
            (("aileron_actuator",), [[-20.2]]),
        ],
    )
    fm = identify_flying_modes(a, names)
    assert fm.spiral.found and "no real pole is phi-dominated" in fm.spiral.how
    lam = fm.spiral.eigenvalues[0]
    assert abs(lam) == pytest.approx(2.0, rel=1e-9)
    verdict = {v.name: v for v in assess_flying_qualities(fm).verdicts}["fq_spiral_t2_s"]
    if stable:
        assert fm.spiral.t_double_s == math.inf and verdict.passed
    else:
        t2 = math.log(2) / (0.1 * 2.0)
        assert fm.spiral.t_double_s == pytest.approx(t2, rel=1e-9) and not verdict.passed
