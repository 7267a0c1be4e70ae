"""Stability-margin requirements (MIL-F-9490D) and multiloop disk margins, as verdicts.

References are independent of the code under test: python-control's ``stability_margins`` and
``disk_margins`` (SLICOT AB13MD), Routh–Hurwitz limits and closed-loop poles, the analytic
loop-at-a-time result of the spinning satellite (Skogestad & Postlethwaite, Multivariable
Feedback Control, 2nd ed., Example 3.12: each loop broken alone is 1/s) and μ of rank-one
matrices.
"""

from __future__ import annotations

import math
import warnings

import control
import numpy as np
import pytest
from slycot import ab13md

from flightval.analysis.examples import random_stable, two_input_example
from flightval.analysis.margins import disk_margin_to_gain_phase
from flightval.analysis.shaping import add_integrators, with_precompensator
from flightval.errors import InputError
from flightval.requirements.disk_margins import disk_margin_curve
from flightval.requirements.margins import (
    DEFAULT_DISK_ALPHA,
    broken_loop_margins,
    disk_alpha_gain_db,
    disk_alpha_phase_deg,
    disk_margin_verdicts,
    margin_requirements,
    margin_verdicts,
    mu_diagonal_upper_bound,
    multiloop_disk_margin,
    multiloop_disk_margin_from_loop,
    scalar_loop_margins,
)
from flightval.requirements.plots import plot_disk_margins

DB2 = 20 * math.log10(2.0)


def _abcd(sys) -> tuple[np.ndarray, ...]:
    s = control.ss(sys)
    return (s.A, s.B, s.C, s.D)


def _gain(k: float, n: int = 1) -> tuple[np.ndarray, ...]:
    """A static compensator as (A, B, C, D) with no states (as ``design_loop`` may give)."""
    return (np.zeros((0, 0)), np.zeros((0, n)), np.zeros((n, 0)), k * np.eye(n))


def _python_control_margins(loop):
    with warnings.catch_warnings():
        warnings.filterwarnings("ignore", message="stability_margins: Falling back")
        return control.stability_margins(loop)


def _closed_loop_stable(loop, k: float) -> bool:
    cl = control.feedback(k * control.ss(loop), 1)
    return bool(np.all(np.linalg.eigvals(cl.A).real < 0))


def _pm40_loop():
    """G = 1/(s(s+1)) under the gain k that puts the crossover at ω_c = tan 50°: PM = 40°."""
    wc = math.tan(math.radians(50.0))
    return control.tf([1.0], [1.0, 1.0, 0.0]), wc * math.sqrt(1 + wc * wc), wc


# --- 1. loop-at-a-time classical margins ---------------------------------------------------


@pytest.mark.parametrize(
    ("num", "den", "gm", "w180"),
    [
        ([10.0], [1.0, 6.0, 5.0, 0.0], 3.0, math.sqrt(5.0)),  # 10/(s(s+1)(s+5)), Routh
        ([4.0], [1.0, 3.0, 3.0, 1.0], 2.0, math.sqrt(3.0)),  # 4/(s+1)^3: |l(j√3)| = 4/8
        ([2.0], [1.0, 3.0, 3.0, 1.0], 4.0, math.sqrt(3.0)),
    ],
)
def test_siso_margins_match_python_control(num, den, gm, w180) -> None:
    loop = control.tf(num, den)
    m = scalar_loop_margins(loop)
    gm_c, pm_c, _, wpc_c, wgc_c, _ = _python_control_margins(loop)
    assert m.closed_loop_stable
    assert m.gain_margin_up_db == pytest.approx(20 * math.log10(gm_c), rel=1e-6)
    assert m.gain_margin_up_db == pytest.approx(20 * math.log10(gm), rel=1e-9)
    assert m.omega_gain_margin_up_rps == pytest.approx(wpc_c, rel=1e-6)
    assert m.omega_gain_margin_up_rps == pytest.approx(w180, rel=1e-9)
    assert m.gain_margin_down_db == math.inf and math.isnan(m.omega_gain_margin_down_rps)
    assert m.phase_margin_deg == pytest.approx(pm_c, rel=1e-6)
    assert m.omega_phase_margin_rps == pytest.approx(wgc_c, rel=1e-6)
    assert m.gain_margin_db == m.gain_margin_up_db
    # The margins are where the loop really goes unstable: just inside / outside the gain.
    assert _closed_loop_stable(loop, gm * (1 - 1e-6))
    assert not _closed_loop_stable(loop, gm * (1 + 1e-6))


def test_double_integrator_loop_has_no_spurious_phase_crossing() -> None:
    # l = (s+1)/s² has phase -180° + atan(ω) > -180° for every ω > 0: gain may be raised or
    # lowered without limit (closed-loop poles of s² + ks + k stay in the LHP for all k > 0).
    # From a state-space realisation python-control reports a phase crossing at ω ≈ 0 with
    # gm ≈ 1e-16 (the -180° asymptote, -300 dB); no margin must be reported.
    loop = control.ss(control.tf([1.0, 1.0], [1.0, 0.0, 0.0]))
    gm_c, *_ = _python_control_margins(loop)
    m = scalar_loop_margins(loop)
    assert m.gain_margin_up_db == math.inf and m.gain_margin_down_db == math.inf
    assert m.phase_crossings_rps == ()
    assert gm_c < 1e-6 or math.isinf(gm_c)  # the artefact (or none), not a real margin
    wc = math.sqrt((1 + math.sqrt(5)) / 2)  # |l(jω)| = 1: ω⁴ = ω² + 1
    assert m.omega_phase_margin_rps == pytest.approx(wc, rel=1e-9)
    assert m.phase_margin_deg == pytest.approx(math.degrees(math.atan(wc)), rel=1e-9)


def test_downward_gain_margin_of_conditionally_stable_loop() -> None:
    # l = (s+1)²/s³: phase -270° + 2 atan(ω) crosses -180° at ω = 1 with |l(j)| = 2. The
    # closed loop s³ + k s² + 2k s + k is stable for k > 1/2 only (Routh): the gain may be
    # halved (-6.02 dB), never reduced further, and raised without limit.
    loop = control.tf([1.0, 2.0, 1.0], [1.0, 0.0, 0.0, 0.0])
    m = scalar_loop_margins(loop)
    assert m.closed_loop_stable
    assert m.gain_margin_up_db == math.inf
    assert m.gain_margin_down_db == pytest.approx(DB2, rel=1e-9)
    assert m.omega_gain_margin_down_rps == pytest.approx(1.0, rel=1e-9)
    assert m.gain_margin_db == pytest.approx(DB2, rel=1e-9)
    assert _closed_loop_stable(loop, 0.5 * (1 + 1e-6))
    assert not _closed_loop_stable(loop, 0.5 * (1 - 1e-6))
    gm_c, pm_c, *_ = _python_control_margins(loop)
    assert gm_c == pytest.approx(0.5, rel=1e-6)
    assert m.phase_margin_deg == pytest.approx(pm_c, rel=1e-6)


def test_unstable_plant_has_both_upward_and_downward_margin() -> None:
    # l = 8/((s-1)(s+2)(s+3)); closed loop s³ + 4s² + s + (k - 6): stable for 6 < k < 10
    # (Routh). Upward: 10/8 at the phase crossing ω = 1 (l(j) = -8/10). Downward: 6/8 at
    # ω = 0 (l(0) = -8/6, a true crossing of the negative real axis).
    den = np.polymul([1.0, -1.0], np.polymul([1.0, 2.0], [1.0, 3.0]))
    loop = control.tf([8.0], den)
    m = scalar_loop_margins(loop)
    assert m.closed_loop_stable
    assert m.gain_margin_up_db == pytest.approx(20 * math.log10(10 / 8), rel=1e-9)
    assert m.omega_gain_margin_up_rps == pytest.approx(1.0, rel=1e-9)
    assert m.gain_margin_down_db == pytest.approx(20 * math.log10(8 / 6), rel=1e-9)
    assert m.omega_gain_margin_down_rps == 0.0
    assert m.gain_margin_db == m.gain_margin_up_db  # 1.94 dB < 2.50 dB
    for k, stable in ((6.0 * 1.001, True), (6.0 * 0.999, False), (9.99, True), (10.01, False)):
        assert _closed_loop_stable(control.tf([1.0], den), k) is stable


def test_unstable_closed_loop_has_zero_margins() -> None:
    # 20/(s+1)³ is beyond its gain margin of 8: closed loop unstable.
    loop = control.tf([20.0], [1.0, 3.0, 3.0, 1.0])
    m = scalar_loop_margins(loop)
    assert not m.closed_loop_stable
    assert m.gain_margin_db == 0.0 and m.phase_margin_deg == 0.0
    assert m.gain_factors == pytest.approx((0.4,), rel=1e-9)  # the crossing is still reported


def test_spinning_satellite_each_broken_loop_is_an_integrator() -> None:
    # G = 1/(s² + a²) [[s - a², a(s+1)], [-a(s+1), s - a²]], K = I: with one loop broken and
    # the other closed the loop is exactly 1/s, so GM = ∞ both ways, PM = 90° at 1 rad/s in
    # each loop, at the input and the output, although the loops are strongly coupled.
    a = 10.0
    d = [1.0, 0.0, a * a]
    g = control.ss(control.tf([[[1.0, -a * a], [a, a]], [[-a, -a], [1.0, -a * a]]], [[d, d]] * 2))
    for at in ("input", "output"):
        ms = broken_loop_margins(g, ["u1", "u2"], at=at)
        assert [m.name for m in ms] == ["u1", "u2"] and [m.channel for m in ms] == [0, 1]
        for m in ms:
            assert m.closed_loop_stable and m.at == at
            assert m.gain_margin_up_db == math.inf and m.gain_margin_down_db == math.inf
            assert m.phase_margin_deg == pytest.approx(90.0, abs=1e-8)
            assert m.omega_phase_margin_rps == pytest.approx(1.0, rel=1e-9)
    vs = margin_verdicts(_abcd(g), _gain(1.0, 2), ["u1", "u2"], ["y1", "y2"])
    assert all(v.passed for v in vs)


def test_coupled_triangular_loop_breaks_to_its_diagonal() -> None:
    # L = [[l1, 1/(s+1)], [0, l2]]: breaking loop i with the other closed leaves exactly l_i
    # (the coupling term L12 L21 vanishes), with l1 = 10/(s(s+1)(s+5)) (GM 3 at √5) and
    # l2 = 4/(s+1)³ (GM 2 at √3).
    l1 = control.tf([10.0], [1.0, 6.0, 5.0, 0.0])
    l2 = control.tf([4.0], [1.0, 3.0, 3.0, 1.0])
    # Built block by block: python-control's MIMO tf → ss (a minimal realisation by SLICOT
    # TD04AD) perturbs the triple pole of l2 by ~1e-6, which would blur the reference.
    coupling = control.ss([], [], [], [[1.0], [0.0]]) * control.ss(control.tf([1.0], [1.0, 1.0]))
    big = control.append(control.ss(l1), control.ss(l2)) + coupling * control.ss(
        [], [], [], [[0.0, 1.0]]
    )
    m1, m2 = broken_loop_margins(big, ["pitch", "roll"])
    assert 10 ** (m1.gain_margin_up_db / 20) == pytest.approx(3.0, rel=1e-8)
    assert m1.omega_gain_margin_up_rps == pytest.approx(math.sqrt(5.0), rel=1e-8)
    assert 10 ** (m2.gain_margin_up_db / 20) == pytest.approx(2.0, rel=1e-8)
    assert m2.omega_gain_margin_up_rps == pytest.approx(math.sqrt(3.0), rel=1e-8)
    assert m1.phase_margin_deg == pytest.approx(_python_control_margins(l1)[1], rel=1e-6)
    assert m2.phase_margin_deg == pytest.approx(_python_control_margins(l2)[1], rel=1e-6)


# --- 2. MIL-F-9490D verdicts ---------------------------------------------------------------


def test_phase_margin_of_40_deg_fails_by_5_deg() -> None:
    g, k, wc = _pm40_loop()
    vs = {v.name: v for v in margin_verdicts(_abcd(g), _gain(k), ["elevator"], ["q"])}
    assert set(vs) == {
        "margin_gain_input_elevator",
        "margin_phase_input_elevator",
        "margin_gain_output_q",
        "margin_phase_output_q",
    }
    for at in ("input_elevator", "output_q"):
        ph = vs[f"margin_phase_{at}"]
        assert not ph.passed and ph.status == "FAIL"
        assert ph.measured == pytest.approx(40.0, abs=1e-6)
        assert ph.margin == pytest.approx(-5.0, abs=1e-6)
        assert ph.required == 45.0 and ph.unit == "deg" and ph.comparison == ">="
        assert ph.details["omega_crossover_rps"] == pytest.approx(wc, rel=1e-8)
        assert ph.source == "MIL-F-9490D 3.1.3.6 (Table III)"
        # The phase never crosses -180° (it tends to it): infinite gain margin, passes.
        gm = vs[f"margin_gain_{at}"]
        assert gm.passed and gm.measured == math.inf and gm.unit == "dB" and gm.required == 6.0
        assert gm.to_dict()["measured_text"] == "inf"
    assert "broken at the plant input" in vs["margin_phase_input_elevator"].requirement
    assert "broken at the plant output" in vs["margin_phase_output_q"].requirement
    assert ">= 45 deg" in vs["margin_phase_output_q"].requirement


def test_gain_verdict_takes_the_smaller_of_upward_and_downward() -> None:
    # Unstable plant l = 8/((s-1)(s+2)(s+3)): 1.94 dB upward at 1 rad/s, 2.50 dB downward
    # at DC. Both fail 6 dB; the verdict measures the smaller one and carries both.
    den = np.polymul([1.0, -1.0], np.polymul([1.0, 2.0], [1.0, 3.0]))
    g = control.tf([1.0], den)
    v = margin_verdicts(_abcd(g), _gain(8.0), ["u"], ["y"], points=("input",))[0]
    assert v.name == "margin_gain_input_u" and not v.passed
    assert v.measured == pytest.approx(20 * math.log10(10 / 8), rel=1e-9)
    assert v.margin == pytest.approx(v.measured - 6.0, rel=1e-12)
    assert v.details["gain_margin_down_db"] == pytest.approx(20 * math.log10(8 / 6), rel=1e-9)
    assert v.details["omega_gain_margin_up_rps"] == pytest.approx(1.0, rel=1e-9)
    assert v.details["omega_gain_margin_down_rps"] == 0.0
    assert "min(upward, downward) >= 6 dB" in v.requirement


def test_band_rule_picks_table_iii_margins_by_crossover_frequency() -> None:
    # l = 0.1/(s(10s+1)(5s+1)): phase crossover 1/√50 rad/s (0.0225 Hz), GM = 15/(50·0.1) = 3;
    # gain crossover ≈ 0.09 rad/s: both below 0.06 Hz → 4.5 dB / 30°.
    slow = control.tf([0.1], np.polymul([10.0, 1.0], [5.0, 1.0, 0.0]))
    req = margin_requirements(bands=True, structural_mode_hz=5.0)
    gm, pm = margin_verdicts(_abcd(slow), _gain(1.0), ["u"], ["y"], req, points=("input",))
    assert gm.required == 4.5 and pm.required == 30.0
    assert gm.measured == pytest.approx(20 * math.log10(3.0), rel=1e-9)
    assert gm.details["omega_gain_margin_up_rps"] / (2 * math.pi) < 0.06
    assert pm.details["omega_crossover_rps"] / (2 * math.pi) < 0.06
    assert pm.measured == pytest.approx(_python_control_margins(slow)[1], rel=1e-6)
    assert "low band" in pm.requirement
    # Without bands the same loop is held to 6 dB / 45°.
    gm6, pm45 = margin_verdicts(_abcd(slow), _gain(1.0), ["u"], ["y"], points=("input",))
    assert gm6.required == 6.0 and pm45.required == 45.0
    # 10/(s(s+1)(s+5)): crossovers 1.23 rad/s (0.195 Hz) and √5 rad/s (0.356 Hz). Above a
    # 0.1 Hz structural mode → 8 dB / 60°; below a 5 Hz one → 6 dB / 45°.
    fast = _abcd(control.tf([10.0], [1.0, 6.0, 5.0, 0.0]))
    req_hi = margin_requirements(bands=True, structural_mode_hz=0.1)
    hi = margin_verdicts(fast, _gain(1.0), ["u"], ["y"], req_hi, points=("input",))
    assert [v.required for v in hi] == [8.0, 60.0]
    mid = margin_verdicts(fast, _gain(1.0), ["u"], ["y"], req, points=("input",))
    assert [v.required for v in mid] == [6.0, 45.0]
    assert mid[0].passed and mid[0].measured == pytest.approx(20 * math.log10(3.0), rel=1e-9)
    assert req.band(0.06 * 2 * math.pi * 0.999) == "low" and req.band(2 * math.pi) == "mid"


def test_unstable_closed_loop_fails_every_margin_verdict() -> None:
    g = _abcd(control.tf([20.0], [1.0, 3.0, 3.0, 1.0]))
    vs = margin_verdicts(g, _gain(1.0), ["u"], ["y"]) + disk_margin_verdicts(g, _gain(1.0))
    assert len(vs) == 8
    for v in vs:
        assert not v.passed and v.measured == 0.0 and "unstable" in v.note


def test_margin_requirements_are_validated() -> None:
    r = margin_requirements()
    assert (r.gain_db, r.phase_deg, r.bands, r.structural_mode_hz) == (6.0, 45.0, False, 0.0)
    with pytest.raises(InputError):
        margin_requirements(gain_db=0.0)
    with pytest.raises(InputError):
        margin_requirements(phase_deg=200.0)
    with pytest.raises(InputError):
        margin_requirements(structural_mode_hz=-1.0)
    g, k, _ = _pm40_loop()
    with pytest.raises(InputError):
        margin_verdicts(_abcd(g), _gain(k), ["a", "b"], ["q"])  # two names for one input
    with pytest.raises(InputError):
        margin_verdicts(_abcd(g), _gain(k), ["a"], ["q"], points=("middle",))


# --- 3. disk margins -----------------------------------------------------------------------

W_GRID = np.logspace(-2, 2, 801)


def _coupled_loops():
    gi = add_integrators(with_precompensator(two_input_example(), np.diag([2.0, 20.0])))
    return {
        "random 2x2": random_stable(3, 4, 2, 2, d=False),
        "integrating 2x2": control.ss(control.ss([], [], [], [[3.0, 1.0], [-0.5, 2.0]]) * gi),
        "random 3x3": random_stable(1, 4, 3, 3, d=False),
    }


@pytest.mark.parametrize("name", ["random 2x2", "integrating 2x2", "random 3x3"])
def test_loop_independent_disk_margin_matches_python_control(name: str) -> None:
    loop = _coupled_loops()[name]
    dm = multiloop_disk_margin_from_loop(loop, W_GRID)
    alpha_c, dgm_c, dpm_c = control.disk_margins(loop, W_GRID)
    assert dm.closed_loop_stable and dm.n_loops == loop.noutputs
    assert dm.loop_independent_grid_alpha == pytest.approx(alpha_c, rel=1e-4)
    assert disk_alpha_gain_db(dm.loop_independent_grid_alpha) == pytest.approx(dgm_c, rel=1e-4)
    assert disk_alpha_phase_deg(dm.loop_independent_grid_alpha) == pytest.approx(dpm_c, rel=1e-4)
    # Refining the peak between grid points can only find a larger μ, i.e. a smaller α.
    assert dm.loop_independent_alpha <= dm.loop_independent_grid_alpha * (1 + 1e-12)
    assert dm.loop_independent_alpha == pytest.approx(alpha_c, rel=1e-3)
    # A full complex perturbation includes the diagonal ones: its α can only be smaller.
    assert dm.full_complex_alpha <= dm.loop_independent_alpha


@pytest.mark.parametrize(("name", "ratio"), [("random 2x2", 1.15), ("random 3x3", 1.3)])
def test_full_complex_disk_margin_is_clearly_conservative_for_coupled_loops(name, ratio) -> None:
    loop = _coupled_loops()[name]
    dm = multiloop_disk_margin_from_loop(loop, W_GRID)
    assert dm.loop_independent_alpha > ratio * dm.full_complex_alpha
    # python-control's value sits with the diagonal model, not with the full-complex one.
    alpha_c, _, _ = control.disk_margins(loop, W_GRID)
    assert alpha_c > ratio * dm.full_complex_alpha
    # The peak is inside the grid (not at an end), so the refinement had a bracket.
    assert W_GRID[0] < dm.loop_independent_omega_rps < W_GRID[-1]


def test_single_loop_disk_margins_coincide() -> None:
    # One loop: a diagonal 1x1 perturbation is a full one; both equal the analytic value of
    # L = 4/(s+1)² (α = 2/max|S - T|, max at ω² = 1 + √20).
    loop = control.tf([4.0], [1.0, 2.0, 1.0])
    x = 1 + math.sqrt(20.0)
    alpha = 2.0 / math.sqrt((x * x + 10 * x + 9) / (x * x - 6 * x + 25))
    dm = multiloop_disk_margin(_abcd(loop), _gain(1.0), "input")
    assert dm.loop_independent_alpha == pytest.approx(dm.full_complex_alpha, rel=1e-9)
    assert dm.loop_independent_alpha == pytest.approx(alpha, rel=1e-9)
    assert dm.loop_independent_omega_rps == pytest.approx(math.sqrt(x), rel=1e-4)
    v = disk_margin_verdicts(_abcd(loop), _gain(1.0), ("input",))[0]
    assert v.details["full_complex_alpha"] == pytest.approx(v.details["alpha"], rel=1e-9)


def test_disk_of_six_db_is_half_to_double_gain_and_37_deg() -> None:
    a = DEFAULT_DISK_ALPHA
    assert a == pytest.approx(0.667, abs=5e-4)
    assert disk_alpha_gain_db(a) == pytest.approx(DB2, rel=1e-12)
    assert disk_alpha_phase_deg(a) == pytest.approx(math.degrees(math.atan2(3.0, 4.0)), rel=1e-12)
    assert disk_alpha_phase_deg(a) == pytest.approx(36.87, abs=5e-3)
    # The disk {(1 + δ/2)/(1 - δ/2): |δ| ≤ α} sampled: real range [0.5, 2], and ±36.87° at
    # unit gain.
    th = np.linspace(0.0, 2 * math.pi, 200001)
    f = (1 + a / 2 * np.exp(1j * th)) / (1 - a / 2 * np.exp(1j * th))
    assert f.real.min() == pytest.approx(0.5, rel=1e-9) and f.real.max() == pytest.approx(2.0)
    unit = np.abs(np.abs(f) - 1) < 1e-4
    assert np.degrees(np.abs(np.angle(f[unit]))).max() == pytest.approx(36.87, abs=1e-2)
    lo, hi, pm = disk_margin_to_gain_phase(a)
    assert (lo, hi) == pytest.approx((0.5, 2.0), rel=1e-12) and pm == pytest.approx(36.8699, 1e-5)


def test_disk_verdicts_judge_the_loop_independent_value_by_default() -> None:
    gi = add_integrators(with_precompensator(two_input_example(), np.diag([2.0, 20.0])))
    g, k = _abcd(gi), _abcd(control.ss([], [], [], [[3.0, 1.0], [-0.5, 2.0]]))
    vs = {v.name: v for v in disk_margin_verdicts(g, k, omega_rps=W_GRID)}
    assert set(vs) == {
        "disk_margin_input_gain",
        "disk_margin_input_phase",
        "disk_margin_output_gain",
        "disk_margin_output_phase",
    }
    dm_in = multiloop_disk_margin(g, k, "input", W_GRID)
    gv, pv = vs["disk_margin_input_gain"], vs["disk_margin_input_phase"]
    assert gv.unit == "dB" and pv.unit == "deg"
    assert gv.required == pytest.approx(DB2, rel=1e-12)
    assert pv.required == pytest.approx(36.8699, rel=1e-5)
    a = dm_in.loop_independent_alpha
    assert gv.measured == pytest.approx(20 * math.log10((2 + a) / (2 - a)), rel=1e-12)
    assert pv.measured == pytest.approx(math.degrees(2 * math.atan(a / 2)), rel=1e-12)
    assert gv.passed is (a >= 2 / 3) and pv.passed is (a >= 2 / 3)
    assert gv.details["full_complex_alpha"] == pytest.approx(dm_in.full_complex_alpha)
    assert "independent complex gains" in gv.requirement and "input" in gv.requirement
    assert "MIL-F-9490D" in gv.source and "Blight" in gv.source
    # Judging the full-complex value: same names, the smaller α, the other one in details.
    fc = {v.name: v for v in disk_margin_verdicts(g, k, judged="full_complex", omega_rps=W_GRID)}
    fv = fc["disk_margin_input_gain"]
    assert fv.measured == pytest.approx(disk_alpha_gain_db(dm_in.full_complex_alpha))
    assert fv.measured < gv.measured
    assert fv.details["loop_independent_alpha"] == pytest.approx(a)
    assert "full complex" in fv.requirement
    with pytest.raises(InputError):
        disk_margin_verdicts(g, k, alpha_required=2.5)


def test_disk_verdict_fails_below_six_db_disk() -> None:
    # 4/(s+1)³ meets a 6 dB classical gain margin exactly (GM = 2), but its disk margin is
    # α ≈ 0.38 < 2/3: simultaneous gain and phase variation erodes it.
    loop = control.tf([4.0], [1.0, 3.0, 3.0, 1.0])
    gv, pv = disk_margin_verdicts(_abcd(loop), _gain(1.0), ("output",), omega_rps=W_GRID)
    alpha_c, _, _ = control.disk_margins(loop, W_GRID)
    assert alpha_c < 2 / 3
    assert not gv.passed and not pv.passed
    grid_alpha = gv.details["disk_margin"]["loop_independent"]["grid_alpha"]
    assert grid_alpha == pytest.approx(alpha_c, rel=1e-6)
    assert gv.details["alpha"] <= grid_alpha  # refined between the grid points
    assert gv.margin < 0 and pv.margin < 0


# --- μ with diagonal complex blocks -----------------------------------------------------


@pytest.mark.parametrize("k", [2, 3, 4])
def test_mu_of_rank_one_matrix_is_exact(k: int) -> None:
    # M = u vᴴ: μ_Δ(M) = Σ |u_i v_i| for diagonal complex Δ (Cauchy–Schwarz on ‖Du‖‖D⁻¹v‖),
    # attained by the D-scaling, while σ̄(M) = |u||v| is larger.
    rng = np.random.default_rng(k)
    u = rng.standard_normal(k) + 1j * rng.standard_normal(k)
    v = rng.standard_normal(k) + 1j * rng.standard_normal(k)
    m = np.outer(u, v.conj())
    mu, d = mu_diagonal_upper_bound(m)
    assert mu == pytest.approx(float(np.sum(np.abs(u * v))), rel=1e-6)
    assert mu < np.linalg.norm(u) * np.linalg.norm(v)
    dm = np.diag(d) @ m @ np.diag(1 / d)
    assert np.linalg.norm(dm, 2) == pytest.approx(mu, rel=1e-12)


def test_mu_bound_matches_slicot_ab13md_on_random_matrices() -> None:
    rng = np.random.default_rng(7)
    for k in (2, 3):
        for _ in range(10):
            m = rng.standard_normal((k, k)) + 1j * rng.standard_normal((k, k))
            ref = ab13md(m, np.ones(k, dtype=int), 2 * np.ones(k, dtype=int))[0]
            mu, _ = mu_diagonal_upper_bound(m)
            assert mu == pytest.approx(ref, rel=1e-5)
            # Bracketed by the spectral radius and σ̄ (both bound μ).
            assert max(abs(np.linalg.eigvals(m))) <= mu * (1 + 1e-9)
            assert mu <= np.linalg.norm(m, 2) * (1 + 1e-12)


# --- the real F-16 pitch-rate CAS (design_loop tuples) -----------------------------------


def test_pitch_rate_cas_margins_on_the_f16(f16, nominal_trim) -> None:
    from flightval.analysis.loops import loop_systems
    from flightval.checks import design_loop
    from flightval.design.recipes import design_recipe

    # Stevens & Lewis pitch-rate CAS gains (k_alpha, k_q, k_I), as in tests/test_checks.py.
    design = design_recipe(
        "pitch_rate_cas", f16.linearize(nominal_trim), gains=(-0.0807, -0.475, 1.361)
    )
    g, k = design_loop(design)
    inputs, outputs = list(design.plant.commands), list(design.plant.raw_outputs)
    vs = {v.name: v for v in margin_verdicts(g, k, inputs, outputs)}
    assert set(vs) == {
        f"margin_{kind}_{at}_{n}"
        for kind in ("gain", "phase")
        for at, names in (("input", inputs), ("output", outputs))
        for n in names
    }
    # One actuator: the input loop is SISO, python-control's margins are the reference.
    gm_c, pm_c, _, _, wgc_c, _ = _python_control_margins(loop_systems(g, k, "input").L)
    ph = vs["margin_phase_input_elevator"]
    assert ph.measured == pytest.approx(pm_c, rel=1e-6)
    assert ph.details["omega_crossover_rps"] == pytest.approx(wgc_c, rel=1e-6)
    assert vs["margin_gain_input_elevator"].measured == pytest.approx(20 * math.log10(gm_c))
    # Disk margins: one input loop → both models coincide; at the two-output break they need
    # not, and the diagonal model can only be less conservative.
    d_in = multiloop_disk_margin(g, k, "input")
    d_out = multiloop_disk_margin(g, k, "output")
    assert d_in.loop_independent_alpha == pytest.approx(d_in.full_complex_alpha, rel=1e-7)
    assert d_out.n_loops == len(outputs) == 2
    assert d_out.full_complex_alpha <= d_out.loop_independent_alpha
    out_l = loop_systems(g, k, "output").L
    alpha_c, _, _ = control.disk_margins(out_l, W_GRID)
    assert multiloop_disk_margin(g, k, "output", W_GRID).loop_independent_grid_alpha == (
        pytest.approx(alpha_c, rel=1e-4)
    )


# --- 4. disk margins over frequency (the report's margins plot) ------------------------------


def test_disk_margin_curve_of_a_first_order_loop_is_analytic() -> None:
    # L = 2/(s+1): S - 1/2 = (s - 1)/(2(s + 3)), so α(ω) = 2 sqrt(ω² + 9) / sqrt(ω² + 1).
    loop = control.ss(control.tf([2.0], [1.0, 1.0]))
    c = disk_margin_curve(loop, np.eye(1), "output", W_GRID)
    exact = 2.0 * np.sqrt(W_GRID**2 + 9.0) / np.sqrt(W_GRID**2 + 1.0)
    np.testing.assert_allclose(c.loop_independent_alpha, exact, rtol=1e-9)
    np.testing.assert_allclose(c.full_complex_alpha, exact, rtol=1e-9)


def test_disk_margin_curve_of_an_unstable_loop_is_zero_everywhere(tmp_path, monkeypatch) -> None:
    # L = 0.5/(s - 1) in negative feedback: 1 + L = 0 at s = 1 - 0.5 = 0.5 > 0, unstable
    # (while |S - 1/2| is finite on jω, so a curve from S alone would look healthy).
    loop = control.ss(control.tf([0.5], [1.0, -1.0]))
    poles = control.feedback(loop, 1.0).poles()
    np.testing.assert_allclose(poles, [0.5], rtol=1e-12)
    c = disk_margin_curve(loop, np.eye(1), "output", W_GRID)
    assert c.closed_loop_stable is False
    np.testing.assert_array_equal(c.loop_independent_alpha, np.zeros(W_GRID.size))
    np.testing.assert_array_equal(c.full_complex_alpha, np.zeros(W_GRID.size))
    assert multiloop_disk_margin_from_loop(loop, W_GRID).loop_independent_alpha == 0.0
    stable = disk_margin_curve(control.ss(control.tf([2.0], [1.0, 1.0])), np.eye(1), "output")
    assert stable.closed_loop_stable is True
    # The plot draws it at 0 dB and says so in the legend.
    from matplotlib.figure import Figure

    seen: list[Figure] = []
    save = Figure.savefig

    def keep(fig: Figure, *args, **kwargs):
        seen.append(fig)
        return save(fig, *args, **kwargs)

    monkeypatch.setattr(Figure, "savefig", keep)
    plot_disk_margins({"casadi output": c}, 2.0 / 3.0, tmp_path / "disk.png", "unstable")
    ax = seen[0].axes[0]
    labels = [t.get_text() for t in ax.get_legend().get_texts()]
    assert "casadi output (closed loop unstable)" in labels
    np.testing.assert_array_equal(ax.get_lines()[0].get_ydata(), np.zeros(W_GRID.size))


def test_disk_alpha_gain_db_of_an_array_is_the_scalar_elementwise() -> None:
    a = np.array([-1.0, 0.0, math.nan, 1e-3, 2.0 / 3.0, 1.0, 1.999, 2.0, 3.0, math.inf])
    db = disk_alpha_gain_db(a)
    assert isinstance(db, np.ndarray) and db.shape == a.shape
    np.testing.assert_allclose(db, [disk_alpha_gain_db(float(x)) for x in a], rtol=1e-14)
    assert db[4] == pytest.approx(DB2, rel=1e-12)


@pytest.mark.parametrize("name", ["random 2x2", "integrating 2x2", "random 3x3"])
def test_disk_margin_curve_never_overstates_the_judged_margins(name: str) -> None:
    loop = _coupled_loops()[name]
    k = loop.noutputs
    c = disk_margin_curve(loop, np.eye(k), "output", W_GRID)
    dm = multiloop_disk_margin_from_loop(loop, W_GRID)
    # The curve's minimum is a lower bound of the μ-based margin and close to it (Perron
    # scaling is near-optimal), and the full-complex curve's minimum is the H∞ value on the grid.
    assert c.loop_independent_alpha.min() <= dm.loop_independent_grid_alpha * (1 + 1e-9)
    assert c.loop_independent_alpha.min() == pytest.approx(dm.loop_independent_alpha, rel=0.05)
    assert c.full_complex_alpha.min() == pytest.approx(dm.full_complex_alpha, rel=1e-3)
    assert np.all(c.full_complex_alpha <= c.loop_independent_alpha * (1 + 1e-12))


def test_disk_margin_plot_is_written(tmp_path) -> None:
    loop = _coupled_loops()["random 2x2"]
    c = disk_margin_curve(loop, np.eye(2), "output", W_GRID)
    out = plot_disk_margins({"example output": c}, 2.0 / 3.0, tmp_path / "disk.png", "example")
    assert out.stat().st_size > 5000
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
