"""The result of one closed-loop run and its logging channels (the topics of
``flightval.flightlog.schema``, listed in the README's "Log format")."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from flightval.conventions import INPUT_NAMES, OUTPUT_NAMES, STATE_NAMES, WIND_NAMES

#: Log field name (unit in the name) of every state / output / wind name.
FIELD_NAMES: dict[str, str] = {
    "vt": "vt_fps",
    "alpha": "alpha_rad",
    "beta": "beta_rad",
    "phi": "phi_rad",
    "theta": "theta_rad",
    "psi": "psi_rad",
    "p": "p_rps",
    "q": "q_rps",
    "r": "r_rps",
    "north": "north_ft",
    "east": "east_ft",
    "alt": "alt_ft",
    "power": "power_pct",
    "nz": "nz_g",
    "ny": "ny_g",
    "qbar": "qbar_psf",
    "mach": "mach",
    "u_w": "u_w_fps",
    "v_w": "v_w_fps",
    "w_w": "w_w_fps",
    "p_w": "p_w_rps",
    "q_w": "q_w_rps",
    "r_w": "r_w_rps",
    "throttle": "throttle",
    "elevator": "elevator_deg",
    "aileron": "aileron_deg",
    "rudder": "rudder_deg",
}

DEPARTURE_REASONS: dict[int, str] = {
    1: "non-finite state (NaN or inf)",
    2: "alpha beyond data range",
    3: "beta beyond data range",
    4: "ground contact (alt below the ground limit)",
    5: "overspeed (mach beyond limit)",
    6: "underspeed (vt below limit)",
}


def field_name(name: str) -> str:
    """Log field of a convention name (e.g. 'q' -> 'q_rps'); unknown names pass unchanged."""
    return FIELD_NAMES.get(name, name)


@dataclass(frozen=True, eq=False)
class SimResult:
    """One closed-loop nonlinear run, sampled at the controller rate.

    Attributes
    ----------
    model : 'casadi' or 'jsbsim'
    t_s : sample times [s], t_s[k] = k dt_s, shape (n,)
    dt_s : controller (sample) period [s]
    x : states (n, 13), ``conventions.STATE_NAMES``
    y : outputs (n, 4): nz, ny [g], qbar [lbf/ft^2], mach
    u_cmd : commands to throttle [0-1] and actuators [deg] after position limits (n, 4)
    surfaces_deg : actual elevator, aileron, rudder positions (n, 3) [deg]
    controller_state : (n, nc), names ``controller_state_names``
    measured, noise : (n, nm) measured signals and the noise added, names ``measurement_names``
    reference : absolute references (n, nr), names ``reference_names``
    gust : body-axis wind seen by the model (n, 6), ``conventions.WIND_NAMES``
    gains : (n, ng) named gains (scheduled or constant), names ``gain_names``
    events : list of (t_s, level, text), level in {'info', 'warning', 'error'}
    departed : whether the run stopped on a departure
    departure_reason, departure_time_s : why and when (None when not departed)
    wall_time_s : wall-clock time of the run [s]
    info : plain-data description (trim, controller, gust, notes)
    trim_outputs : model outputs (nz, ny, qbar, mach) at the start trim in calm air (the
        reference of ``rms_deviation`` for outputs: y[0] already carries the first gust sample)
    """

    model: str
    t_s: np.ndarray
    dt_s: float
    x: np.ndarray
    y: np.ndarray
    u_cmd: np.ndarray
    surfaces_deg: np.ndarray
    controller_state: np.ndarray
    controller_state_names: tuple[str, ...]
    measured: np.ndarray
    noise: np.ndarray
    measurement_names: tuple[str, ...]
    reference: np.ndarray
    reference_names: tuple[str, ...]
    gust: np.ndarray
    gains: np.ndarray
    gain_names: tuple[str, ...]
    events: list = field(default_factory=list)
    departed: bool = False
    departure_reason: str | None = None
    departure_time_s: float | None = None
    wall_time_s: float = 0.0
    info: dict = field(default_factory=dict)
    trim_outputs: np.ndarray | None = None

    @property
    def n(self) -> int:
        return int(self.t_s.shape[0])

    def signal(self, name: str) -> np.ndarray:
        """A state or output by convention name (e.g. 'alpha', 'nz')."""
        if name in STATE_NAMES:
            return self.x[:, STATE_NAMES.index(name)]
        if name in OUTPUT_NAMES:
            return self.y[:, OUTPUT_NAMES.index(name)]
        raise KeyError(f"{name!r}: not a state or output name")

    def rms_deviation(self, name: str, t_from_s: float = 0.0) -> float:
        """RMS of a signal about its trim value, over t >= t_from_s.

        The trim value of a state is x[0] (runs start at their trim); of an output the calm-air
        ``trim_outputs`` when known, else y[0].
        """
        s = self.signal(name)
        ref = s[0]
        if name in OUTPUT_NAMES and self.trim_outputs is not None:
            ref = float(self.trim_outputs[OUTPUT_NAMES.index(name)])
        sel = self.t_s >= t_from_s
        return float(np.sqrt(np.mean((s[sel] - ref) ** 2)))

    def channels(self) -> dict[str, dict[str, np.ndarray]]:
        """Topic -> field -> 1-D array (n,): the data topics of ``flightval.flightlog.schema``."""
        col = lambda a, i: np.ascontiguousarray(a[:, i], dtype=float)  # noqa: E731
        return {
            "/aircraft/state": {field_name(s): col(self.x, i) for i, s in enumerate(STATE_NAMES)},
            "/aircraft/outputs": {
                field_name(s): col(self.y, i) for i, s in enumerate(OUTPUT_NAMES)
            },
            "/controls/command": {
                field_name(s): col(self.u_cmd, i) for i, s in enumerate(INPUT_NAMES)
            },
            "/controls/surface": {
                field_name(s): col(self.surfaces_deg, i) for i, s in enumerate(INPUT_NAMES[1:])
            },
            "/controller/state": {
                s: col(self.controller_state, i) for i, s in enumerate(self.controller_state_names)
            },
            "/controller/gains": {s: col(self.gains, i) for i, s in enumerate(self.gain_names)},
            "/reference": {
                field_name(s): col(self.reference, i) for i, s in enumerate(self.reference_names)
            },
            "/gust": {field_name(s): col(self.gust, i) for i, s in enumerate(WIND_NAMES)},
            "/sensors/measured": {
                field_name(s): col(self.measured, i) for i, s in enumerate(self.measurement_names)
            },
            "/sensors/noise": {
                field_name(s): col(self.noise, i) for i, s in enumerate(self.measurement_names)
            },
        }

    def to_dict(self) -> dict:
        """Plain-data summary (no time series)."""
        last = {field_name(s): float(v) for s, v in zip(STATE_NAMES, self.x[-1], strict=True)}
        return {
            "model": self.model,
            "n_samples": self.n,
            "dt_s": self.dt_s,
            "duration_s": float(self.t_s[-1] + self.dt_s) if self.n else 0.0,
            "departed": self.departed,
            "departure_reason": self.departure_reason,
            "departure_time_s": self.departure_time_s,
            "wall_time_s": self.wall_time_s,
            "final_state": last,
            "rms_deviation": {
                field_name(s): self.rms_deviation(s) for s in ("alpha", "q", "nz", "beta", "p")
            },
            "max_abs_surface_deg": {
                field_name(s): float(np.max(np.abs(self.surfaces_deg[:, i])))
                for i, s in enumerate(INPUT_NAMES[1:])
            },
            "events": [[float(t), lvl, txt] for t, lvl, txt in self.events],
            "info": self.info,
        }
