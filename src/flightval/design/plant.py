"""Design-plant assembly from a linearisation: selection, actuators, filters, integrators, gusts.

A design plant is kept as two blocks in series so that a design can be turned back into a
controller the simulator runs:

* the *physical* block (airframe states picked from a ``Linearization``, first-order actuators,
  noise-shaping filters): inputs are actuator commands by input name (deg), outputs are the raw
  measured outputs by their ``Linearization`` names in the convention units, deviations from trim;
* the *sensor-side* block (prefilters, integrators on tracking errors, washouts, unit scalings):
  inputs ``v = [raw outputs; references]``, outputs the design outputs ``y``.

Everything in the sensor-side block is software and belongs to the controller; the physical block
is what the simulator models. A constant input map ``P`` (the dc-balancing precompensator) sits in
front of the physical commands: ``commands = P u``.

Assembled design plant (Stevens & Lewis, *Aircraft Control and Simulation*, sec. 5.3-5.5)::

    x = [xp; xf],  x' = A x + B u + Br r + G w,  y = C x + D u + Dr r + Dg w
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace

import numpy as np

from flightval.conventions import ACTUATOR_POLE_RPS, RAD2DEG, UNITS

# Builders (from plain matrices, and by name from a Linearization) live in ``physical``, which
# does not import this module at import time; re-exported here (their old home).
from flightval.design.physical import (
    ACTUATOR_SUFFIX,
    _names_index,
    dryden_vertical_filter,
    from_linearization,
    from_matrices,
    physical_plant,
    plant_template,
)
from flightval.errors import InputError
from flightval.lti import LinearSystem, reference_name

__all__ = [
    "ACTUATOR_SUFFIX",
    "DesignPlant",
    "dryden_vertical_filter",
    "from_linearization",
    "from_matrices",
    "physical_plant",
    "plant_template",
]

_DEG_UNITS = {"rad": "deg", "rad/s": "deg/s"}


@dataclass(frozen=True)
class DesignPlant:
    """A design plant in two blocks (physical, sensor-side); see the module docstring.

    Attributes
    ----------
    Ap, Bp, Cp, Dp, Gp, Dgp : physical block (commands → raw outputs; noise inputs ``noise``)
    phys_states, commands, raw_outputs, noise : names of its states, inputs, outputs, noise
    Af, Bf, Cf, Df : sensor-side block, inputs ``[raw_outputs; references]``
    filter_states, references, outputs : names
    P : input map, commands = P u (identity unless a precompensator was appended)
    inputs : names of the design inputs u
    units : unit of every named quantity as used in the design plant (design outputs may be in
        deg where the raw output of the same name is in rad; see ``raw_units``)
    scales : per design output, the factor from convention units to its unit (e.g. 57.3 for deg)
    """

    Ap: np.ndarray
    Bp: np.ndarray
    Cp: np.ndarray
    Dp: np.ndarray
    Gp: np.ndarray
    Dgp: np.ndarray
    phys_states: tuple[str, ...]
    commands: tuple[str, ...]
    raw_outputs: tuple[str, ...]
    noise: tuple[str, ...]
    Af: np.ndarray
    Bf: np.ndarray
    Cf: np.ndarray
    Df: np.ndarray
    filter_states: tuple[str, ...]
    references: tuple[str, ...]
    outputs: tuple[str, ...]
    P: np.ndarray
    inputs: tuple[str, ...]
    units: dict[str, str] = field(default_factory=dict)
    scales: dict[str, float] = field(default_factory=dict)
    vt_fps: float = float("nan")

    # ---- assembled matrices -------------------------------------------------------------
    @property
    def n_phys(self) -> int:
        return self.Ap.shape[0]

    @property
    def states(self) -> tuple[str, ...]:
        return self.phys_states + self.filter_states

    @property
    def _bfy(self):
        return self.Bf[:, : len(self.raw_outputs)], self.Bf[:, len(self.raw_outputs) :]

    @property
    def _dfy(self):
        return self.Df[:, : len(self.raw_outputs)], self.Df[:, len(self.raw_outputs) :]

    @property
    def A(self) -> np.ndarray:
        bfy, _ = self._bfy
        nf = self.Af.shape[0]
        return np.block([[self.Ap, np.zeros((self.n_phys, nf))], [bfy @ self.Cp, self.Af]])

    @property
    def B(self) -> np.ndarray:
        bfy, _ = self._bfy
        bp = self.Bp @ self.P
        return np.vstack([bp, bfy @ self.Dp @ self.P])

    @property
    def Br(self) -> np.ndarray:
        _, bfr = self._bfy
        return np.vstack([np.zeros((self.n_phys, len(self.references))), bfr])

    @property
    def G(self) -> np.ndarray:
        bfy, _ = self._bfy
        return np.vstack([self.Gp, bfy @ self.Dgp])

    @property
    def C(self) -> np.ndarray:
        dfy, _ = self._dfy
        return np.hstack([dfy @ self.Cp, self.Cf])

    @property
    def D(self) -> np.ndarray:
        dfy, _ = self._dfy
        return dfy @ self.Dp @ self.P

    @property
    def Dr(self) -> np.ndarray:
        return self._dfy[1]

    @property
    def Dg(self) -> np.ndarray:
        return self._dfy[0] @ self.Dgp

    def ss(self):
        """``control.StateSpace`` from the design inputs u to the design outputs y."""
        import control

        return control.ss(self.A, self.B, self.C, self.D)

    @property
    def system(self) -> LinearSystem:
        """The open-loop design plant as a named system (design units).

        ``x' = A x + [B Br] [u; r],  y = C x + [D Dr] [u; r]``: inputs the design inputs u then
        the references named ``'ref:<r>'`` (:func:`flightval.lti.reference_name`, so that a
        compensator reading the same reference shares it in :func:`flightval.lti.close_loop`),
        outputs the design outputs, states ``states``.
        """
        return LinearSystem(
            self.A,
            np.hstack([self.B, self.Br]),
            self.C,
            np.hstack([self.D, self.Dr]),
            self.states,
            self.inputs + tuple(map(reference_name, self.references)),
            self.outputs,
        )

    @property
    def physical(self) -> LinearSystem:
        """The physical block as a named system: commands [deg] → raw measured outputs."""
        return LinearSystem(
            self.Ap, self.Bp, self.Cp, self.Dp, self.phys_states, self.commands, self.raw_outputs
        )

    def state_index(self, name: str) -> int:
        return _names_index(self.states, [name], "state")[0]

    def output_index(self, name: str) -> int:
        return _names_index(self.outputs, [name], "output")[0]

    # ---- physical block ------------------------------------------------------------------
    def with_actuators(self, inputs=None, pole_rps: float = ACTUATOR_POLE_RPS) -> DesignPlant:
        """Append first-order actuators a/(s + a) on physical inputs (default all; a = 20.2).

        The actuator state is named '<input>_actuator' and has the unit of the input (deg).
        """
        names = list(self.commands) if inputs is None else list(inputs)
        idx = _names_index(self.commands, names, "actuator input")
        ap, bp, cp, dp, gp = self.Ap, self.Bp.copy(), self.Cp, self.Dp.copy(), self.Gp
        states = list(self.phys_states)
        units = dict(self.units)
        for j, nm in zip(idx, names, strict=True):
            n = ap.shape[0]
            col = bp[:, [j]]
            ap = np.block([[ap, col], [np.zeros((1, n)), np.array([[-pole_rps]])]])
            bp[:, j] = 0.0
            newrow = np.zeros((1, bp.shape[1]))
            newrow[0, j] = pole_rps
            bp = np.vstack([bp, newrow])
            cp = np.hstack([cp, dp[:, [j]]])
            dp[:, j] = 0.0
            gp = np.vstack([gp, np.zeros((1, gp.shape[1]))])
            states.append(f"{nm}{ACTUATOR_SUFFIX}")
            units[f"{nm}{ACTUATOR_SUFFIX}"] = self.units.get(nm, "deg")
        return replace(
            self, Ap=ap, Bp=bp, Cp=cp, Dp=dp, Gp=gp, phys_states=tuple(states), units=units
        )

    def with_vertical_gust(self, sigma_fps: float, scale_ft: float, vt_fps=None) -> DesignPlant:
        """Append the Dryden vertical-gust shaping filter on wind input 'w_w' to the state.

        The gust states are 'gust_w1', 'gust_w2'; the noise input 'w_w' [ft/s] is replaced by
        'w_w_white', unit-intensity white noise driving the filter (Kalman filtering with
        coloured noise, Stevens & Lewis sec. 5.8).
        """
        vt = self.vt_fps if vt_fps is None else vt_fps
        if not np.isfinite(vt):
            raise InputError("vertical gust: vt_fps unknown; pass vt_fps [ft/s]")
        from flightval.design.physical import dryden_vertical_filter

        aw, bw, cw = dryden_vertical_filter(sigma_fps, scale_ft, vt)
        return self.with_wind_filter(
            "w_w", aw, bw, cw, ("gust_w1", "gust_w2"), "w_w_white",
            {"gust_w1": "ft*s", "gust_w2": "ft", "w_w_white": "ft/s per sqrt(rad/s)"},
        )  # fmt: skip

    def with_wind_filter(
        self,
        wind: str,
        aw: np.ndarray,
        bw: np.ndarray,
        cw: np.ndarray,
        states: tuple[str, ...],
        white: str,
        units: dict[str, str],
    ) -> DesignPlant:
        """Replace the wind input ``wind`` by a shaping filter driven by white noise ``white``.

        The filter ``xw' = aw xw + bw n``, ``wind = cw xw`` is appended to the physical state
        (names ``states``); the wind's columns of G and Dg move into A and C through ``cw`` and
        ``n`` takes its place among the noise inputs (Kalman filtering with coloured noise,
        Stevens & Lewis sec. 5.8).
        """
        j = _names_index(self.noise, [wind], "wind input")[0]
        aw, bw, cw = (np.atleast_2d(np.asarray(m, float)) for m in (aw, bw, cw))
        n, k = self.n_phys, aw.shape[0]
        ap = np.block([[self.Ap, self.Gp[:, [j]] @ cw], [np.zeros((k, n)), aw]])
        bp = np.vstack([self.Bp, np.zeros((k, self.Bp.shape[1]))])
        cp = np.hstack([self.Cp, self.Dgp[:, [j]] @ cw])
        gp = np.vstack([self.Gp, np.zeros((k, self.Gp.shape[1]))])
        gp[:, j] = 0.0
        gp[n:, j] = bw[:, 0]
        dgp = self.Dgp.copy()
        dgp[:, j] = 0.0
        noise = list(self.noise)
        noise[j] = white
        return replace(
            self,
            Ap=ap,
            Bp=bp,
            Cp=cp,
            Gp=gp,
            Dgp=dgp,
            noise=tuple(noise),
            phys_states=(*self.phys_states, *states),
            units=dict(self.units, **units),
        )

    def with_raw_output(self, name: str, c_row, d_row=None) -> DesignPlant:
        """Add a raw measured output (e.g. the gust velocity 'w_w' = C_w x_w) by its rows."""
        c_row = np.asarray(c_row, float).reshape(1, self.n_phys)
        d_row = np.zeros((1, len(self.commands))) if d_row is None else np.reshape(d_row, (1, -1))
        ny = len(self.raw_outputs)
        bf = np.hstack([self.Bf[:, :ny], np.zeros((self.Af.shape[0], 1)), self.Bf[:, ny:]])
        df = np.hstack([self.Df[:, :ny], np.zeros((self.Df.shape[0], 1)), self.Df[:, ny:]])
        return replace(
            self,
            Cp=np.vstack([self.Cp, c_row]),
            Dp=np.vstack([self.Dp, d_row]),
            Dgp=np.vstack([self.Dgp, np.zeros((1, self.Dgp.shape[1]))]),
            raw_outputs=(*self.raw_outputs, name),
            Bf=bf,
            Df=df,
        )

    # ---- sensor-side block ---------------------------------------------------------------
    def _add_filter_state(self, a_row_f, b_row, name, unit):
        nf = self.Af.shape[0]
        af = np.block([[self.Af, np.zeros((nf, 1))], [a_row_f.reshape(1, -1)]])
        bf = np.vstack([self.Bf, b_row.reshape(1, -1)])
        cf = np.hstack([self.Cf, np.zeros((self.Cf.shape[0], 1))])
        return replace(
            self,
            Af=af,
            Bf=bf,
            Cf=cf,
            filter_states=(*self.filter_states, name),
            units=dict(self.units, **{name: unit}),
        )

    def _add_output(self, c_row, d_row, name, unit, scale):
        return replace(
            self,
            Cf=np.vstack([self.Cf, c_row.reshape(1, -1)]),
            Df=np.vstack([self.Df, d_row.reshape(1, -1)]),
            outputs=(*self.outputs, name),
            units=dict(self.units, **{name: unit}),
            scales=dict(self.scales, **{name: scale}),
        )

    def in_degrees(self, outputs) -> DesignPlant:
        """Express design outputs in deg or deg/s (rows scaled by 180/π, units renamed)."""
        idx = _names_index(self.outputs, outputs, "output")
        cf, df = self.Cf.copy(), self.Df.copy()
        units, scales = dict(self.units), dict(self.scales)
        for i, nm in zip(idx, outputs, strict=True):
            u = units.get(nm, "")
            if u not in _DEG_UNITS:
                raise InputError(f"output {nm!r}: unit {u!r} is not an angle; allowed: rad, rad/s")
            cf[i] *= RAD2DEG
            df[i] *= RAD2DEG
            units[nm] = _DEG_UNITS[u]
            scales[nm] = scales.get(nm, 1.0) * RAD2DEG
        return replace(self, Cf=cf, Df=df, units=units, scales=scales)

    def with_filter(self, output: str, pole_rps: float = 10.0, name=None) -> DesignPlant:
        """Append a first-order prefilter a/(s + a) on a design output (e.g. the α filter).

        New state and design output '<output>_filter' (same unit as the output).
        """
        i = self.output_index(output)
        name = name or f"{output}_filter"
        nf = self.Af.shape[0]
        a_row = np.append(pole_rps * self.Cf[i], -pole_rps)
        p = self._add_filter_state(a_row, pole_rps * self.Df[i], name, self.units.get(output, ""))
        c_row = np.zeros(nf + 1)
        c_row[-1] = 1.0
        return p._add_output(
            c_row, np.zeros(p.Df.shape[1]), name, p.units[name], self.scales.get(output, 1.0)
        )

    def with_washout(self, output: str, tau_s: float = 1.0, name=None) -> DesignPlant:
        """Append a washout s/(s + 1/τ) on a design output; new output '<output>_washout'."""
        i = self.output_index(output)
        name = name or f"{output}_washout"
        a_row = np.append(self.Cf[i] / tau_s, -1.0 / tau_s)
        p = self._add_filter_state(
            a_row, self.Df[i] / tau_s, f"{name}_state", self.units.get(output, "")
        )
        c_row = np.append(self.Cf[i], -1.0)
        return p._add_output(
            c_row, self.Df[i].copy(), name, self.units.get(output, ""), self.scales.get(output, 1.0)
        )

    def with_integrator(self, output: str, reference=None, name=None) -> DesignPlant:
        """Append ε' = r - y on a design output, with a reference input (convention units).

        The reference is named like the raw output it commands (default ``output``) and enters
        scaled to the output's unit; the state and new design output '<output>_error_integral'
        carry the output's unit times seconds.
        """
        i = self.output_index(output)
        reference = reference or output
        name = name or f"{output}_error_integral"
        if reference in self.references:
            raise InputError(f"reference {reference!r}: already defined")
        nf = self.Af.shape[0]
        scale = self.scales.get(output, 1.0)
        bf = np.hstack([self.Bf, np.zeros((nf, 1))])
        df = np.hstack([self.Df, np.zeros((self.Df.shape[0], 1))])
        p = replace(
            self,
            Bf=bf,
            Df=df,
            references=(*self.references, reference),
            units=dict(self.units, **{f"ref_{reference}": UNITS.get(reference, "")}),
        )
        b_row = -p.Df[i].copy()
        b_row[-1] = scale
        p = p._add_filter_state(
            np.append(-self.Cf[i], 0.0), b_row, name, f"{self.units.get(output, '')}*s"
        )
        c_row = np.zeros(nf + 1)
        c_row[-1] = 1.0
        return p._add_output(c_row, np.zeros(p.Df.shape[1]), name, p.units[name], scale)

    def with_outputs(self, outputs) -> DesignPlant:
        """Keep (and order) the design outputs by name."""
        idx = _names_index(self.outputs, outputs, "output")
        return replace(self, Cf=self.Cf[idx], Df=self.Df[idx], outputs=tuple(outputs))

    def with_dc_precompensator(self, outputs=None, gamma: float = 1.0) -> DesignPlant:
        """Append P = γ H(0)^-1 at the input, H(0) = C(-A)^-1 B + D to the named outputs.

        Makes every singular value of the plant equal to γ at dc (docs/architecture.md,
        "Balancing"), via
        ``flightval.analysis.shaping.dc_balancing_precompensator``. Requires as many outputs as
        inputs and A invertible (append integrators afterwards); InputError otherwise.
        """
        from flightval.analysis.shaping import dc_balancing_precompensator

        outputs = list(self.outputs if outputs is None else outputs)
        idx = _names_index(self.outputs, outputs, "output")
        pre = dc_balancing_precompensator((self.A, self.B, self.C[idx], self.D[idx]), gamma)
        return replace(self, P=self.P @ pre)

    def select_inputs(self, inputs) -> DesignPlant:
        """Keep the design inputs (columns of P) by name."""
        idx = _names_index(self.inputs, inputs, "input")
        return replace(self, P=self.P[:, idx], inputs=tuple(inputs))

    @property
    def raw_units(self) -> dict[str, str]:
        """Units of the raw measured outputs (the conventions; ``units`` holds design units)."""
        return {n: UNITS.get(n, self.units.get(n, "")) for n in self.raw_outputs}

    def to_dict(self) -> dict:
        """Kept: the assembled matrices (properties), not the blocks; design/result.py calls it."""
        return {
            "raw_units": self.raw_units,
            "states": list(self.states),
            "inputs": list(self.inputs),
            "outputs": list(self.outputs),
            "references": list(self.references),
            "noise": list(self.noise),
            "commands": list(self.commands),
            "raw_outputs": list(self.raw_outputs),
            "units": dict(self.units),
            "A": self.A.tolist(),
            "B": self.B.tolist(),
            "C": self.C.tolist(),
            "D": self.D.tolist(),
            "Br": self.Br.tolist(),
            "G": self.G.tolist(),
            "P": self.P.tolist(),
        }
