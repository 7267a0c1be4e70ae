"""Closed-loop runs on either model: same controller, gust history, noise and commands.

``simulate_casadi`` runs the whole loop inside one compiled CasADi function
(``flightval.simulate.casadi_loop``); ``simulate_jsbsim`` drives JSBSim's F-16 through its
stepping session with the same sampled controller, the same actuator law and the same
sequences (translational gusts only: JSBSim's rotational turbulence is read-only).
Both apply the simulation-side parameters of ``SimConfig`` alike (docs/uncertainty.md).
"""

from __future__ import annotations

import math
import time
from collections import deque
from typing import TYPE_CHECKING, Literal

import numpy as np

from flightval.conventions import OUTPUT_INDEX, STATE_INDEX, STATE_NAMES, WIND_NAMES
from flightval.design.controller import LinearController
from flightval.errors import InputError
from flightval.models.protocol import CasadiLoopModel
from flightval.models.session import ModelSession
from flightval.serialize import to_jsonable
from flightval.simulate.casadi_loop import run_casadi_loop
from flightval.simulate.commands import Command, reference_sequence
from flightval.simulate.config import SURFACES, ControllerSchedule, SimConfig
from flightval.simulate.result import DEPARTURE_REASONS, SimResult
from flightval.simulate.stations import Stations, build_stations
from flightval.trim import FlightCondition, TrimResult
from flightval.turbulence import (
    DrydenParameters,
    GustHistory,
    as_seed_sequence,
    child_seed,
    dryden_filter,
    dryden_parameters,
    generate_gusts,
)

if TYPE_CHECKING:
    from flightval.models.jsbsim_f16 import JSBSimF16

_VT, _ALPHA, _BETA, _ALT = (STATE_INDEX[n] for n in ("vt", "alpha", "beta", "alt"))
_MACH = OUTPUT_INDEX["mach"]

JSBSIM_GUST_NOTE = (
    "rotational gusts (p_w, q_w, r_w) act on the CasADi model only; JSBSim receives the "
    "translational gust (u_w, v_w, w_w) through atmosphere/gust-*-fps"
)


def run_seeds(seed) -> tuple[np.random.SeedSequence, np.random.SeedSequence]:
    """(gust, noise) seed sequences of one run seed (int or SeedSequence), its children 0 and 1
    (computed, not spawned: the seed object is not changed, so a case gives the same streams
    however often and wherever it runs)."""
    return child_seed(seed, 0), child_seed(seed, 1)


def make_gust(
    vt_fps: float,
    alt_ft: float,
    cfg: SimConfig,
    seed=0,
    intensity: str | None = "moderate",
    params: DrydenParameters | None = None,
    rotational: bool = True,
) -> GustHistory:
    """A Dryden gust history for a run (sampled at the controller period, ``cfg.n_steps``).

    The seed is the run seed: the gust uses its first spawned child (``run_seeds``).
    """
    params = params or dryden_parameters(max(alt_ft, 0.0), intensity)
    g = generate_gusts(dryden_filter(params, vt_fps), cfg.dt_s, cfg.n_steps, run_seeds(seed)[0])
    return g if rotational else g.without_rotation()


def make_noise(names: tuple[str, ...], cfg: SimConfig, seed=0) -> np.ndarray:
    """White sensor noise (n, nm) from the run seed's second child; std per name x scale."""
    std = np.array([float(cfg.sensors.noise_std.get(n, 0.0)) for n in names])
    std = std * cfg.sensors.noise_scale
    unknown = sorted(set(cfg.sensors.noise_std) - set(names))
    if unknown:
        raise InputError(
            f"sensor noise for {unknown}: not measured by the controller; allowed: "
            f"{', '.join(names)}"
        )
    rng = np.random.default_rng(run_seeds(seed)[1])
    return rng.standard_normal((cfg.n_steps, len(names))) * std


def _gust_array(gust: GustHistory | None, cfg: SimConfig) -> np.ndarray:
    n = cfg.n_steps
    if gust is None:
        return np.zeros((n, len(WIND_NAMES)))
    if abs(gust.dt_s - cfg.dt_s) > 1e-12 * cfg.dt_s or gust.n < n:
        raise InputError(
            f"gust history dt_s={gust.dt_s:g}, n={gust.n}: the run needs dt_s={cfg.dt_s:g} and "
            f"at least {n} samples"
        )
    return np.array(gust.values[:n])


def _stations_for(model_eval, controller, trim: TrimResult, cfg: SimConfig) -> Stations:
    if isinstance(controller, ControllerSchedule):
        pairs = [(t, model_eval(t)) for t in controller.trims]
    elif isinstance(controller, LinearController):
        pairs = [(trim, model_eval(trim))]
    else:
        raise InputError(
            f"controller of type {type(controller).__name__}: allowed LinearController or "
            "ControllerSchedule"
        )
    return build_stations(controller, pairs, cfg.dt_s, cfg.discretisation)


def _saturation_events(u_cmd, surfaces, cfg: SimConfig, t_s) -> list[tuple[float, str, str]]:
    ev = []
    lim = np.asarray(cfg.actuators.limits_deg)
    rate = np.asarray(cfg.actuators.rate_limits_dps)
    for i, name in enumerate(SURFACES):
        at_lim = np.abs(u_cmd[:, 1 + i]) >= lim[i] - 1e-9
        if at_lim.any():
            k = int(np.argmax(at_lim))
            ev.append((float(t_s[k]), "warning", f"{name} saturated (command at +-{lim[i]:g} deg)"))
        if surfaces.shape[0] > 1:
            sr = np.abs(np.diff(surfaces[:, i])) / cfg.dt_s
            hit = sr >= 0.999 * rate[i]
            if hit.any():
                k = int(np.argmax(hit))
                ev.append((float(t_s[k]), "warning", f"{name} rate limited ({rate[i]:g} deg/s)"))
    return ev


def _events(trim, commands, departed, reason, t_dep, t_end, u_cmd, surf, cfg, t_s, extra=()):
    ev = [(0.0, "info", f"trim converged={trim.converged} cost={trim.cost:.3g} ({trim.model})")]
    ev += [(0.0, "info", e) for e in extra]
    for c in commands:
        ev += [(t, "info", txt) for t, txt in c.events() if t <= t_end]
    ev += _saturation_events(u_cmd, surf, cfg, t_s)
    if departed:
        ev.append((t_dep, "error", f"departure: {reason}"))
    ev.append((t_end, "info", "end"))
    return sorted(ev, key=lambda e: e[0])


def simulate_casadi(
    model: CasadiLoopModel,
    trim: TrimResult,
    controller: LinearController | ControllerSchedule,
    cfg: SimConfig | None = None,
    *,
    commands: tuple[Command, ...] | list[Command] = (),
    gust: GustHistory | None = None,
    seed=0,
    xcg: float | None = None,
    session: ModelSession | None = None,
    p: np.ndarray | None = None,
) -> SimResult:
    """Closed-loop run of the CasADi model from its trim.

    Parameters
    ----------
    model : ``flightval.models.casadi_f16.CasadiF16``
    trim : the model's trim at the run's flight condition (start point, operating point of a
        single controller); with a dispersed ``p`` the trim made with it (``trim(cond, p=p)``)
    controller : a ``LinearController`` (deviations about ``trim``) or a ``ControllerSchedule``
    cfg : rates, actuators, sensors, limits
    commands : reference commands (``flightval.simulate.commands``)
    gust : body-axis gust history at ``cfg.dt_s`` (None: calm air)
    seed : run seed (int or SeedSequence) for the sensor noise
    xcg : centre of gravity [fraction of cbar] (default: the trim condition's)
    session : keeps the compiled closed loop for later runs (None: compiled for this call)
    p : CasADi parameter vector (``parameter_vector({...})``), a runtime input of the compiled
        loop; None: nominal. The run's own trim outputs use ``p``, a schedule's node trims
        (stored design data) are nominal; simulation-side parameters act through ``cfg``.
    """
    cfg = cfg or SimConfig()
    if not trim.converged:
        raise InputError(f"cannot simulate from a trim that did not converge: {trim.message}")
    xcg = float(trim.condition.xcg if xcg is None else xcg)

    def model_eval(t: TrimResult) -> np.ndarray:
        pe = p if t is trim else None
        return model.evaluate(t.x, t.u, None, t.condition.xcg, p=pe)[1]  # type: ignore[call-arg]

    st = _stations_for(model_eval, controller, trim, cfg)
    n = cfg.n_steps
    t_s = np.arange(n) * cfg.dt_s
    w0 = st.weights(trim.x[_VT], trim.x[_ALT])
    r_trim0 = np.tensordot(w0, st.r_trim, axes=(0, 0))
    ref = reference_sequence(tuple(commands), st.references, r_trim0, t_s)
    gust_arr = _gust_array(gust, cfg)
    noise = make_noise(st.measurements, cfg, seed)
    out = run_casadi_loop(
        model,
        np.asarray(trim.x, float),
        np.asarray(trim.u, float),
        st,
        cfg,
        xcg,
        gust_arr,
        noise,
        ref,
        session=session,
        p=p,
    )
    k = out["n"]
    t_end = float(t_s[k - 1]) if k else 0.0
    t_dep = float(t_s[out["k_departure"]]) if out["departed"] else None
    notes = [] if out["jit"] else ["closed loop ran without JIT (CasADi virtual machine)"]
    events = _events(
        trim,
        commands,
        out["departed"],
        out["reason"],
        t_dep,
        t_end,
        out["u_cmd"],
        out["surfaces"],
        cfg,
        t_s[:k],
        notes,
    )
    return SimResult(
        model="casadi",
        t_s=t_s[:k],
        dt_s=cfg.dt_s,
        x=out["x"],
        y=out["y"],
        u_cmd=out["u_cmd"],
        surfaces_deg=out["surfaces"],
        controller_state=out["xc"],
        controller_state_names=st.state_names,
        measured=out["measured"],
        noise=noise[:k],
        measurement_names=st.measurements,
        reference=ref[:k],
        reference_names=st.references,
        gust=gust_arr[:k],
        gains=out["gains"],
        gain_names=st.gain_names,
        events=events,
        departed=out["departed"],
        departure_reason=out["reason"],
        departure_time_s=t_dep,
        wall_time_s=out["wall_time_s"],
        trim_outputs=model_eval(trim),
        info={
            "trim": trim.to_dict(),
            "controller": st.name,
            "config": to_jsonable(cfg),
            "xcg": xcg,
            "jit": out["jit"],
            "build_time_s": out["build_time_s"],
            "plant_step_s": cfg.plant_step_s,
            "plant_substeps": cfg.plant_substeps,
            "gust": gust.to_dict() if gust is not None else None,
            "seed": str(as_seed_sequence(seed).entropy),
            "parameters": None if p is None else [float(v) for v in np.ravel(p)],
        },
    )


def _jsbsim_node_points(
    jsb: JSBSimF16,
    controller: ControllerSchedule,
    node_trims: Literal["own"] | tuple[TrimResult, ...],
) -> list[tuple[TrimResult, np.ndarray]]:
    """(trim, outputs) of JSBSim at each node of a schedule, read from a session started at
    the node's trim (as the run's own start point is)."""
    if isinstance(node_trims, str):
        if node_trims != "own":
            raise InputError(f"node_trims {node_trims!r}: allowed 'start', 'own' or trims")
        trims = tuple(jsb.trim(t.condition) for t in controller.trims)
    else:
        trims = tuple(node_trims)
    if len(trims) != len(controller.trims):
        raise InputError(
            f"node_trims: {len(trims)} trims for a schedule of {len(controller.trims)} nodes"
        )
    out = []
    for t in trims:
        if not t.converged:
            raise InputError(f"JSBSim trim at a schedule node did not converge: {t.message}")
        s = jsb.session(t)
        u = np.asarray(s.trim_controls, float)
        out.append(
            (
                TrimResult(True, t.cost, s.state(), u, t.condition, "jsbsim", t.message),
                np.asarray(s.outputs(), float),
            )
        )
    return out


def simulate_jsbsim(
    jsb: JSBSimF16 | None,
    condition: FlightCondition,
    controller: LinearController | ControllerSchedule,
    cfg: SimConfig | None = None,
    *,
    commands: tuple[Command, ...] | list[Command] = (),
    gust: GustHistory | None = None,
    seed=0,
    trim: TrimResult | None = None,
    session: ModelSession | None = None,
    node_trims: Literal["start", "own"] | tuple[TrimResult, ...] = "start",
) -> SimResult:
    """Closed-loop run of JSBSim's F-16 from its own trim at ``condition``.

    The controller runs as the same sampled software (discretised at ``cfg.dt_s``), with the
    same actuator law computed here (JSBSim's own kinematic surface actuators, faster, follow
    it), the same sensor noise (same seed) and the translational part of ``gust``. A schedule's
    matrices and gains are blended on (vt, alt) as in the CasADi loop, about JSBSim's own
    start trim.

    Parameters
    ----------
    jsb : ``flightval.models.jsbsim_f16.JSBSimF16`` with dt_s = ``cfg.jsbsim_step_s`` (the
        controller period / ``cfg.jsbsim_substeps``; None: one is created). The controller's
        commands are held over its period while JSBSim steps ``jsbsim_substeps`` times.
    condition : flight condition to trim at
    trim : JSBSim's trim at the condition, if already computed
    session : the session a model created here (``jsb`` None) loads its aircraft from (None:
        a private one)
    node_trims : the operating points of a schedule's stations (ignored for one controller):
        'start' (default) JSBSim's start trim at every node (the deviation variables are then
        taken about the start point and the controller's integrators absorb the trim change
        along a flight across the envelope); 'own' JSBSim's own trims at the nodes' flight
        conditions (trimmed here); or those trims, in the order of ``controller.trims``. With
        node trims the trim measurements, controls and references are blended bilinearly on
        the current (vt, alt), as in the CasADi loop.
    """
    from flightval.models.jsbsim_f16 import JSBSimF16

    cfg = cfg or SimConfig()
    h = cfg.jsbsim_step_s
    if jsb is None:
        jsb = JSBSimF16(dt_s=h, session=session)
    if abs(jsb.dt_s - h) > 1e-12:
        raise InputError(
            f"JSBSim dt_s={jsb.dt_s:g}: the run needs dt_s / jsbsim_substeps = {h:g} s"
        )
    trim = trim or jsb.trim(condition)
    if not trim.converged:
        raise InputError(f"JSBSim trim did not converge: {trim.message}")
    node_pairs = (
        _jsbsim_node_points(jsb, controller, node_trims)
        if isinstance(controller, ControllerSchedule) and node_trims != "start"
        else None
    )
    sess = jsb.session(trim)
    x0 = sess.state()
    y0 = sess.outputs()
    u0 = np.asarray(sess.trim_controls, float)
    start = TrimResult(True, trim.cost, x0, u0, condition, "jsbsim", trim.message)
    if isinstance(controller, ControllerSchedule):
        st = build_stations(
            controller,
            node_pairs or [(start, y0)] * len(controller.trims),
            cfg.dt_s,
            cfg.discretisation,
        )
    else:
        st = build_stations(controller, [(start, y0)], cfg.dt_s, cfg.discretisation)
    n = cfg.n_steps
    t_s = np.arange(n) * cfg.dt_s
    nm, _, nc, _, ng, kv, ka = st.dims
    w0 = st.weights(x0[_VT], x0[_ALT])
    Ad, Bd, Cd, Dd, y_trim, u_trim, r_trim, gains = st.blend(w0)
    ref = reference_sequence(tuple(commands), st.references, r_trim, t_s)
    gust_arr = _gust_array(gust, cfg)
    noise = make_noise(st.measurements, cfg, seed)
    lim = np.asarray(cfg.actuators.limits_deg, float)
    rate_step = np.asarray(cfg.actuators.rate_limits_dps, float) * h
    decay = 1.0 - math.exp(-cfg.actuators.bandwidth_rps * h)
    dl = np.clip(u0[1:4], -lim, lim)
    xc = np.zeros(nc)
    bias = cfg.sensors.bias_vector(st.measurements)
    m0 = st.S_meas @ np.concatenate([x0, y0]) + bias
    delay = deque([m0.copy() for _ in range(cfg.sensors.delay_samples)])
    # surface-command transport delay (whole controller periods), full of the start surfaces
    cmd_delay = deque([dl.copy() for _ in range(cfg.command_delay_steps)])
    dlim = cfg.limits.vector()
    scheduled = kv * ka > 1
    logs = {
        k: np.empty((n, w))
        for k, w in (("x", 13), ("y", 4), ("u", 4), ("s", 3), ("xc", nc), ("m", nm), ("g", ng))
    }
    departed, reason, k_done = False, None, n
    u_now = u0.copy()
    t0 = time.perf_counter()
    for k in range(n):
        x = sess.state()
        y = sess.outputs()
        if not (np.all(np.isfinite(x)) and np.all(np.isfinite(y))):
            code = 1
        elif x[_ALPHA] < dlim[0] or x[_ALPHA] > dlim[1]:
            code = 2
        elif abs(x[_BETA]) > dlim[2]:
            code = 3
        elif x[_ALT] < dlim[3]:
            code = 4
        elif y[_MACH] > dlim[4]:
            code = 5
        elif x[_VT] < dlim[5]:
            code = 6
        else:
            code = 0
        meas = st.S_meas @ np.concatenate([x, y]) + noise[k] + bias
        if delay:
            delay.append(meas)
            used = delay.popleft()
        else:
            used = meas
        if scheduled:
            Ad, Bd, Cd, Dd, y_trim, u_trim, r_trim, gains = st.blend(st.weights(x[_VT], x[_ALT]))
        v = np.concatenate([used - y_trim, ref[k] - r_trim])
        u_cmd = u_trim + st.S_cmd @ (Cd @ xc + Dd @ v)
        logs["xc"][k] = xc
        xc = Ad @ xc + Bd @ v
        u_now[0] = min(max(u_cmd[0], 0.0), 1.0)
        dc = np.clip(u_cmd[1:4], -lim, lim)
        logs["x"][k], logs["y"][k], logs["m"][k], logs["g"][k] = x, y, meas, gains
        logs["u"][k, 0], logs["u"][k, 1:] = u_now[0], dc
        logs["s"][k] = sess.surfaces_deg()
        if code:
            departed, reason, k_done = True, DEPARTURE_REASONS[code], k + 1
            break
        if cmd_delay:
            cmd_delay.append(dc)
            dc = cmd_delay.popleft()
        for _ in range(cfg.jsbsim_substep_count):
            # the body-axis gust is held over the period as in the CasADi loop: re-written at
            # every JSBSim step, as JSBSim's NED gust at the current attitude
            sess.set_gust_body_fps(*gust_arr[k, :3])
            dl = dl + np.clip((dc - dl) * decay, -rate_step, rate_step)
            u_now[1:] = dl
            sess.set_controls(u_now)
            sess.step(1)
    wall = time.perf_counter() - t0
    kk = k_done
    t_end = float(t_s[kk - 1]) if kk else 0.0
    t_dep = float(t_s[kk - 1]) if departed else None
    rotational = gust is not None and bool(np.any(gust_arr[:, 3:] != 0.0))
    notes = [JSBSIM_GUST_NOTE] if gust is not None else []
    events = _events(
        start,
        commands,
        departed,
        reason,
        t_dep,
        t_end,
        logs["u"][:kk],
        logs["s"][:kk],
        cfg,
        t_s[:kk],
        notes,
    )
    seen_gust = np.array(gust_arr[:kk])
    seen_gust[:, 3:] = 0.0
    return SimResult(
        model="jsbsim",
        t_s=t_s[:kk],
        dt_s=cfg.dt_s,
        x=logs["x"][:kk],
        y=logs["y"][:kk],
        u_cmd=logs["u"][:kk],
        surfaces_deg=logs["s"][:kk],
        controller_state=logs["xc"][:kk],
        controller_state_names=st.state_names,
        measured=logs["m"][:kk],
        noise=noise[:kk],
        measurement_names=st.measurements,
        reference=ref[:kk],
        reference_names=st.references,
        gust=seen_gust,
        gains=logs["g"][:kk],
        gain_names=st.gain_names,
        events=events,
        departed=departed,
        departure_reason=reason,
        departure_time_s=t_dep,
        wall_time_s=wall,
        trim_outputs=np.array(y0),
        info={
            "trim": start.to_dict(),
            "controller": st.name,
            "config": to_jsonable(cfg),
            "jsbsim_dt_s": h,
            "plant_step_s": h,
            "plant_substeps": cfg.jsbsim_substeps,
            "gust": gust.to_dict() if gust is not None else None,
            "rotational_gust_dropped": rotational,
            "notes": notes,
            "seed": str(as_seed_sequence(seed).entropy),
            "state_names": list(STATE_NAMES),
        },
    )
