"""The Stevens & Lewis nonlinear F-16 as one CasADi function.

The model is written once, symbolically, from the data files of an aircraft folder
(``aircraft/f16``): tables become CasADi ``'linear'`` interpolants (linear interpolation with
linear extrapolation beyond the table edges, as the Stevens & Lewis look-up does), the
equations are those of Stevens, Lewis & Johnson, *Aircraft Control and Simulation*, 3rd ed.,
Appendix A and Sec. 3.5 (wind-axis force equations, C1..C9 moment equations, flat-Earth
navigation, first-order engine power lag). The MX graph is expanded to SX once, so the same
``casadi.Function`` serves numerical evaluation, exact Jacobians and trim.

Wind (flightval convention): the aerodynamics see the air-relative body velocity
(inertial body velocity minus the body-axis wind ``u_w, v_w, w_w``) and the air-relative rates
(``p - p_w``, ``q - q_w``, ``r - r_w``) in the damping terms; the state ``vt, alpha, beta`` stays
inertial.
"""

from __future__ import annotations

from pathlib import Path

import casadi as ca
import numpy as np

from flightval.aircraft import (
    DAMPING_NAMES,
    INERTIA_KEYS,
    MOMENT_KEYS,
    NAMED_ROW_TABLES,
    TABLE_FILES,
    Table,
    moment_constants,
    read_constants,
    read_table,
    resolve_aircraft_dir,
)
from flightval.conventions import INPUT_NAMES, STATE_NAMES, WIND_NAMES
from flightval.errors import InputError
from flightval.models.parameters import CASADI_PARAMETERS, nominal_vector

#: Names of the CasADi parameter vector ``p``, in order.
CASADI_PARAMETERS_NAMES = tuple(p.name for p in CASADI_PARAMETERS)


def _interp_2d(name: str, table: Table) -> ca.Function:
    """Interpolant f([col, row]) of a stored table (columns are alpha for the aero tables)."""
    return ca.interpolant(
        name, "linear", [table.cols.tolist(), table.row_grid.tolist()],
        table.values.T.ravel(order="F").tolist(),
    )  # fmt: skip


def _interp_1d(name: str, grid: np.ndarray, values: np.ndarray) -> ca.Function:
    return ca.interpolant(name, "linear", [grid.tolist()], np.asarray(values).tolist())


class CasadiF16:
    """The Stevens & Lewis F-16 (13 states, 4 inputs) as a CasADi function.

    Parameters
    ----------
    aircraft : bundled aircraft name or a path to a folder of the same format
    **constant_overrides : values replacing entries of ``constants.csv`` by name (e.g.
        ``mass_slug=650.0``). Overriding an inertia recomputes C1..C9 exactly unless the
        C constants are overridden too.

    Attributes
    ----------
    function : ``casadi.Function`` 'f16' (SX), inputs ``x`` (13, ``conventions.STATE_NAMES``),
        ``u`` (4: throttle [0-1], elevator, aileron, rudder [deg]), ``wind`` (6: u_w, v_w, w_w
        [ft/s], p_w, q_w, r_w [rad/s], body axes), ``xcg`` (1, fraction of cbar); outputs
        ``xdot`` (13) and ``y`` (4: nz [g], ny [g], qbar [lbf/ft^2], mach [-])
    power_command : ``casadi.Function`` 'tgear', throttle [0-1] -> commanded power [percent]
    jacobians : ``casadi.Function`` 'f16_jacobians' (x, u, wind, xcg) -> (A, B, Bw, Cy, Dy, Dyw)
    function_p, jacobians_p : the same with a last input ``p``, the parameter vector of
        ``flightval.models.parameters.CASADI_PARAMETERS`` (multipliers and a c.g. shift,
        docs/uncertainty.md); ``function`` and ``jacobians`` are these at ``p_nominal``
    p_nominal : the nominal parameter vector (multipliers 1, xcg_shift 0)
    sensitivities : d(Jacobians)/dp (property, built on first use)
    constants : the constants in use
    limits_deg : surface deflection limits {'elevator', 'aileron', 'rudder'} [deg]
    """

    name = "casadi"

    def __init__(self, aircraft: str | Path = "f16", **constant_overrides: float) -> None:
        self.aircraft_dir = resolve_aircraft_dir(aircraft)
        constants = read_constants(self.aircraft_dir / "constants.csv")
        unknown = sorted(set(constant_overrides) - set(constants))
        if unknown:
            raise InputError(
                f"constant override {', '.join(unknown)}: unknown; allowed: "
                f"{', '.join(sorted(constants))}"
            )
        constants.update({k: float(v) for k, v in constant_overrides.items()})
        if any(k in constant_overrides for k in INERTIA_KEYS) and not any(
            k in constant_overrides for k in MOMENT_KEYS
        ):
            constants.update(moment_constants(*(constants[k] for k in INERTIA_KEYS)))
        self.constants = constants
        self.aircraft = str(aircraft)
        self.tables = {
            k: read_table(self.aircraft_dir / f, named_rows=k in NAMED_ROW_TABLES)
            for k, f in TABLE_FILES.items()
        }
        self.limits_deg = {
            "elevator": constants["el_limit_deg"],
            "aileron": constants["ail_limit_deg"],
            "rudder": constants["rdr_limit_deg"],
        }
        self.p_nominal = nominal_vector()
        self.function_p, self.power_command = self._build()
        self.function = self._nominal(self.function_p)
        self.jacobians_p = self._build_jacobians()
        self.jacobians = self._nominal(self.jacobians_p)
        self._trimmer = None
        self._sensitivities: ca.Function | None = None

    # -- model description -------------------------------------------------------------------

    def _build(self) -> tuple[ca.Function, ca.Function]:
        c, t = self.constants, self.tables
        cx = _interp_2d("cx", t["cx"])
        cm = _interp_2d("cm", t["cm"])
        cl0 = _interp_2d("cl0", t["cl0"])
        cn0 = _interp_2d("cn0", t["cn0"])
        dlda = _interp_2d("dlda", t["dlda"])
        dldr = _interp_2d("dldr", t["dldr"])
        dnda = _interp_2d("dnda", t["dnda"])
        dndr = _interp_2d("dndr", t["dndr"])
        cz0 = _interp_1d("cz0", t["cz"].cols, t["cz"].values[0])
        damp_table = t["damp"]
        missing = [n for n in DAMPING_NAMES if n not in damp_table.rows]
        if missing:
            raise InputError(f"{self.aircraft_dir / 'damp.csv'}: rows {missing} missing")
        damp = {
            n: _interp_1d(n, damp_table.cols, damp_table.values[damp_table.rows.index(n)])
            for n in DAMPING_NAMES
        }
        # thrust tables: rows Mach, columns altitude; interpolant argument [alt, mach]
        thrust = {k: _interp_2d(k, t[f"thrust_{k}"]) for k in ("idle", "mil", "max")}

        x = ca.MX.sym("x", len(STATE_NAMES))
        u = ca.MX.sym("u", len(INPUT_NAMES))
        wind = ca.MX.sym("wind", len(WIND_NAMES))
        xcg_cond = ca.MX.sym("xcg")
        par = ca.MX.sym("p", len(CASADI_PARAMETERS))
        k = dict(zip(CASADI_PARAMETERS_NAMES, ca.vertsplit(par), strict=True))
        xcg = xcg_cond + k["xcg_shift"]
        vt, alpha, beta, phi, theta, psi, p, q, r, _north, _east, alt, power = ca.vertsplit(x)
        thtl, el, ail, rdr = ca.vertsplit(u)
        u_w, v_w, w_w, p_w, q_w, r_w = ca.vertsplit(wind)

        g, mass = c["g_fps2"], c["mass_slug"] * k["mass"]
        s, b, cbar, xcgr, hx = c["s_ft2"], c["b_ft"], c["cbar_ft"], c["xcgr"], c["hx_slugft2ps"]
        # C1..C9: the data's constants times the exact ratio C(J')/C(J) (1 at nominal)
        j_nom = [c[key] for key in INERTIA_KEYS]
        c_nom = moment_constants(*j_nom)
        j_par = [jn * k[n] for jn, n in zip(j_nom, ("jxx", "jyy", "jzz", "jxz"), strict=True)]
        c_par = moment_constants(*j_par)  # type: ignore[arg-type]  # formulas take MX too
        c1, c2, c3, c4, c5, c6, c7, c8, c9 = (
            c[key] * (c_par[key] / c_nom[key]) for key in MOMENT_KEYS
        )
        rtod = c["rtod"]

        # inertial and air-relative body velocities
        cb = ca.cos(beta)
        ub, vb, wb = vt * ca.cos(alpha) * cb, vt * ca.sin(beta), vt * ca.sin(alpha) * cb
        ua, va, wa = ub - u_w, vb - v_w, wb - w_w
        vta = ca.sqrt(ua**2 + va**2 + wa**2)
        alpha_air = ca.atan2(wa, ua)
        beta_air = ca.asin(va / vta)
        pa, qa, ra = p - p_w, q - q_w, r - r_w

        # atmosphere (Stevens ADC)
        tfac = 1.0 - c["tfac_slope_per_ft"] * alt
        temp = ca.if_else(alt >= c["h_strat_ft"], c["t_strat_degr"], c["t0_degr"] * tfac)
        rho = c["rho0_slugft3"] * tfac ** c["rho_exponent"]
        mach = vta / ca.sqrt(c["gamma_air"] * c["r_air"] * temp)
        qbar = 0.5 * rho * vta**2

        # engine: throttle gearing, power lag, thrust
        thtl_sym = ca.MX.sym("throttle")
        tgear_expr = ca.if_else(
            thtl_sym <= c["tgear_break"],
            c["tgear_k1"] * thtl_sym,
            c["tgear_k2"] * thtl_sym + c["tgear_c2"],
        )
        tgear = ca.Function("tgear", [thtl_sym], [tgear_expr], ["throttle"], ["power"])
        cpow = tgear(thtl)

        def rtau(dp):
            mid = 1.9 + c["rtau_slope"] * dp
            return ca.if_else(
                dp <= 25.0, c["rtau_low_ps"], ca.if_else(dp >= 50.0, c["rtau_high_ps"], mid)
            )

        fast = c["pdot_tau_fast_ps"]
        p2 = ca.if_else(
            cpow >= 50.0,
            ca.if_else(power >= 50.0, cpow, 60.0),
            ca.if_else(power >= 50.0, 40.0, cpow),
        )
        inv_tau = ca.if_else(
            cpow >= 50.0,
            ca.if_else(power >= 50.0, fast, rtau(60.0 - power)),
            ca.if_else(power >= 50.0, fast, rtau(cpow - power)),
        )
        power_dot = inv_tau * (p2 - power)
        alt_mach = ca.vertcat(alt, mach)
        t_idle, t_mil, t_max = (thrust[k](alt_mach) for k in ("idle", "mil", "max"))
        thrust_lbf = k["thrust"] * ca.if_else(
            power < 50.0,
            t_idle + (t_mil - t_idle) * power * 0.02,
            t_mil + (t_max - t_mil) * (power - 50.0) * 0.02,
        )

        # aerodynamic coefficients (Stevens & Lewis App. A), angles in deg
        alpha_deg, beta_deg = alpha_air * rtod, beta_air * rtod
        # Parameter groups (flightval.models.parameters): a table that mixes the static part
        # and the elevator increment, T(a, el) = T(a, 0) + [T(a, el) - T(a, 0)], is written
        # T(a, el) + (k_static - 1) T(a, 0) + (k_el - 1) [T(a, el) - T(a, 0)] so that the
        # nominal model (every k = 1) is the unparameterised one to the last bit.
        kdp, kdr, kdy = k["damping_pitch"], k["damping_roll"], k["damping_yaw"]
        k_el, k_ail, k_rdr = (k[f"{s_}_effectiveness"] for s_ in ("elevator", "aileron", "rudder"))
        d = {n: damp[n](alpha_deg) for n in DAMPING_NAMES}
        ab = ca.vertcat(alpha_deg, beta_deg)
        ae = ca.vertcat(alpha_deg, el)
        a0 = ca.vertcat(alpha_deg, 0.0)
        dail, drdr = ail / c["ail_norm_deg"], rdr / c["rdr_norm_deg"]
        cq = cbar * qa / (2.0 * vta)
        b2v = b / (2.0 * vta)
        cx_ae, cx_a0 = cx(ae), cx(a0)
        cxt = (
            cx_ae + (k["cx_static"] - 1.0) * cx_a0 + (k_el - 1.0) * (cx_ae - cx_a0)
            + cq * d["CXq"] * kdp
        )  # fmt: skip
        cyt = (
            k["cy_static"] * c["cy_beta"] * beta_deg + k_ail * c["cy_ail"] * dail
            + k_rdr * c["cy_rdr"] * drdr + b2v * (kdy * d["CYr"] * ra + kdr * d["CYp"] * pa)
        )  # fmt: skip
        czt = (
            k["cz_static"] * cz0(alpha_deg) * (1.0 - (beta_deg / c["cz_beta_scale"]) ** 2)
            + k_el * c["cz_el"] * (el / c["el_norm_deg"]) + cq * d["CZq"] * kdp
        )  # fmt: skip
        clt = (
            k["cl_static"] * cl0(ab) + k_ail * dlda(ab) * dail + k_rdr * dldr(ab) * drdr
            + b2v * (kdy * d["Clr"] * ra + kdr * d["Clp"] * pa)
        )  # fmt: skip
        cm_ae, cm_a0 = cm(ae), cm(a0)
        cmt = (
            cm_ae + (k["cm_static"] - 1.0) * cm_a0 + (k_el - 1.0) * (cm_ae - cm_a0)
            + cq * d["Cmq"] * kdp + czt * (xcgr - xcg)
        )  # fmt: skip
        cnt = (
            k["cn_static"] * cn0(ab) + k_ail * dnda(ab) * dail + k_rdr * dndr(ab) * drdr
            + b2v * (kdy * d["Cnr"] * ra + kdr * d["Cnp"] * pa)
            - cyt * (xcgr - xcg) * cbar / b
        )  # fmt: skip

        # force equations (body axes), then wind-axis state rates
        qs = qbar * s
        sth, cth = ca.sin(theta), ca.cos(theta)
        sph, cph = ca.sin(phi), ca.cos(phi)
        udot = r * vb - q * wb - g * sth + (qs * cxt + thrust_lbf) / mass
        vdot = p * wb - r * ub + g * cth * sph + qs * cyt / mass
        wdot = q * ub - p * vb + g * cth * cph + qs * czt / mass
        dum = ub**2 + wb**2
        vt_dot = (ub * udot + vb * vdot + wb * wdot) / vt
        alpha_dot = (ub * wdot - wb * udot) / dum
        beta_dot = (vt * vdot - vb * vt_dot) * cb / dum

        # kinematics
        phi_dot = p + (sth / cth) * (q * sph + r * cph)
        theta_dot = q * cph - r * sph
        psi_dot = (q * sph + r * cph) / cth

        # moments, C1..C9 form
        roll = qs * b * clt
        pitch = qs * cbar * cmt
        yaw = qs * b * cnt
        p_dot = (c2 * p + c1 * r + c4 * hx) * q + c3 * roll + c4 * yaw
        q_dot = (c5 * p - c7 * hx) * r + c6 * (r**2 - p**2) + c7 * pitch
        r_dot = (c8 * p - c2 * r + c9 * hx) * q + c4 * roll + c9 * yaw

        # navigation (flat Earth)
        sps, cps = ca.sin(psi), ca.cos(psi)
        t1, t2, t3 = sph * sth * cps, cph * sth * sps, sph * cps
        s1, s2, s3 = cth * cps, cth * sps, sph * sps
        s4, s5, s6 = cph * cps, cph * sth * cps, sph * sth * sps
        north_dot = ub * s1 + vb * (t1 - cph * sps) + wb * (s5 + s3)
        east_dot = ub * s2 + vb * (s6 + s4) + wb * (t2 - t3)
        alt_dot = ub * sth - vb * sph * cth - wb * cph * cth

        xdot = ca.vertcat(
            vt_dot, alpha_dot, beta_dot, phi_dot, theta_dot, psi_dot,
            p_dot, q_dot, r_dot, north_dot, east_dot, alt_dot, power_dot,
        )  # fmt: skip
        mg = mass * g
        y = ca.vertcat(-qs * czt / mg, qs * cyt / mg, qbar, mach)
        f_p = ca.Function(
            "f16_p", [x, u, wind, xcg_cond, par], [xdot, y], ["x", "u", "wind", "xcg", "p"],
            ["xdot", "y"],
        ).expand()  # fmt: skip
        return f_p, tgear.expand()

    @staticmethod
    def _symbols() -> list[ca.SX]:
        return [
            ca.SX.sym("x", len(STATE_NAMES)), ca.SX.sym("u", len(INPUT_NAMES)),
            ca.SX.sym("wind", len(WIND_NAMES)), ca.SX.sym("xcg"),
            ca.SX.sym("p", len(CASADI_PARAMETERS)),
        ]  # fmt: skip

    def _nominal(self, f_p: ca.Function) -> ca.Function:
        """``f_p`` (x, u, wind, xcg, p) with the nominal p substituted: (x, u, wind, xcg)."""
        x, u, wind, xcg, _ = self._symbols()
        out = f_p(x, u, wind, xcg, ca.DM(self.p_nominal))
        name = f_p.name().removesuffix("_p")
        return ca.Function(
            name, [x, u, wind, xcg], list(out), ["x", "u", "wind", "xcg"], f_p.name_out()
        )

    def _build_jacobians(self) -> ca.Function:
        x, u, wind, xcg, par = self._symbols()
        xdot, y = self.function_p(x, u, wind, xcg, par)
        jac = ca.jacobian
        return ca.Function(
            "f16_jacobians_p", [x, u, wind, xcg, par],
            [jac(xdot, x), jac(xdot, u), jac(xdot, wind), jac(y, x), jac(y, u), jac(y, wind)],
            ["x", "u", "wind", "xcg", "p"], ["A", "B", "Bw", "Cy", "Dy", "Dyw"],
        )  # fmt: skip

    @property
    def sensitivities(self) -> ca.Function:
        """``casadi.Function`` 'f16_sensitivities' (x, u, wind, xcg, p) -> (dA, dB, dBw, dCy,
        dDy, dDyw): the exact partial derivatives of the Jacobians with respect to p at fixed
        (x, u, wind, xcg), each the Jacobian of the column-major ``vec`` of the matrix, shape
        (rows * cols, n_p); built on first use (about 0.1 s), then reused.
        """
        if self._sensitivities is None:
            x, u, wind, xcg, par = self._symbols()
            mats = self.jacobians_p(x, u, wind, xcg, par)
            self._sensitivities = ca.Function(
                "f16_sensitivities", [x, u, wind, xcg, par],
                [ca.jacobian(ca.vec(m), par) for m in mats],
                ["x", "u", "wind", "xcg", "p"], ["dA", "dB", "dBw", "dCy", "dDy", "dDyw"],
            )  # fmt: skip
        return self._sensitivities

    # -- numerical use ---------------------------------------------------------------------

    def evaluate(self, x, u, wind=None, xcg: float = 0.35, p=None) -> tuple[np.ndarray, np.ndarray]:
        """State derivative and outputs at one point.

        Parameters
        ----------
        x : state (13,) in ``conventions.STATE_NAMES`` units
        u : inputs (4,): throttle [0-1], elevator, aileron, rudder [deg]
        wind : body-axis wind (6,): u_w, v_w, w_w [ft/s], p_w, q_w, r_w [rad/s]; default calm
        xcg : centre of gravity [fraction of cbar]
        p : parameter vector (``flightval.models.parameters.CASADI_PARAMETERS`` order, e.g.
            from ``parameter_vector({"mass": 1.05})``); None: nominal

        Returns
        -------
        xdot : (13,) state derivative
        y : (4,) nz [g], ny [g], qbar [lbf/ft^2], mach [-]
        """
        w = np.zeros(len(WIND_NAMES)) if wind is None else np.asarray(wind, float)
        pv = self.p_nominal if p is None else np.asarray(p, float)
        xdot, y = self.function_p(np.asarray(x, float), np.asarray(u, float), w, float(xcg), pv)
        return np.asarray(xdot).ravel(), np.asarray(y).ravel()

    def trimmer(self):
        """The compiled trim solver of this model (built on first use, then reused)."""
        if self._trimmer is None:
            from flightval.models.casadi_trim import CasadiTrimmer

            self._trimmer = CasadiTrimmer(self)
        return self._trimmer

    def trim(self, condition, warm_start=None, p=None):
        """Trim at a flight condition (see ``flightval.models.casadi_trim.CasadiTrimmer.solve``).

        Parameters
        ----------
        condition : flightval.trim.FlightCondition
        warm_start : a previous TrimResult near this condition, or None
        p : parameter vector (``CASADI_PARAMETERS`` order); None: nominal

        Returns
        -------
        flightval.trim.TrimResult
        """
        return self.trimmer().solve(condition, warm_start, p=p)

    def linearize(self, trim, p=None):
        """Exact linear model at a trim point (see ``flightval.linearize.linearize_casadi``);
        ``p``: the parameter vector (None: nominal), the same the trim was made with."""
        from flightval.linearize import linearize_casadi

        return linearize_casadi(self, trim, p=p)

    def __getstate__(self) -> dict:
        # the sensitivity function (several MB) is rebuilt on first use after unpickling
        return {**self.__dict__, "_sensitivities": None}

    def __repr__(self) -> str:
        return f"CasadiF16(aircraft={self.aircraft!r})"
