"""Flights across the envelope: the scheduled pitch CAS with flight-path / altitude hold and
autothrottle (flightval.design.autopilot) and the scheduled lateral LQG/LTR, flown from 400 to
600 ft/s while climbing from 1000 to 9000 ft in moderate Dryden gusts on both models, with the
limits monitored along the way (flightval.simulate.monitor).

Bounds (the flight's requirements, stated here):

- no departure (``DepartureLimits``), alpha and nz inside ``FlightLimits()`` (the F-16's
  angle-of-attack limiter 25 deg, -5 deg below; load factor -3 .. +9 g);
- no surface at its position or rate limit, throttle never at 0 or 1;
- tracking: max |r - y| within 10 % and RMS within 5 % of the commanded change (200 ft/s of
  speed, 8000 ft of altitude);
- continuity of the scheduled controller: where (vt, alt) moves to another cell of the grid
  (other stations in the bilinear blend), no surface command jumps by more than its rate limit
  allows in one controller period (rate x dt).
"""

from __future__ import annotations

import numpy as np
import pytest

from flightval.conventions import STATE_INDEX
from flightval.design.autopilot import OUTER_REFERENCES, autopilot_gains, with_autopilot
from flightval.design.controller import combine_controllers
from flightval.design.recipes import design_recipe
from flightval.simulate import (
    ControllerSchedule,
    SimConfig,
    make_gust,
    simulate_casadi,
    simulate_jsbsim,
)
from flightval.simulate.commands import Ramp, Step, Tabulated, Transition, reference_sequence
from flightval.simulate.config import SURFACES
from flightval.simulate.monitor import FlightLimits, cell_changes, monitor_run, schedule_cells
from flightval.simulate.runner import _stations_for
from flightval.trim import FlightCondition

VT_GRID = (400.0, 500.0, 600.0)
ALT_GRID = (0.0, 10000.0)
START = FlightCondition(vt_fps=400.0, alt_ft=1000.0, xcg=0.35)
DV, DH = 200.0, 8000.0
COMMANDS = (
    Transition("vt", DV, 5.0, 65.0, 10.0),
    Transition("alt", DH, 5.0, 65.0, 10.0),
)
CFG = SimConfig(duration_s=70.0)


# --- commands ------------------------------------------------------------------------------


def test_transition_is_continuous_and_its_rate_is_its_derivative():
    c = Transition("alt", 8000.0, 5.0, 65.0, 10.0)
    t = np.arange(0.0, 70.0, 0.01)
    s, r = c.sample(t), c.rate(t)
    assert s[0] == 0.0 and s[-1] == pytest.approx(8000.0)
    assert c.peak_rate == pytest.approx(8000.0 / 50.0)
    # value and rate continuous: no step larger than the peak rate (acceleration) allows
    assert np.max(np.abs(np.diff(s))) <= c.peak_rate * 0.01 + 1e-9
    assert np.max(np.abs(np.diff(r))) <= c.peak_rate / 10.0 * 0.01 + 1e-9
    np.testing.assert_allclose(np.gradient(s, t)[1:-1], r[1:-1], atol=c.peak_rate * 0.02)
    np.testing.assert_allclose(np.trapezoid(r, t), 8000.0, rtol=1e-4)
    with pytest.raises(Exception, match="blend_s"):
        Transition("alt", 1.0, 5.0, 6.0, 0.8)


def test_rate_feed_forward_references_carry_the_command_derivative():
    t = np.arange(0.0, 4.0, 0.5)
    names = ("vt", "vt_rate", "q")
    cmds = [Ramp("vt", 10.0, 1.0, 3.0), Step("q", 0.1, 1.0), Tabulated("vt", (0.0, 4.0), (0, 8))]
    ref = reference_sequence(cmds, names, np.array([500.0, 0.0, 0.0]), t)
    np.testing.assert_allclose(ref[:, 0], 500.0 + np.clip(t - 1.0, 0, 2) * 10.0 + 2.0 * t)
    np.testing.assert_allclose(ref[:, 1], np.where((t >= 1.0) & (t < 3.0), 10.0, 0.0) + 2.0)
    np.testing.assert_allclose(ref[:, 2], np.where(t >= 1.0, 0.1, 0.0))
    with pytest.raises(Exception, match="no such reference"):
        reference_sequence([Step("vt_rate", 1.0)], names, np.zeros(3), t)


# --- the outer loops -----------------------------------------------------------------------


def test_outer_loops_compose_with_the_cas_as_documented(f16, nominal_trim):
    lin = f16.linearize(nominal_trim)
    cas = design_recipe("pitch_rate_cas", lin).controller
    g = autopilot_gains(lin)
    ap = with_autopilot(cas, g)
    assert ap.commands == (*cas.commands, "throttle")
    assert set(OUTER_REFERENCES) <= set(ap.references)
    # independent: drive the CAS's q reference with the outer law and compare (static part
    # and the integrator input of the altitude error)
    rng = np.random.default_rng(3)
    v = rng.standard_normal(len(ap.inputs))
    x = rng.standard_normal(ap.n_states)
    val = dict(zip(ap.inputs, v, strict=True))
    nc = cas.n_states
    e_h = val["ref:alt"] - val["alt"]
    e_v = val["ref:vt"] - val["vt"]
    gamma_c = val["ref:gamma"] + g.ff_gamma_per_alt_rate * val["ref:alt_rate"]
    gamma_c += g.k_h * e_h + g.k_hi * x[nc]
    q_ref = val["ref:q"] + g.k_gamma * (gamma_c - (val["theta"] - val["alpha"]))
    v_cas = np.array([val[m] for m in cas.measurements] + [q_ref])
    elev = cas.C @ x[:nc] + cas.D @ v_cas
    thr = g.k_v * e_v + g.k_vi * x[nc + 1]
    thr += g.ff_throttle_per_vt_rate * val["ref:vt_rate"]
    thr += g.ff_throttle_per_alt_rate * val["ref:alt_rate"]
    np.testing.assert_allclose(ap.C @ x + ap.D @ v, [elev[0], thr], rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose((ap.A @ x + ap.B @ v)[:nc], cas.A @ x[:nc] + cas.B @ v_cas)
    np.testing.assert_allclose((ap.A @ x + ap.B @ v)[nc:], [e_h, e_v])
    # gains from the linear model: the speed loop's crossover at 0.3 rad/s
    i = lin.states.index
    x_thr = lin.A[i("vt"), i("power")] * lin.B[i("power"), 0] / -lin.A[i("power"), i("power")]
    assert g.k_v * x_thr == pytest.approx(0.3)
    assert g.ff_throttle_per_vt_rate == pytest.approx(1.0 / x_thr)


# --- the flight across the envelope -----------------------------------------------------------


@pytest.fixture(scope="module")
def schedule(f16) -> ControllerSchedule:
    """Pitch CAS + outer loops and lateral LQG/LTR at each node (CasADi linearisations)."""

    def node(vt, alt):
        trim = f16.trim(FlightCondition(vt_fps=vt, alt_ft=alt, xcg=0.35))
        lin = f16.linearize(trim)
        pitch = with_autopilot(
            design_recipe("pitch_rate_cas", lin).controller, autopilot_gains(lin)
        )
        lateral = design_recipe("lateral_ltr", lin).controller
        return combine_controllers([pitch, lateral]), trim

    return ControllerSchedule.from_callable(node, VT_GRID, ALT_GRID)


@pytest.fixture(scope="module")
def gust():
    return make_gust(500.0, 5000.0, CFG, seed=1, intensity="moderate")


@pytest.fixture(scope="module")
def flights(f16, schedule, gust):
    start = f16.trim(START)
    return {
        "casadi": simulate_casadi(f16, start, schedule, CFG, commands=COMMANDS, gust=gust, seed=1),
        # JSBSim's stations about its own trims at the nodes (blended like the CasADi loop's)
        "jsbsim": simulate_jsbsim(
            None, START, schedule, CFG, commands=COMMANDS, gust=gust, seed=1, node_trims="own"
        ),
    }


@pytest.mark.parametrize("model", ["casadi", "jsbsim"])
def test_flight_across_the_envelope_stays_within_its_limits(flights, model):
    r = flights[model]
    rep = monitor_run(r, ("vt", "alt"))
    assert not r.departed, r.departure_reason
    assert r.n == CFG.n_steps
    assert rep.within_limits and rep.limits == FlightLimits()
    assert all(v == 0.0 for v in rep.position_saturation_s.values())
    assert all(v == 0.0 for v in rep.rate_saturation_s.values())
    assert rep.throttle_saturation_s == 0.0
    vt, alt = rep.tracking_of("vt"), rep.tracking_of("alt")
    assert vt.max_abs < 0.10 * DV and vt.rms < 0.05 * DV
    assert alt.max_abs < 0.10 * DH and alt.rms < 0.05 * DH
    # the flight covers the grid's speeds and crosses the altitude band
    x = r.x
    assert x[0, STATE_INDEX["vt"]] == pytest.approx(400.0, abs=1.0)
    assert x[-1, STATE_INDEX["vt"]] == pytest.approx(600.0, abs=0.10 * DV)
    assert x[-1, STATE_INDEX["alt"]] == pytest.approx(9000.0, abs=0.10 * DH)
    # the lateral loops hold wings level in the gusts
    assert np.max(np.abs(x[:, STATE_INDEX["beta"]])) < np.radians(5.0)
    assert np.max(np.abs(x[:, STATE_INDEX["phi"]])) < np.radians(10.0)
    # the logs carry the gains as scheduled: k_gamma follows the recorded (vt, alt)
    kg = r.channels()["/controller/gains"]["k_gamma"]
    assert np.ptp(kg) > 0.05


@pytest.mark.parametrize("model", ["casadi", "jsbsim"])
def test_scheduled_command_is_continuous_where_the_cells_change(flights, model):
    r = flights[model]
    ks = cell_changes(r, VT_GRID, ALT_GRID)
    cells = schedule_cells(r.signal("vt"), VT_GRID)
    assert ks.size >= 1 and cells[0] == 0 and cells[-1] == 1  # crosses 500 ft/s
    step_allowed = np.asarray(CFG.actuators.rate_limits_dps) * CFG.dt_s
    for k in ks:
        jump = np.abs(r.u_cmd[k, 1:] - r.u_cmd[k - 1, 1:])
        assert np.all(jump <= step_allowed), (k, jump, step_allowed)


def test_casadi_loop_blends_as_the_stations_do_at_the_cell_change(f16, schedule, flights):
    """Independent of the compiled loop: the logged command at the cell change is the
    blended discrete controller's, and weights of the previous sample change it by far less
    than one rate-limited step (the blend is continuous in (vt, alt))."""
    r = flights["casadi"]
    start = f16.trim(START)
    st = _stations_for(
        lambda t: f16.evaluate(t.x, t.u, None, t.condition.xcg)[1], schedule, start, CFG
    )
    step_allowed = np.asarray(CFG.actuators.rate_limits_dps) * CFG.dt_s
    surf = [1 + i for i in range(len(SURFACES))]  # (throttle, *SURFACES) columns of u_cmd

    def command(k, w):
        _, _, cd, dd, y_trim, u_trim, r_trim, _ = st.blend(w)
        v = np.concatenate([r.measured[k] - y_trim, r.reference[k] - r_trim])
        return u_trim + st.S_cmd @ (cd @ r.controller_state[k] + dd @ v)

    for k in cell_changes(r, VT_GRID, ALT_GRID):
        w_now = st.weights(r.x[k, STATE_INDEX["vt"]], r.x[k, STATE_INDEX["alt"]])
        w_prev = st.weights(r.x[k - 1, STATE_INDEX["vt"]], r.x[k - 1, STATE_INDEX["alt"]])
        u_now = command(k, w_now)
        np.testing.assert_allclose(u_now[surf], r.u_cmd[k, surf], atol=1e-9)
        assert np.all(np.abs(u_now[surf] - command(k, w_prev)[surf]) < 0.05 * step_allowed)


def test_jsbsim_stations_take_jsbsim_own_node_trims(schedule):
    """node_trims='own': the throttle at the first sample is the bilinear blend of JSBSim's
    node trim throttles at the start (vt, alt) (the speed error is 0 there)."""
    from flightval.models.jsbsim_f16 import JSBSimF16

    jsb = JSBSimF16(dt_s=CFG.jsbsim_step_s)
    thr = {
        (v, a): float(jsb.session(jsb.trim(START.with_(vt_fps=v, alt_ft=a))).trim_controls[0])
        for v in VT_GRID
        for a in ALT_GRID
    }
    w_alt = START.alt_ft / ALT_GRID[1]
    expect = (1 - w_alt) * thr[(400.0, 0.0)] + w_alt * thr[(400.0, 10000.0)]
    cfg = SimConfig(duration_s=0.5)
    own = simulate_jsbsim(jsb, START, schedule, cfg, node_trims="own")
    start = simulate_jsbsim(jsb, START, schedule, cfg)
    assert own.u_cmd[0, 0] == pytest.approx(expect, abs=1e-9)
    assert abs(start.u_cmd[0, 0] - expect) > 1e-4  # the start trim's throttle differs
    with pytest.raises(Exception, match="node_trims"):
        simulate_jsbsim(jsb, START, schedule, cfg, node_trims=())
