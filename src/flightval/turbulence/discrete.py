"""Discrete "1-cosine" gusts (MIL-F-8785C, 3.7.5) as a body-axis gust record.

MIL-F-8785C's discrete gust builds up over the gust length d_m [ft] and is then held:

    v(x) = 0                                 x < 0
    v(x) = (v_m / 2) (1 - cos(pi x / d_m))   0 <= x <= d_m
    v(x) = v_m                               x > d_m

with x = V (t - t_0) the distance flown into the gust [ft] (frozen field, V the true airspeed
[ft/s]). The ``"pulse"`` shape is the full cosine that rises over d_m and falls back to zero
over the next d_m (the tuned discrete gust of the transport-aircraft gust-load rules, e.g. EASA
CS-25.341(a), written with the gradient distance H = d_m): v(x) = (v_m / 2)(1 - cos(pi x / d_m))
for 0 <= x <= 2 d_m, else 0. Its equivalent frequency is omega = pi V / d_m [rad/s]: a pulse of
length d_m = pi V / omega_sp excites the short-period mode at omega_sp the most.

The gust acts in the body y-z plane at the direction angle ``direction_deg``: w_w = v cos(d)
(down, vertical, d = 0), v_w = v sin(d) (right, lateral, d = 90 deg). Gust rates are not
modelled (the standard's discrete gust is translational). Part of :mod:`flightval.turbulence`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal, get_args

import numpy as np

from flightval.errors import InputError
from flightval.turbulence.generate import GustHistory

__all__ = ["DiscreteGust", "DiscreteGustShape", "add_gust", "discrete_gust_history"]

#: ``"mil_8785c"``: build-up over d_m, then held (MIL-F-8785C 3.7.5); ``"pulse"``: rise over
#: d_m and back to zero over the next d_m.
DiscreteGustShape = Literal["mil_8785c", "pulse"]


@dataclass(frozen=True)
class DiscreteGust:
    """One discrete gust.

    Attributes
    ----------
    amplitude_fps : v_m, the gust velocity reached [ft/s] (0: no gust)
    length_ft : d_m, the build-up length [ft], > 0
    onset_s : time the aircraft enters the gust [s]
    direction_deg : direction in the body y-z plane [deg]: 0 vertical (w_w > 0, down), 90
        lateral (v_w > 0, from the left, to the right)
    shape : ``"mil_8785c"`` or ``"pulse"`` (module docstring)
    """

    amplitude_fps: float
    length_ft: float
    onset_s: float = 1.0
    direction_deg: float = 0.0
    shape: DiscreteGustShape = "mil_8785c"

    def __post_init__(self) -> None:
        if not (self.length_ft > 0 and math.isfinite(self.length_ft)):
            raise InputError(f"discrete gust length_ft {self.length_ft!r}: allowed > 0 ft")
        if self.shape not in get_args(DiscreteGustShape):
            allowed = ", ".join(get_args(DiscreteGustShape))
            raise InputError(f"discrete gust shape {self.shape!r}: allowed {allowed}")

    def velocity(self, t_s: np.ndarray, vt_fps: float) -> np.ndarray:
        """The gust velocity v(t) [ft/s] along its direction at the times ``t_s`` [s], flown
        at the true airspeed ``vt_fps`` [ft/s]."""
        x = float(vt_fps) * (np.asarray(t_s, float) - self.onset_s)
        ratio = np.clip(x / self.length_ft, 0.0, 2.0)
        v = 0.5 * self.amplitude_fps * (1.0 - np.cos(math.pi * ratio))
        if self.shape == "mil_8785c":
            v = np.where(ratio >= 1.0, self.amplitude_fps, v)
        v = np.where(x < 0.0, 0.0, v)
        return np.where(ratio >= 2.0, 0.0, v) if self.shape == "pulse" else v

    def frequency_rps(self, vt_fps: float) -> float:
        """The equivalent frequency pi V / d_m [rad/s] at the true airspeed ``vt_fps``."""
        return math.pi * float(vt_fps) / self.length_ft


def discrete_gust_history(
    gust: DiscreteGust, vt_fps: float, dt_s: float, n_samples: int
) -> GustHistory:
    """The gust as a body-axis record (u_w = 0, v_w, w_w [ft/s], no gust rates).

    Parameters
    ----------
    gust : the discrete gust
    vt_fps : true airspeed the frozen field is flown at [ft/s]
    dt_s : sample step [s]
    n_samples : samples (t = 0, dt, ..., (n - 1) dt)
    """
    if not dt_s > 0 or n_samples < 1:
        raise InputError(f"gust record dt_s={dt_s!r}, n={n_samples!r}: allowed dt > 0, n >= 1")
    t = np.arange(n_samples) * float(dt_s)
    v = gust.velocity(t, vt_fps)
    d = math.radians(gust.direction_deg)
    values = np.zeros((n_samples, 6))
    values[:, 1] = v * math.sin(d)
    values[:, 2] = v * math.cos(d)
    info = {
        "kind": "discrete",
        "standard": "MIL-F-8785C 3.7.5 (1-cosine)",
        "amplitude_fps": gust.amplitude_fps,
        "length_ft": gust.length_ft,
        "onset_s": gust.onset_s,
        "direction_deg": gust.direction_deg,
        "shape": gust.shape,
        "vt_fps": float(vt_fps),
    }
    return GustHistory(t, values, float(dt_s), info)


def add_gust(a: GustHistory | None, b: GustHistory | None) -> GustHistory | None:
    """The sum of two gust records of the same step (either None: the other)."""
    if a is None or b is None:
        return a if b is None else b
    if a.n != b.n or abs(a.dt_s - b.dt_s) > 1e-12 * a.dt_s:
        raise InputError(f"gust records of {a.n} and {b.n} samples / steps differ: cannot add")
    return GustHistory(
        np.array(a.t_s), a.values + b.values, a.dt_s, {"kind": "sum", "parts": [a.info, b.info]}
    )
