"""Nonlinear runs of dispersed aircraft: the CasADi parameter vector p in the compiled loop,
the simulation-side parameters (actuator bandwidth and delay, sensor bias and noise) and the
parameter sampler (docs/uncertainty.md, "Nonlinear runs")."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest
import scipy.stats

from flightval.design.controller import LinearController
from flightval.models.parameters import casadi_index, nominal_vector, parameter_vector
from flightval.models.session import ModelSession
from flightval.simulate import SensorSpec, SimConfig, Step, make_gust, simulate_casadi
from flightval.simulate.casadi_loop import CompiledLoop, loop_dims, pack_parameters
from flightval.simulate.config import ActuatorSpec, with_simulation_parameters
from flightval.simulate.handmade import pitch_rate_pi
from flightval.simulate.runner import _stations_for
from flightval.uncertainty import Dispersion, sample_parameters, split_parameters

CTRL = pitch_rate_pi()
#: Open loop: elevator [deg] = 1 x the q reference [rad/s]; alpha and q measured, gains 0.
OPEN = LinearController(
    A=np.zeros((1, 1)),
    B=np.zeros((1, 3)),
    C=np.zeros((1, 1)),
    D=np.array([[0.0, 0.0, 1.0]]),
    measurements=("alpha", "q"),
    references=("q",),
    commands=("elevator",),
    state_names=("none",),
    name="open-loop elevator command",
)


def _gusty_run(f16, trim, p=None, session=None):
    cfg = SimConfig(duration_s=2.0, sensors=SensorSpec(noise_std={"q": 1e-3}))
    return simulate_casadi(
        f16,
        trim,
        CTRL,
        cfg,
        commands=[Step("q", 0.02, 0.5)],
        gust=make_gust(502.0, 0.0, cfg, seed=3),
        seed=4,
        session=session,
        p=p,
    )


def test_nominal_p_flies_the_nominal_loop(f16, nominal_trim):
    """p = None and p = nominal_vector() give the same run, and the same as the loop built
    from the nominal model function (the loop before p was an input) within 1e-12."""
    a = _gusty_run(f16, nominal_trim)
    b = _gusty_run(f16, nominal_trim, p=nominal_vector())
    np.testing.assert_array_equal(a.x, b.x)
    np.testing.assert_array_equal(a.u_cmd, b.u_cmd)
    # the loop compiled from the p-free nominal function (substituted constants)
    cfg = SimConfig(duration_s=2.0)
    st = _stations_for(lambda t: f16.evaluate(t.x, t.u, None, 0.35)[1], CTRL, nominal_trim, cfg)
    dims = loop_dims(st, cfg)
    z0 = np.zeros(dims.n_carry)
    z0[:13], z0[13:16], z0[16] = nominal_trim.x, nominal_trim.u[1:], nominal_trim.u[0]
    seq = np.zeros((dims.n_seq, cfg.n_steps))
    seq[2, 50:] = 3.0  # a 3 ft/s vertical gust step
    par = pack_parameters(st, cfg, 0.35, dims)
    old, _ = CompiledLoop(f16.function, dims, None, "gcc", chunk=100).run(z0, seq, par)
    new, _ = CompiledLoop(f16.function_p, dims, None, "gcc", chunk=100).run(z0, seq, par)
    scale = np.maximum(np.abs(old).max(axis=1, keepdims=True), 1.0)
    assert np.max(np.abs(new - old) / scale) < 1e-12  # measured 8e-21


def test_one_compiled_loop_flies_every_parameter_sample(f16, nominal_trim):
    """Dispersed aircraft are flown by the session's one compiled loop (p is a runtime
    input); each holds its own trim, which the nominal loop would not."""
    cond = nominal_trim.condition
    with ModelSession() as s:
        runs = {}
        for k in (0.9, 1.1):
            p = parameter_vector({"mass": k, "cm_static": 2.0 - k})
            trim = f16.trim(cond, p=p)
            cfg = SimConfig(duration_s=2.0)
            runs[k] = (trim, simulate_casadi(f16, trim, CTRL, cfg, session=s, p=p))
        loops = [key for key in s._cached if key[0] == "casadi_loop"]
        assert len(loops) == 1
        # the dispersed aircraft fly from their own equilibria: no drift
        for trim, r in runs.values():
            assert np.max(np.abs(r.x[:, [1, 4, 7]] - trim.x[[1, 4, 7]])) < 1e-8
        # the dispersed trim flown as the nominal aircraft is not an equilibrium
        trim_hi = runs[1.1][0]
        r_nom = simulate_casadi(f16, trim_hi, CTRL, SimConfig(duration_s=2.0), session=s)
        assert np.max(np.abs(r_nom.x[:, 1] - trim_hi.x[1])) > 1e-4
        assert runs[1.1][1].info["parameters"][casadi_index("mass")] == pytest.approx(1.1)


def _open_loop(f16, trim, cfg, **kw):
    return simulate_casadi(f16, trim, OPEN, cfg, commands=[Step("q", 1.0, 0.1)], **kw)


def test_command_delay_of_one_period_shifts_the_surfaces_by_one_period(f16, nominal_trim):
    base_cfg = SimConfig(duration_s=0.5)
    base = _open_loop(f16, nominal_trim, base_cfg)
    late_cfg = replace(base_cfg, actuators=ActuatorSpec(delay_s=0.01))
    assert late_cfg.command_delay_steps == 1
    late = _open_loop(f16, nominal_trim, late_cfg)
    # the controller's commands are the same; the surfaces follow them one period later
    np.testing.assert_array_equal(late.u_cmd, base.u_cmd)
    np.testing.assert_allclose(late.surfaces_deg[1:], base.surfaces_deg[:-1], rtol=0, atol=1e-12)
    assert np.max(np.abs(base.surfaces_deg[:, 0] - base.surfaces_deg[0, 0])) > 0.5
    # a loop with room for 3 periods flies 1 the same (the capacity is structure, not delay)
    roomy = _open_loop(
        f16, nominal_trim, replace(base_cfg, actuators=ActuatorSpec(delay_s=0.01, max_delay_s=0.03))
    )
    np.testing.assert_array_equal(roomy.surfaces_deg, late.surfaces_deg)
    # quantisation: rounded to the nearest controller period
    assert replace(base_cfg, actuators=ActuatorSpec(delay_s=0.014)).command_delay_steps == 1
    assert replace(base_cfg, actuators=ActuatorSpec(delay_s=0.016)).command_delay_steps == 2


@pytest.mark.parametrize("k", [0.5, 1.5])
def test_bandwidth_multiplier_sets_the_actuator_time_constant(f16, nominal_trim, k):
    """A 1 deg elevator step command: the surface follows 1 - exp(-omega k t), time constant
    1/(omega k); RK4 at a 1 ms plant step: within 1e-6 deg of the analytic response."""
    cfg = with_simulation_parameters(
        SimConfig(duration_s=0.5, plant_substeps=10), {"actuator_bandwidth": k}
    )
    omega = ActuatorSpec().bandwidth_rps * k
    assert cfg.actuators.bandwidth_rps == pytest.approx(omega)
    r = _open_loop(f16, nominal_trim, cfg)
    k0 = 10  # the step at 0.1 s
    t = r.t_s[k0:] - r.t_s[k0]
    response = r.surfaces_deg[k0:, 0] - r.surfaces_deg[0, 0]
    np.testing.assert_allclose(response, 1.0 - np.exp(-omega * t), rtol=0, atol=1e-6)


def test_sensor_bias_shows_in_the_measured_signal(f16, nominal_trim):
    cfg = SimConfig(duration_s=0.3)
    base = _open_loop(f16, nominal_trim, cfg)
    biased_cfg = with_simulation_parameters(
        replace(cfg, sensors=SensorSpec(bias={"q": 0.002})), {"sensor_bias": 0.01}
    )
    biased = _open_loop(f16, nominal_trim, biased_cfg)
    np.testing.assert_allclose(biased.measured - base.measured, [[0.01, 0.012]] * 30, atol=1e-15)
    np.testing.assert_array_equal(biased.x, base.x)  # open loop: the bias does not act


def test_noise_multiplier_scales_the_sensor_noise(f16, nominal_trim):
    cfg = SimConfig(duration_s=0.3, sensors=SensorSpec(noise_std={"q": 1e-3}))
    a = _open_loop(f16, nominal_trim, cfg, seed=7)
    b = _open_loop(
        f16, nominal_trim, with_simulation_parameters(cfg, {"sensor_noise": 2.5}), seed=7
    )
    np.testing.assert_allclose(b.noise, 2.5 * a.noise, rtol=1e-15)
    assert np.std(a.noise[:, 1]) > 5e-4


def test_jsbsim_applies_the_same_delay_and_bias(nominal_trim):
    from flightval.simulate import simulate_jsbsim

    cfg = SimConfig(duration_s=0.4)
    kw = {"commands": [Step("q", 1.0, 0.1)]}
    base = simulate_jsbsim(None, nominal_trim.condition, OPEN, cfg, **kw)
    cfg2 = with_simulation_parameters(cfg, {"actuator_delay_s": 0.02, "sensor_bias": 0.01})
    late = simulate_jsbsim(None, nominal_trim.condition, OPEN, cfg2, **kw)
    np.testing.assert_array_equal(late.u_cmd, base.u_cmd)
    np.testing.assert_allclose(late.measured[0] - base.measured[0], [0.01, 0.01], atol=1e-12)
    # JSBSim's surfaces follow the command 2 periods (0.02 s) later
    moved = [
        int(np.argmax(np.abs(r.surfaces_deg[:, 0] - r.surfaces_deg[0, 0]) > 1e-3))
        for r in (base, late)
    ]
    assert moved[1] == moved[0] + 2


def test_simulation_parameters_are_checked():
    from flightval.errors import InputError

    cfg = SimConfig()
    with pytest.raises(InputError, match="allowed"):
        with_simulation_parameters(cfg, {"mass": 1.1})
    with pytest.raises(InputError, match="> 0"):
        with_simulation_parameters(cfg, {"actuator_bandwidth": 0.0})
    # a negative delay is clipped to none
    assert with_simulation_parameters(cfg, {"actuator_delay_s": -0.01}).actuators.delay_s == 0.0
    p, sim = split_parameters({"mass": 1.1, "sensor_bias": 0.01})
    assert p is not None and p[casadi_index("mass")] == 1.1 and sim == {"sensor_bias": 0.01}
    assert split_parameters({"sensor_noise": 2.0})[0] is None


def _clipped_normal_moments(c: float) -> tuple[float, float]:
    """Mean and standard deviation of a standard normal clipped to [-c, c]."""
    phi, tail = scipy.stats.norm.pdf(c), scipy.stats.norm.sf(c)
    var = (1.0 - 2.0 * tail) - 2.0 * c * phi + 2.0 * c * c * tail
    return 0.0, math.sqrt(var)


def test_sampler_moments_and_reproducibility():
    disp = (
        Dispersion("cm_static", "uniform", half_width=0.2),
        Dispersion("mass", "gaussian", sigma=0.02),
        Dispersion("xcg_shift", "gaussian", sigma=0.01),
        Dispersion("actuator_delay_s", "uniform", half_width=0.01),
    )
    n = 20000
    root = np.random.SeedSequence(11)
    draws = [sample_parameters(disp, np.random.SeedSequence(11, spawn_key=(k,))) for k in range(n)]
    v = {d.name: np.array([s[d.name] for s in draws]) for d in disp}
    # uniform on nominal +- half-width: mean, std h/sqrt(3); Gaussian clipped at 3 sigma
    # (std 0.9975 sigma): means within 4 standard errors, std within 3 %
    expect = {
        "cm_static": (1.0, 0.2 / math.sqrt(3.0)),
        "mass": (1.0, 0.02 * _clipped_normal_moments(3.0)[1]),
        "xcg_shift": (0.0, 0.01 * _clipped_normal_moments(3.0)[1]),
        "actuator_delay_s": (0.0, 0.01 / math.sqrt(3.0)),
    }
    for name, (mean, std) in expect.items():
        assert abs(v[name].mean() - mean) < 4.0 * std / math.sqrt(n), name
        assert v[name].std(ddof=1) == pytest.approx(std, rel=0.03), name
        lo, hi = next(d for d in disp if d.name == name).value_bounds(3.0)
        assert v[name].min() >= lo and v[name].max() <= hi
    assert np.any(v["mass"] == 1.06)  # clipped at the box (P(|z| > 3) = 0.27 %)
    # reproducible, and a parameter's value does not depend on the others dispersed
    again = sample_parameters(disp, np.random.SeedSequence(11, spawn_key=(5,)))
    assert again == draws[5]
    alone = sample_parameters(disp[1:2], np.random.SeedSequence(11, spawn_key=(5,)))
    assert alone == {"mass": draws[5]["mass"]}
    assert sample_parameters(disp, root) == sample_parameters(disp, 11)
    assert root.n_children_spawned == 0  # the seed is not changed
