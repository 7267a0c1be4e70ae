"""The whole closed loop of a run as one compiled CasADi function (``mapaccum`` over steps).

One controller period (step k, t_k = k dt):

1. model outputs at (x_k, surfaces_k, gust_k, p); measurements = S [x; y] + noise_k + bias,
   read through an integer-sample delay line;
2. controller (discretised, matrices and operating point blended on (vt, alt) from the station
   data given as function *inputs*): v = [meas - y_trim; r_k - r_trim], u = C xc + D v,
   xc+ = A xc + B v;
3. commands = u_trim + S_cmd u, position-limited, then delayed by whole controller periods
   (the surface-command transport delay, ``ActuatorSpec.delay_s``); first-order actuators
   with rate limits and the plant integrated together by RK4 (``plant_substeps`` per period,
   by default enough for a plant step of at most 0.01 s whatever the controller's rate),
   commands and gust held over the period (zero-order hold);
4. departure check on (x_k, outputs_k) and on the new state: once departed, the whole loop
   state is frozen (no NaN can spread) and the reason code kept.

Everything that may change between runs (dt, xcg, limits, controller matrices, schedule grid,
selection matrices, the model parameter vector p, the actuator bandwidth, the sensor biases,
the command delay up to the loop's capacity) is an input, so one compiled function per (model,
loop structure) serves a schedule, a Monte Carlo sweep of dispersed aircraft or a different
rate; the session's cache key holds the structure, never p. The steps run in fixed chunks of
``CHUNK_STEPS`` (one ``mapaccum`` call each): a departed run stops after its chunk, a run of any
length reuses the same function.
"""

from __future__ import annotations

import time
from typing import TYPE_CHECKING

import casadi as ca
import numpy as np

from flightval.conventions import STATE_INDEX
from flightval.errors import InputError
from flightval.models.parameters import nominal_vector
from flightval.models.session import ModelSession
from flightval.simulate.config import SimConfig
from flightval.simulate.jit import JIT_FLAGS as JIT_FLAGS
from flightval.simulate.jit import _jit_available, compile_function
from flightval.simulate.loop_build import _BIG as _BIG
from flightval.simulate.loop_build import _N_SIG as _N_SIG
from flightval.simulate.loop_build import (
    CHUNK_STEPS,
    N_MODEL_PARAMETERS,
    LoopDims,
    build_step,
)
from flightval.simulate.result import DEPARTURE_REASONS
from flightval.simulate.stations import Stations

if TYPE_CHECKING:
    from flightval.models.protocol import CasadiLoopModel


class CompiledLoop:
    """The chunk function of one loop structure, compiled once and reused.

    Parameters
    ----------
    f16 : the model's parameterised ``casadi.Function`` ``function_p`` (x, u, wind, xcg, p)
        -> (xdot, y) (a function without ``p`` is accepted: p is then unused)
    dims : loop structure
    jit : compile to C (None: when ``compiler`` is found)
    compiler : C compiler command
    chunk : steps per call of the compiled function
    session : the session keeping the JIT files and printing notices (None: a private one,
        owned by this loop)
    """

    def __init__(
        self,
        f16: ca.Function,
        dims: LoopDims,
        jit: bool | None,
        compiler: str,
        chunk: int = CHUNK_STEPS,
        *,
        session: ModelSession | None = None,
    ) -> None:
        t0 = time.perf_counter()
        if session is None:
            session = self._own_session = ModelSession()
        self.dims = dims
        self.chunk = chunk
        step = build_step(f16, dims)
        acc = step.mapaccum("cl_chunk", chunk)
        Z = ca.MX.sym("z0", dims.n_carry)
        S = ca.MX.sym("seq", dims.n_seq, chunk)
        P = ca.MX.sym("par", dims.n_par)
        zs, logs = acc(Z, S, ca.repmat(P, 1, chunk))
        want_jit = _jit_available(compiler) if jit is None else bool(jit)
        if want_jit and not _jit_available(compiler):
            session.notice(
                f"C compiler {compiler!r} not found: the closed loop runs in CasADi's "
                "virtual machine (no JIT, about 3x slower)"
            )
            want_jit = False
        self.jit = False
        fn = None
        plain = ca.Function("cl_chunk", [Z, S, P], [zs[:, -1], logs])
        if want_jit:
            try:
                fn = compile_function(plain, compiler, session=session)
                self.jit = True
            except (RuntimeError, OSError) as exc:
                session.notice(
                    f"JIT compilation with {compiler!r} failed ({str(exc).splitlines()[0]}); "
                    "running in CasADi's virtual machine"
                )
        if fn is None:
            fn = plain
        self.function = fn
        self.build_time_s = time.perf_counter() - t0

    def run(self, z0: np.ndarray, seq: np.ndarray, par: np.ndarray) -> tuple[np.ndarray, int]:
        """Run n = seq.shape[1] steps; stop after the chunk in which the loop departed.

        Returns
        -------
        log : (n_log, n_done) per-step log columns
        n_done : number of steps computed (n, or fewer after a departure)
        """
        n = seq.shape[1]
        d, c = self.dims, self.chunk
        out = np.empty((d.n_log, n))
        # zero-copy evaluation on numpy buffers (column-major layouts as flat vectors)
        z = np.array(z0, dtype=float)
        block = np.zeros(c * d.n_seq)
        par_v = np.ascontiguousarray(par, dtype=float)
        zf = np.empty(d.n_carry)
        logs = np.empty(c * d.n_log)
        buf, trigger = self.function.buffer()
        # casadi's stub requires ``size``, but its SWIG typemap takes it from the buffer
        for i, arr in enumerate((z, block, par_v)):
            buf.set_arg(i, arr.data)  # type: ignore[call-arg]
        buf.set_res(0, zf.data)  # type: ignore[call-arg]
        buf.set_res(1, logs.data)  # type: ignore[call-arg]
        block2d = block.reshape(c, d.n_seq)
        logs2d = logs.reshape(c, d.n_log)
        done = 0
        while done < n:
            m = min(c, n - done)
            block2d[:m] = seq[:, done : done + m].T
            block2d[m:] = 0.0
            trigger()
            out[:, done : done + m] = logs2d[:m].T
            done += m
            if logs2d[m - 1, -2] > 0.5:
                break
            z[:] = zf
        return out[:, :done], done


def model_key(model: CasadiLoopModel) -> tuple:
    """Identity of a CasADi model's function (aircraft folder and constants)."""
    return (str(model.aircraft_dir), tuple(sorted(model.constants.items())))


def get_loop(
    model: CasadiLoopModel,
    dims: LoopDims,
    jit: bool | None = None,
    compiler: str = "gcc",
    *,
    session: ModelSession | None = None,
) -> CompiledLoop:
    """The compiled loop for (model, structure), built on first use in ``session`` (None: a
    new loop, owned by the caller)."""
    f = _loop_function(model)
    if session is None:
        return CompiledLoop(f, dims, jit, compiler)
    key = ("casadi_loop", model_key(model), dims, jit, compiler)
    s = session
    return s.cached(key, lambda: CompiledLoop(f, dims, jit, compiler, session=s))


def _loop_function(model: CasadiLoopModel) -> ca.Function:
    """The model function the loop embeds: ``function_p`` when the model has one."""
    f_p = getattr(model, "function_p", None)
    return f_p if f_p is not None else model.function


def pack_parameters(
    stations: Stations,
    cfg: SimConfig,
    xcg: float,
    dims: LoopDims,
    p: np.ndarray | None = None,
) -> np.ndarray:
    """The loop's runtime parameter vector (layout ``LoopDims.n_par``).

    Parameters
    ----------
    stations : the discretised controller(s)
    cfg : run settings (rate, actuator bandwidth, limits, command delay, sensor biases)
    xcg : centre of gravity [fraction of cbar] (``p``'s ``xcg_shift`` is added by the model)
    dims : the loop structure
    p : the CasADi parameter vector (``CASADI_PARAMETERS`` order); None: nominal
    """
    a = cfg.actuators
    pm = nominal_vector() if p is None else np.asarray(p, float).ravel()
    if pm.size != N_MODEL_PARAMETERS:
        raise InputError(
            f"parameter vector of {pm.size} entries: expected {N_MODEL_PARAMETERS} "
            "(flightval.models.parameters.CASADI_PARAMETERS)"
        )
    n_delay = cfg.command_delay_steps
    if n_delay > dims.cmd_delay:
        raise InputError(
            f"command delay of {n_delay} periods: the loop holds at most {dims.cmd_delay}"
        )
    w_delay = np.zeros(dims.cmd_delay + 1 if dims.cmd_delay else 0)
    if dims.cmd_delay:
        w_delay[n_delay] = 1.0
    par = np.concatenate(
        [
            [cfg.dt_s, xcg, a.bandwidth_rps],
            np.asarray(a.limits_deg, float),
            np.asarray(a.rate_limits_dps, float),
            cfg.limits.vector(),
            stations.S_meas.ravel(order="F"),
            stations.S_cmd.ravel(order="F"),
            stations.vt_grid_fps,
            stations.alt_grid_ft,
            stations.flat().ravel(order="F"),
            pm,
            cfg.sensors.bias_vector(stations.measurements),
            w_delay,
        ]
    )
    if par.size != dims.n_par:
        raise AssertionError(f"parameter vector {par.size} != {dims.n_par}")
    return par


def loop_dims(stations: Stations, cfg: SimConfig) -> LoopDims:
    nm, nr, nc, nuc, ng, kv, ka = stations.dims
    return LoopDims(
        nm,
        nr,
        nc,
        nuc,
        ng,
        kv,
        ka,
        cfg.sensors.delay_samples,
        cfg.plant_substep_count,
        "throttle" in stations.commands,
        cfg.command_delay_capacity,
    )


def run_casadi_loop(
    model: CasadiLoopModel,
    x0: np.ndarray,
    u0: np.ndarray,
    stations: Stations,
    cfg: SimConfig,
    xcg: float,
    gust: np.ndarray,
    noise: np.ndarray,
    reference: np.ndarray,
    *,
    session: ModelSession | None = None,
    p: np.ndarray | None = None,
) -> dict:
    """Run the compiled loop from (x0, u0); arrays (n, .) in, plain arrays out.

    ``session`` keeps the compiled loop for later runs (None: compiled for this call); ``p``
    is the CasADi parameter vector (None: nominal), a runtime input of the compiled loop.
    """
    dims = loop_dims(stations, cfg)
    loop = get_loop(model, dims, cfg.jit, cfg.compiler, session=session)
    n = cfg.n_steps
    for name, arr, width in (
        ("gust", gust, 6),
        ("noise", noise, dims.nm),
        ("reference", reference, dims.nr),
    ):
        if arr.shape != (n, width):
            raise InputError(f"{name} sequence shape {arr.shape}: expected ({n}, {width})")
    z0 = np.zeros(dims.n_carry)
    z0[:13] = x0
    z0[13:16] = np.clip(u0[1:4], -np.asarray(cfg.actuators.limits_deg), cfg.actuators.limits_deg)
    z0[16] = u0[0]
    o = 17 + dims.nc
    if dims.delay:
        # the delay line starts full of the noise-free (biased) trim measurements
        w = stations.weights(x0[STATE_INDEX["vt"]], x0[STATE_INDEX["alt"]])
        y_trim = np.tensordot(w, stations.y_trim, axes=(0, 0))
        y_trim = y_trim + cfg.sensors.bias_vector(stations.measurements)
        z0[o : o + dims.nm * dims.delay] = np.tile(y_trim, dims.delay)
    o += dims.nm * dims.delay
    # the command delay line starts full of the start surfaces
    z0[o : o + 3 * dims.cmd_delay] = np.tile(z0[13:16], dims.cmd_delay)
    seq = np.concatenate([gust, noise, reference], axis=1).T
    par = pack_parameters(stations, cfg, xcg, dims, p)
    t0 = time.perf_counter()
    log, done = loop.run(z0, seq, par)
    wall = time.perf_counter() - t0
    o = 0
    parts = {}
    for name, width in (
        ("x", 13),
        ("y", 4),
        ("u_cmd", 4),
        ("surfaces", 3),
        ("xc", dims.nc),
        ("measured", dims.nm),
        ("gains", dims.ng),
        ("dep", 1),
        ("code", 1),
    ):
        parts[name] = log[o : o + width].T
        o += width
    dep = parts["dep"][:, 0] > 0.5
    departed = bool(dep.any())
    k_dep = int(np.argmax(dep)) if departed else None
    keep = done if k_dep is None else k_dep + 1
    out: dict[str, object] = {k: v[:keep] for k, v in parts.items()}
    out.update(
        departed=departed,
        k_departure=k_dep,
        reason=(
            None if k_dep is None else DEPARTURE_REASONS.get(round(float(parts["code"][k_dep, 0])))
        ),
        wall_time_s=wall,
        jit=loop.jit,
        build_time_s=loop.build_time_s,
        n=keep,
    )
    return out
