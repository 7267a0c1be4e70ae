"""Construction of the closed-loop step function (CasADi SX/MX expressions, no compilation).

One controller period (step k, t_k = k dt): see ``flightval.simulate.casadi_loop``. The
carry, sequence, parameter and log layouts are fixed by ``LoopDims``; ``build_step`` returns
the one-period function that ``casadi_loop.CompiledLoop`` accumulates over ``CHUNK_STEPS``
steps and compiles (``flightval.simulate.jit``). The model is embedded as its parameterised
function ``function_p`` (x, u, wind, xcg, p): the CasADi parameter vector p
(``flightval.models.parameters.CASADI_PARAMETERS``) is part of the loop's runtime parameters,
as are the actuator bandwidth, the sensor biases and the selection of the command delay, so
one compiled loop flies every parameter sample (docs/uncertainty.md, "Nonlinear runs").
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca

from flightval.conventions import OUTPUT_INDEX, OUTPUT_NAMES, STATE_INDEX, STATE_NAMES
from flightval.models.parameters import CASADI_PARAMETERS

CHUNK_STEPS: int = 500
#: Length of the CasADi parameter vector p carried in the loop's runtime parameters.
N_MODEL_PARAMETERS: int = len(CASADI_PARAMETERS)
_N_SIG = len(STATE_NAMES) + len(OUTPUT_NAMES)
_BIG = 1e30
_VT, _ALPHA, _BETA, _ALT = (STATE_INDEX[n] for n in ("vt", "alpha", "beta", "alt"))
_MACH = OUTPUT_INDEX["mach"]


@dataclass(frozen=True)
class LoopDims:
    """Structure of a compiled loop (everything that changes the function's shape).

    Attributes
    ----------
    nm, nr, nc, nuc, ng : measurements, references, controller states, commands, gains
    k_vt, k_alt : schedule grid sizes
    delay : sensor delay [controller samples]
    substeps : RK4 plant steps per controller period
    throttle_commanded : the controller commands the throttle
    cmd_delay : capacity of the surface-command delay line [controller periods]; the delay
        flown (0..cmd_delay periods) is a runtime parameter, so the capacity, not the delay,
        is part of the structure
    """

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
    cmd_delay: int = 0

    @property
    def nv(self) -> int:
        return self.nm + self.nr

    @property
    def station_size(self) -> int:
        nc, nv, nu = self.nc, self.nv, self.nuc
        return nc * nc + nc * nv + nu * nc + nu * nv + self.nm + 4 + self.nr + self.ng

    @property
    def n_carry(self) -> int:
        return 13 + 3 + 1 + self.nc + self.nm * self.delay + 3 * self.cmd_delay + 2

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
            + N_MODEL_PARAMETERS
            + self.nm
            + (self.cmd_delay + 1 if self.cmd_delay else 0)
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

    ``f16`` is the model's ``function_p`` (x, u, wind, xcg, p); a function without ``p``
    (x, u, wind, xcg) is accepted too (the p entries of the parameters are then unused).
    """
    f16 = with_parameter_input(f16)
    if d.substeps == 1:
        return _step_function(f16, d)
    return _held_step_function(f16, d)


def with_parameter_input(f16: ca.Function) -> ca.Function:
    """``f16`` as a function of (x, u, wind, xcg, p): itself when it has the input ``p``,
    else wrapped with an unused ``p`` of ``N_MODEL_PARAMETERS`` entries."""
    if f16.n_in() == 5:
        return f16
    x, u, w = (ca.SX.sym(n, f16.size1_in(i)) for i, n in enumerate(("x", "u", "wind")))
    xcg, p = ca.SX.sym("xcg"), ca.SX.sym("p", N_MODEL_PARAMETERS)
    out = f16(x, u, w, xcg)
    return ca.Function(f"{f16.name()}_p", [x, u, w, xcg, p], list(out))


def _rk4_substep(f16: ca.Function) -> ca.Function:
    """One RK4 step of plant + actuators: ([x; dl], [thr_c; dc; gust; xcg; omega; rate; h; p])."""
    xs = ca.SX.sym("xs", 16)
    q = ca.SX.sym("q", 16 + N_MODEL_PARAMETERS)
    thr_c, dc, gust, xcg, omega, rate, h, pm = (
        q[0],
        q[1:4],
        q[4:10],
        q[10],
        q[11],
        q[12:15],
        q[15],
        q[16:],
    )

    def rhs(xx, dd):
        xd, _ = f16(xx, ca.vertcat(thr_c, dd), gust, xcg, pm)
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

    def plant(x, dl, thr_c, dc, gust, xcg, omega, rate, dt, xdot0, pm):
        held["xs"] = ca.vertcat(x, dl)
        held["q"] = ca.vertcat(thr_c, dc, gust, xcg, omega, rate, dt / d.substeps, pm)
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

    def plant(x, dl, thr_c, dc, gust, xcg, omega, rate, dt, xdot0, pm):
        h = dt / d.substeps

        def rhs(xx, dd):
            xd, _ = f16(xx, ca.vertcat(thr_c, dd), gust, xcg, pm)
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
    dc, gust, xcg, omega, rate, dt, xdot0, p_model) -> (x_next, dl_next)`` integrates the
    period."""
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
    cbuf, o = take(z, o, 3 * d.cmd_delay)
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
    pm, o = take(p, o, N_MODEL_PARAMETERS)
    bias, o = take(p, o, nm)
    w_delay, o = take(p, o, d.cmd_delay + 1 if d.cmd_delay else 0)
    S = ca.reshape(s_meas, nm, _N_SIG)
    Sc = ca.reshape(s_cmd, 4, nu)

    # measurements at t_k
    xdot0, yout = f16(x, ca.vertcat(thr, dl), gust, xcg, pm)
    meas = ca.mtimes(S, ca.vertcat(x, yout)) + noise + bias
    if d.delay > 0:
        used = buf[0:nm]
        buf_next = ca.vertcat(buf[nm:], meas)
    else:
        used, buf_next = meas, buf

    # blended station
    w = _kron_col(_hat_weights(g_vt, x[_VT]), _hat_weights(g_alt, x[_ALT]))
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
    if d.cmd_delay > 0:
        # transport delay of the surface commands by n whole periods: one-hot weights w
        # (w_n = 1) over [dc_k, dc_(k-1), .., dc_(k-cmd_delay)]; cbuf holds the oldest first
        past = [
            cbuf[3 * (d.cmd_delay - i) : 3 * (d.cmd_delay - i + 1)]
            for i in range(1, d.cmd_delay + 1)
        ]
        dc_act = w_delay[0] * dc
        for i, c in enumerate(past, start=1):
            dc_act = dc_act + w_delay[i] * c
        cbuf_next = ca.vertcat(cbuf[3:], dc)
    else:
        dc_act, cbuf_next = dc, cbuf

    # plant + actuators, RK4 over the period (commands and gust held)
    xn, dn = plant(x, dl, thr_c, dc_act, gust, xcg, omega, rate, dt, xdot0, pm)

    # departure
    def finite(vec):
        return ca.sum1(ca.fabs(vec) < _BIG) > vec.shape[0] - 0.5

    c1 = ca.logic_not(
        ca.logic_and(finite(ca.vertcat(x, yout)), finite(ca.vertcat(xn, dn, xc_next)))
    )
    c2 = ca.logic_or(x[_ALPHA] < dlim[0], x[_ALPHA] > dlim[1])
    c3 = ca.fabs(x[_BETA]) > dlim[2]
    c4 = x[_ALT] < dlim[3]
    c5 = yout[_MACH] > dlim[4]
    c6 = x[_VT] < dlim[5]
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
    z_new = ca.vertcat(xn, dn, thr_c, xc_next, buf_next, cbuf_next, dep_now, code_now)
    z_keep = ca.vertcat(x, dl, thr, xc, buf, cbuf, dep_now, code_now)
    z_next = ca.if_else(dep_now > 0.5, z_keep, z_new)
    log = ca.vertcat(x, yout, thr_c, dc, dl, xc, meas, gains, dep_now, code_now)
    return z_next, log
