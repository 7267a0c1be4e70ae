"""The whole closed loop of a run as one compiled CasADi function (``mapaccum`` over steps).

One controller period (step k, t_k = k dt):

1. model outputs at (x_k, surfaces_k, gust_k); measurements = S [x; y] + noise_k, read through
   an integer-sample delay line;
2. controller (discretised, matrices and operating point blended on (vt, alt) from the station
   data given as function *inputs*): v = [meas - y_trim; r_k - r_trim], u = C xc + D v,
   xc+ = A xc + B v;
3. commands = u_trim + S_cmd u, position-limited; first-order actuators with rate limits and the
   plant integrated together by RK4 (``plant_substeps`` per period, by default enough for a
   plant step of at most 0.01 s whatever the controller's rate), commands and gust held over
   the period (zero-order hold);
4. departure check on (x_k, outputs_k) and on the new state: once departed, the whole loop
   state is frozen (no NaN can spread) and the reason code kept.

Everything that may change between runs (dt, xcg, limits, controller matrices, schedule grid,
selection matrices) is an input, so one compiled function per (model, loop structure) serves a
schedule, a Monte Carlo sweep or a different rate. The steps run in fixed chunks of
``CHUNK_STEPS`` (one ``mapaccum`` call each): a departed run stops after its chunk, a run of any
length reuses the same function.
"""

from __future__ import annotations

import shutil
import sys
import tempfile
import time
from dataclasses import dataclass

import casadi as ca
import numpy as np

from flightval.conventions import OUTPUT_NAMES, STATE_NAMES
from flightval.errors import InputError
from flightval.simulate.config import SimConfig
from flightval.simulate.result import DEPARTURE_REASONS
from flightval.simulate.stations import Stations

CHUNK_STEPS: int = 500
_N_SIG = len(STATE_NAMES) + len(OUTPUT_NAMES)
_BIG = 1e30
_LOOPS: dict[tuple, CompiledLoop] = {}
_NOTICED: set[str] = set()


@dataclass(frozen=True)
class LoopDims:
    """Structure of a compiled loop (everything that changes the function's shape)."""

    nm: int
    nr: int
    nc: int
    nuc: int
    ng: int
    k_vt: int
    k_alt: int
    delay: int
    substeps: int
    throttle_commanded: bool = True

    @property
    def nv(self) -> int:
        return self.nm + self.nr

    @property
    def station_size(self) -> int:
        nc, nv, nu = self.nc, self.nv, self.nuc
        return nc * nc + nc * nv + nu * nc + nu * nv + self.nm + 4 + self.nr + self.ng

    @property
    def n_carry(self) -> int:
        return 13 + 3 + 1 + self.nc + self.nm * self.delay + 2

    @property
    def n_seq(self) -> int:
        return 6 + self.nm + self.nr

    @property
    def n_log(self) -> int:
        return 13 + 4 + 4 + 3 + self.nc + self.nm + self.ng + 2

    @property
    def n_par(self) -> int:
        k = self.k_vt * self.k_alt
        return (
            2
            + 1
            + 3
            + 3
            + 6
            + self.nm * _N_SIG
            + 4 * self.nuc
            + self.k_vt
            + self.k_alt
            + k * self.station_size
        )


def _hat_weights(grid: ca.SX, v: ca.SX) -> ca.SX:
    """Piecewise-linear 'hat' weights of v on a symbolic increasing grid (clamped)."""
    n = grid.shape[0]
    if n == 1:
        return ca.SX(1.0)
    vc = ca.fmin(ca.fmax(v, grid[0]), grid[n - 1])
    w = []
    for i in range(n):
        up = (vc - grid[i - 1]) / (grid[i] - grid[i - 1]) if i > 0 else ca.SX(1.0)
        down = (grid[i + 1] - vc) / (grid[i + 1] - grid[i]) if i < n - 1 else ca.SX(1.0)
        w.append(ca.fmax(0.0, ca.fmin(ca.fmin(up, down), 1.0)))
    return ca.vertcat(*w)


def _kron_col(a: ca.SX, b: ca.SX) -> ca.SX:
    return ca.vertcat(*[a[i] * b for i in range(a.shape[0])])


def build_step(f16: ca.Function, d: LoopDims) -> ca.Function:
    """The one-period step function (carry, seq, par) -> (carry_next, log).

    One plant step per period: a single SX function (RK4 inlined). Several plant steps per
    period (``d.substeps`` > 1): the RK4 substep is its own function, called ``substeps`` times
    with the controller's commands and the gust held (zero-order hold), so that the compiled
    code (and its build time) does not grow with the number of substeps.
    """
    if d.substeps == 1:
        return _step_function(f16, d)
    return _held_step_function(f16, d)


def _rk4_substep(f16: ca.Function) -> ca.Function:
    """One RK4 step of plant + actuators: ([x; dl], [thr_c; dc; gust; xcg; omega; rate; h])."""
    xs = ca.SX.sym("xs", 16)
    q = ca.SX.sym("q", 16)
    thr_c, dc, gust, xcg, omega, rate, h = (
        q[0],
        q[1:4],
        q[4:10],
        q[10],
        q[11],
        q[12:15],
        q[15],
    )

    def rhs(xx, dd):
        xd, _ = f16(xx, ca.vertcat(thr_c, dd), gust, xcg)
        return xd, ca.fmin(ca.fmax(omega * (dc - dd), -rate), rate)

    xn, dn = _rk4(rhs, xs[0:13], xs[13:16], h)
    out = ca.cse(ca.vertcat(xn, dn))
    return ca.Function("cl_rk4", [xs, q], [out], ["xs", "q"], ["xs_next"])


def _rk4(rhs, xn, dn, h, k1=None):
    """One classical Runge-Kutta step of the airframe state xn and actuator state dn over h [s]
    (``k1``: the first stage's derivatives when already evaluated)."""
    k1x, k1d = rhs(xn, dn) if k1 is None else k1
    k2x, k2d = rhs(xn + h / 2 * k1x, dn + h / 2 * k1d)
    k3x, k3d = rhs(xn + h / 2 * k2x, dn + h / 2 * k2d)
    k4x, k4d = rhs(xn + h * k3x, dn + h * k3d)
    return (
        xn + h / 6 * (k1x + 2 * k2x + 2 * k3x + k4x),
        dn + h / 6 * (k1d + 2 * k2d + 2 * k3d + k4d),
    )


def _held_step_function(f16: ca.Function, d: LoopDims) -> ca.Function:
    """The step with ``d.substeps`` RK4 plant steps per controller period (MX composition of
    the controller part, the substep function and the departure/logging part)."""
    z = ca.SX.sym("z", d.n_carry)
    s = ca.SX.sym("s", d.n_seq)
    p = ca.SX.sym("p", d.n_par)
    xe = ca.SX.sym("xe", 16)
    held: dict = {}

    def plant(x, dl, thr_c, dc, gust, xcg, omega, rate, dt, xdot0):
        held["xs"] = ca.vertcat(x, dl)
        held["q"] = ca.vertcat(thr_c, dc, gust, xcg, omega, rate, dt / d.substeps)
        return xe[0:13], xe[13:16]

    z_next, log = _step_exprs(f16, d, z, s, p, plant)
    pre = ca.Function("cl_pre", [z, s, p], [held["xs"], held["q"]])
    post = ca.Function("cl_post", [z, s, p, xe], [z_next, log])
    sub = _rk4_substep(f16)
    Z = ca.MX.sym("z", d.n_carry)
    S = ca.MX.sym("s", d.n_seq)
    P = ca.MX.sym("p", d.n_par)
    xs, q = pre(Z, S, P)
    for _ in range(d.substeps):
        xs = sub(xs, q)
    zn, lg = post(Z, S, P, xs)
    return ca.Function("cl_step", [Z, S, P], [zn, lg], ["z", "s", "p"], ["z_next", "log"])


def _step_function(f16: ca.Function, d: LoopDims) -> ca.Function:
    """The step as one SX function, RK4 (``d.substeps`` steps) inlined."""
    z = ca.SX.sym("z", d.n_carry)
    s = ca.SX.sym("s", d.n_seq)
    p = ca.SX.sym("p", d.n_par)

    def plant(x, dl, thr_c, dc, gust, xcg, omega, rate, dt, xdot0):
        h = dt / d.substeps

        def rhs(xx, dd):
            xd, _ = f16(xx, ca.vertcat(thr_c, dd), gust, xcg)
            return xd, ca.fmin(ca.fmax(omega * (dc - dd), -rate), rate)

        xn, dn = x, dl
        for j in range(d.substeps):
            k1 = None
            if j == 0 and not d.throttle_commanded:
                # same arguments as the output evaluation at t_k: reuse it
                k1 = (xdot0, ca.fmin(ca.fmax(omega * (dc - dn), -rate), rate))
            xn, dn = _rk4(rhs, xn, dn, h, k1)
        return xn, dn

    z_next, log = _step_exprs(f16, d, z, s, p, plant)
    # the output evaluation at t_k and the first RK4 stage share everything but the throttle
    z_next, log = ca.cse([z_next, log])
    return ca.Function("cl_step", [z, s, p], [z_next, log], ["z", "s", "p"], ["z_next", "log"])


def _step_exprs(f16: ca.Function, d: LoopDims, z, s, p, plant) -> tuple[ca.SX, ca.SX]:
    """(carry_next, log) of one period as SX expressions of (z, s, p); ``plant(x, dl, thr_c,
    dc, gust, xcg, omega, rate, dt, xdot0) -> (x_next, dl_next)`` integrates the period."""
    nm, nr, nc, nu = d.nm, d.nr, d.nc, d.nuc

    def take(vec, start, n):
        return vec[start : start + n], start + n

    # carry
    o = 0
    x, o = take(z, o, 13)
    dl, o = take(z, o, 3)
    thr, o = take(z, o, 1)
    xc, o = take(z, o, nc)
    buf, o = take(z, o, nm * d.delay)
    dep, o = take(z, o, 1)
    code, o = take(z, o, 1)
    # sequences
    gust, o2 = take(s, 0, 6)
    noise, o2 = take(s, o2, nm)
    r_abs, o2 = take(s, o2, nr)
    # parameters
    o = 0
    dt, o = take(p, o, 1)
    xcg, o = take(p, o, 1)
    omega, o = take(p, o, 1)
    lim, o = take(p, o, 3)
    rate, o = take(p, o, 3)
    dlim, o = take(p, o, 6)
    s_meas, o = take(p, o, nm * _N_SIG)
    s_cmd, o = take(p, o, 4 * nu)
    g_vt, o = take(p, o, d.k_vt)
    g_alt, o = take(p, o, d.k_alt)
    k = d.k_vt * d.k_alt
    st, o = take(p, o, k * d.station_size)
    S = ca.reshape(s_meas, nm, _N_SIG)
    Sc = ca.reshape(s_cmd, 4, nu)

    # measurements at t_k
    xdot0, yout = f16(x, ca.vertcat(thr, dl), gust, xcg)
    meas = ca.mtimes(S, ca.vertcat(x, yout)) + noise
    if d.delay > 0:
        used = buf[0:nm]
        buf_next = ca.vertcat(buf[nm:], meas)
    else:
        used, buf_next = meas, buf

    # blended station
    w = _kron_col(_hat_weights(g_vt, x[0]), _hat_weights(g_alt, x[11]))
    blend = ca.mtimes(ca.reshape(st, d.station_size, k), w)
    o = 0
    ad, o = take(blend, o, nc * nc)
    bd, o = take(blend, o, nc * d.nv)
    cd, o = take(blend, o, nu * nc)
    ddm, o = take(blend, o, nu * d.nv)
    y_trim, o = take(blend, o, nm)
    u_trim, o = take(blend, o, 4)
    r_trim, o = take(blend, o, nr)
    gains, o = take(blend, o, d.ng)
    Ad, Bd = ca.reshape(ad, nc, nc), ca.reshape(bd, nc, d.nv)
    Cd, Dd = ca.reshape(cd, nu, nc), ca.reshape(ddm, nu, d.nv)
    v = ca.vertcat(used - y_trim, r_abs - r_trim)
    u_dev = ca.mtimes(Cd, xc) + ca.mtimes(Dd, v)
    xc_next = ca.mtimes(Ad, xc) + ca.mtimes(Bd, v)
    u_cmd = u_trim + ca.mtimes(Sc, u_dev)
    # without a throttle command the throttle stays at its start value, and the output
    # evaluation at t_k is also the first RK4 stage
    thr_c = ca.fmin(ca.fmax(u_cmd[0], 0.0), 1.0) if d.throttle_commanded else thr
    dc = ca.fmin(ca.fmax(u_cmd[1:4], -lim), lim)

    # plant + actuators, RK4 over the period (commands and gust held)
    xn, dn = plant(x, dl, thr_c, dc, gust, xcg, omega, rate, dt, xdot0)

    # departure
    def finite(vec):
        return ca.sum1(ca.fabs(vec) < _BIG) > vec.shape[0] - 0.5

    c1 = ca.logic_not(
        ca.logic_and(finite(ca.vertcat(x, yout)), finite(ca.vertcat(xn, dn, xc_next)))
    )
    c2 = ca.logic_or(x[1] < dlim[0], x[1] > dlim[1])
    c3 = ca.fabs(x[2]) > dlim[2]
    c4 = x[11] < dlim[3]
    c5 = yout[3] > dlim[4]
    c6 = x[0] < dlim[5]
    reason = ca.if_else(
        c1,
        1,
        ca.if_else(
            c2, 2, ca.if_else(c3, 3, ca.if_else(c4, 4, ca.if_else(c5, 5, ca.if_else(c6, 6, 0))))
        ),
    )
    bad = reason > 0.5
    dep_now = ca.fmax(dep, bad)
    code_now = ca.if_else(dep > 0.5, code, reason)
    z_new = ca.vertcat(xn, dn, thr_c, xc_next, buf_next, dep_now, code_now)
    z_keep = ca.vertcat(x, dl, thr, xc, buf, dep_now, code_now)
    z_next = ca.if_else(dep_now > 0.5, z_keep, z_new)
    log = ca.vertcat(x, yout, thr_c, dc, dl, xc, meas, gains, dep_now, code_now)
    return z_next, log


_JIT_DIR: list[str] = []


def _jit_dir() -> str:
    """A private directory for this process's JIT files, removed when the process exits
    (also in multiprocessing workers, which skip ``atexit``)."""
    if not _JIT_DIR:
        import atexit
        import multiprocessing.util

        d = tempfile.mkdtemp(prefix="flightval-jit-")
        atexit.register(shutil.rmtree, d, True)
        multiprocessing.util.Finalize(None, shutil.rmtree, args=(d, True), exitpriority=0)
        _JIT_DIR.append(d)
    return _JIT_DIR[0] + "/"


def _jit_available(compiler: str) -> bool:
    return shutil.which(compiler) is not None


JIT_FLAGS: tuple[str, ...] = ("-O3", "-march=native", "-fno-math-errno", "-fno-trapping-math")
_JIT_COUNT: list[int] = [0]


def _stop_process_group(proc) -> None:
    """SIGTERM the compiler's process group (gcc removes its temporary files), SIGKILL it
    after 1 s."""
    import os
    import signal
    import subprocess

    for sig, wait_s in ((signal.SIGTERM, 1.0), (signal.SIGKILL, 5.0)):
        try:
            os.killpg(proc.pid, sig)
        except ProcessLookupError:
            break
        try:
            proc.wait(wait_s)
            break
        except subprocess.TimeoutExpired:
            continue


def compile_function(fn: ca.Function, compiler: str = "gcc") -> ca.Function:
    """``fn`` compiled to a shared library (CasADi C code generation + the C compiler) and
    loaded back as an external Function: what CasADi's ``jit`` option does, but with the
    compiler run as a child process that this (Python) thread waits for.

    CasADi's shell JIT runs the compiler through ``system()``, which ignores SIGINT in the
    caller while the compiler runs: a SIGINT sent to the process was lost, and a terminal
    Ctrl-C (which kills the compiler too) came back as a "compilation failed" error. Here a
    signal's exception is raised while waiting, the compiler is killed and the exception goes
    on (no fallback to the virtual machine on an interrupt).

    Raises RuntimeError when the compiler fails.
    """
    import subprocess

    jdir = _jit_dir()
    _JIT_COUNT[0] += 1
    base = f"{fn.name()}_{_JIT_COUNT[0]}"
    gen = ca.CodeGenerator(f"{base}.c")
    gen.add(fn)
    gen.generate(jdir)
    src, lib = f"{jdir}{base}.c", f"{jdir}{base}.so"
    cmd = [compiler, *JIT_FLAGS, "-fPIC", "-shared", src, "-o", lib, "-lm"]
    # own process group: stopped here, as a whole (driver, cc1, as), on an interrupt
    proc = subprocess.Popen(
        cmd,
        stdin=subprocess.DEVNULL,
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        start_new_session=True,
    )
    try:
        out, _ = proc.communicate()
    except BaseException:  # a signal (RunAborted, KeyboardInterrupt): stop the compiler too
        _stop_process_group(proc)
        raise
    if proc.returncode != 0:
        first = (out or b"").decode(errors="replace").strip().splitlines()
        raise RuntimeError(
            f"{compiler} exited with status {proc.returncode}" + (f": {first[0]}" if first else "")
        )
    return ca.external(fn.name(), lib)


def _notice(msg: str) -> None:
    if msg not in _NOTICED:
        _NOTICED.add(msg)
        print(f"flightval: {msg}", file=sys.stderr)


class CompiledLoop:
    """The chunk function of one loop structure, compiled once and reused."""

    def __init__(
        self,
        f16: ca.Function,
        dims: LoopDims,
        jit: bool | None,
        compiler: str,
        chunk: int = CHUNK_STEPS,
    ) -> None:
        t0 = time.perf_counter()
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
            _notice(
                f"C compiler {compiler!r} not found: the closed loop runs in CasADi's "
                "virtual machine (no JIT, about 3x slower)"
            )
            want_jit = False
        self.jit = False
        fn = None
        plain = ca.Function("cl_chunk", [Z, S, P], [zs[:, -1], logs])
        if want_jit:
            try:
                fn = compile_function(plain, compiler)
                self.jit = True
            except (RuntimeError, OSError) as exc:
                _notice(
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


def model_key(model) -> tuple:
    """Identity of a CasADi model's function (aircraft folder and constants)."""
    return (str(model.aircraft_dir), tuple(sorted(model.constants.items())))


def get_loop(model, dims: LoopDims, jit: bool | None = None, compiler: str = "gcc") -> CompiledLoop:
    """The compiled loop for (model, structure), built on first use in this process."""
    key = (model_key(model), dims, jit, compiler)
    loop = _LOOPS.get(key)
    if loop is None:
        loop = CompiledLoop(model.function, dims, jit, compiler)
        _LOOPS[key] = loop
    return loop


def pack_parameters(stations: Stations, cfg: SimConfig, xcg: float, dims: LoopDims) -> np.ndarray:
    a = cfg.actuators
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
    )


def run_casadi_loop(
    model,
    x0: np.ndarray,
    u0: np.ndarray,
    stations: Stations,
    cfg: SimConfig,
    xcg: float,
    gust: np.ndarray,
    noise: np.ndarray,
    reference: np.ndarray,
) -> dict:
    """Run the compiled loop from (x0, u0); arrays (n, .) in, plain arrays out."""
    dims = loop_dims(stations, cfg)
    loop = get_loop(model, dims, cfg.jit, cfg.compiler)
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
    if dims.delay:
        # the delay line starts full of the noise-free trim measurements
        w = stations.weights(x0[0], x0[11])
        y_trim = np.tensordot(w, stations.y_trim, axes=(0, 0))
        z0[17 + dims.nc : 17 + dims.nc + dims.nm * dims.delay] = np.tile(y_trim, dims.delay)
    seq = np.concatenate([gust, noise, reference], axis=1).T
    par = pack_parameters(stations, cfg, xcg, dims)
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
