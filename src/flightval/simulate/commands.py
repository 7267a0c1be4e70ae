"""Pilot / reference commands: small frozen descriptions sampled into reference sequences.

Every command adds an increment to the trim value of one reference signal (named like the
controller's reference, e.g. 'q' [rad/s], 'phi' [rad], 'nz' [g]); the reference sequence a run
feeds the controller is the absolute value trim + sum of the commands on that signal.

Rate feed-forward: a reference named ``<signal>_rate`` (e.g. 'alt_rate' [ft/s], 'vt_rate'
[ft/s^2], as the outer loops of ``flightval.design.autopilot`` take) is not commanded itself:
it carries the time derivative of the commands on ``<signal>`` (each command's ``rate``,
exact; steps, doublets and bank-to-bank jumps have rate 0 between their jumps and contribute
nothing).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from flightval.errors import InputError


@dataclass(frozen=True)
class Step:
    """Step of ``amplitude`` on ``signal`` at ``t_start_s`` [s] (units of the signal)."""

    signal: str
    amplitude: float
    t_start_s: float = 1.0

    def sample(self, t_s: np.ndarray) -> np.ndarray:
        return np.where(t_s >= self.t_start_s - 1e-12, self.amplitude, 0.0)

    def events(self) -> list[tuple[float, str]]:
        return [(self.t_start_s, f"command step {self.signal} 0 -> {self.amplitude:g}")]

    def rate(self, t_s: np.ndarray) -> np.ndarray:
        """Time derivative of the command between its jumps (0) [signal units / s]."""
        return np.zeros_like(np.asarray(t_s, float))


@dataclass(frozen=True)
class Doublet:
    """+amplitude for ``width_s`` then -amplitude for ``width_s``, from ``t_start_s``."""

    signal: str
    amplitude: float
    t_start_s: float = 1.0
    width_s: float = 1.0

    def sample(self, t_s: np.ndarray) -> np.ndarray:
        t0, w = self.t_start_s - 1e-12, self.width_s
        out = np.where((t_s >= t0) & (t_s < t0 + w), self.amplitude, 0.0)
        return out - np.where((t_s >= t0 + w) & (t_s < t0 + 2 * w), self.amplitude, 0.0)

    def events(self) -> list[tuple[float, str]]:
        return [
            (
                self.t_start_s,
                f"command doublet {self.signal} +-{self.amplitude:g}, {self.width_s:g} s each",
            )
        ]

    def rate(self, t_s: np.ndarray) -> np.ndarray:
        """Time derivative of the command between its jumps (0) [signal units / s]."""
        return np.zeros_like(np.asarray(t_s, float))


@dataclass(frozen=True)
class Ramp:
    """Ramp at ``rate_per_s`` from ``t_start_s`` to ``t_end_s``, then held."""

    signal: str
    rate_per_s: float
    t_start_s: float = 1.0
    t_end_s: float = 2.0

    def sample(self, t_s: np.ndarray) -> np.ndarray:
        return self.rate_per_s * (np.clip(t_s, self.t_start_s, self.t_end_s) - self.t_start_s)

    def events(self) -> list[tuple[float, str]]:
        return [
            (
                self.t_start_s,
                f"command ramp {self.signal} {self.rate_per_s:g}/s until {self.t_end_s:g} s",
            )
        ]

    def rate(self, t_s: np.ndarray) -> np.ndarray:
        """Time derivative: ``rate_per_s`` on [t_start_s, t_end_s), else 0."""
        t = np.asarray(t_s, float)
        return np.where(
            (t >= self.t_start_s - 1e-12) & (t < self.t_end_s - 1e-12), self.rate_per_s, 0.0
        )


@dataclass(frozen=True)
class Transition:
    """A change of ``change`` on ``signal`` from ``t_start_s`` to ``t_end_s`` with rounded
    corners: a trapezoidal rate profile rising linearly over ``blend_s`` to the peak rate
    R = change / (T - blend_s) (T = t_end_s - t_start_s), held, and falling over ``blend_s``.

    With tau = t - t_start_s: R tau^2 / (2 b) for tau < b, R (tau - b / 2) up to T - b,
    change - R (T - tau)^2 / (2 b) up to T, then ``change`` (b = ``blend_s``; the value and
    its rate are continuous, the second derivative bounded by R / b). For an altitude or speed
    change flown by the outer loops, R / b is the commanded vertical or longitudinal
    acceleration at the corners [signal units / s^2].
    """

    signal: str
    change: float
    t_start_s: float = 1.0
    t_end_s: float = 2.0
    blend_s: float = 0.0

    def __post_init__(self) -> None:
        span = self.t_end_s - self.t_start_s
        if not (span > 0 and 0.0 <= self.blend_s <= span / 2):
            raise InputError(
                f"transition command {self.signal!r}: needs t_end_s > t_start_s and "
                f"0 <= blend_s <= (t_end_s - t_start_s) / 2, got {self.t_start_s:g}, "
                f"{self.t_end_s:g}, {self.blend_s:g}"
            )

    @property
    def peak_rate(self) -> float:
        """R [signal units / s]."""
        return self.change / (self.t_end_s - self.t_start_s - self.blend_s)

    def sample(self, t_s: np.ndarray) -> np.ndarray:
        span, b, r = self.t_end_s - self.t_start_s, self.blend_s, self.peak_rate
        tau = np.clip(np.asarray(t_s, float) - self.t_start_s, 0.0, span)
        if b == 0.0:
            return r * tau
        return np.where(
            tau < b,
            r * tau**2 / (2 * b),
            np.where(
                tau < span - b, r * (tau - b / 2), self.change - r * (span - tau) ** 2 / (2 * b)
            ),
        )

    def rate(self, t_s: np.ndarray) -> np.ndarray:
        """Time derivative of :meth:`sample` [signal units / s]."""
        span, b, r = self.t_end_s - self.t_start_s, self.blend_s, self.peak_rate
        tau = np.asarray(t_s, float) - self.t_start_s
        inside = (tau >= 0.0) & (tau < span)
        if b == 0.0:
            return np.where(inside, r, 0.0)
        return np.where(inside, r * np.clip(np.minimum(tau, span - tau) / b, 0.0, 1.0), 0.0)

    def events(self) -> list[tuple[float, str]]:
        return [
            (
                self.t_start_s,
                f"command transition {self.signal} by {self.change:g} until {self.t_end_s:g} s "
                f"(corners {self.blend_s:g} s)",
            )
        ]


@dataclass(frozen=True)
class BankToBank:
    """Bank-to-bank rolls: +amplitude at ``t_start_s``, then alternating sign every ``hold_s``
    for ``reversals`` reversals, then back to 0 (signal usually 'phi' [rad])."""

    signal: str = "phi"
    amplitude: float = 0.5236
    t_start_s: float = 1.0
    hold_s: float = 4.0
    reversals: int = 2

    def sample(self, t_s: np.ndarray) -> np.ndarray:
        k = np.floor((t_s - self.t_start_s + 1e-12) / self.hold_s)
        on = (k >= 0) & (k <= self.reversals)
        return np.where(on, self.amplitude * np.where(k % 2 == 0, 1.0, -1.0), 0.0)

    def events(self) -> list[tuple[float, str]]:
        return [
            (
                self.t_start_s,
                f"command bank-to-bank {self.signal} +-{self.amplitude:g}, "
                f"{self.reversals} reversals every {self.hold_s:g} s",
            )
        ]

    def rate(self, t_s: np.ndarray) -> np.ndarray:
        """Time derivative of the command between its jumps (0) [signal units / s]."""
        return np.zeros_like(np.asarray(t_s, float))


@dataclass(frozen=True)
class Tabulated:
    """Tabulated pilot input: linear interpolation of (t_s, values), held beyond the ends."""

    signal: str
    t_s: tuple[float, ...]
    values: tuple[float, ...]

    def __post_init__(self) -> None:
        t = np.asarray(self.t_s, dtype=float)
        if t.size < 1 or t.size != len(self.values) or np.any(np.diff(t) <= 0):
            raise InputError(
                f"tabulated command {self.signal!r}: t_s and values must have the same length "
                "(>= 1) and t_s must increase"
            )

    def sample(self, t_s: np.ndarray) -> np.ndarray:
        return np.interp(t_s, np.asarray(self.t_s, float), np.asarray(self.values, float))

    def events(self) -> list[tuple[float, str]]:
        return [(float(self.t_s[0]), f"command table {self.signal} with {len(self.t_s)} points")]

    def rate(self, t_s: np.ndarray) -> np.ndarray:
        """Slope of the segment each time lies in (0 beyond the ends) [signal units / s]."""
        t = np.asarray(t_s, float)
        tt = np.asarray(self.t_s, float)
        if tt.size < 2:
            return np.zeros_like(t)
        slopes = np.diff(np.asarray(self.values, float)) / np.diff(tt)
        k = np.searchsorted(tt, t, side="right") - 1
        inside = (k >= 0) & (k < tt.size - 1)
        return np.where(inside, slopes[np.clip(k, 0, slopes.size - 1)], 0.0)


Command = Step | Doublet | Ramp | BankToBank | Tabulated | Transition

#: Suffix of a rate feed-forward reference (module docstring).
RATE_SUFFIX = "_rate"


def reference_sequence(
    commands: tuple[Command, ...] | list[Command],
    reference_names: tuple[str, ...],
    reference_trim: np.ndarray,
    t_s: np.ndarray,
) -> np.ndarray:
    """Absolute reference sequence, shape (n, len(reference_names)).

    Raises
    ------
    InputError
        When a command names a signal that the controller has no reference for.
    """
    out = np.tile(np.asarray(reference_trim, dtype=float), (t_s.size, 1))
    for c in commands:
        rate_ref = c.signal + RATE_SUFFIX
        if rate_ref in reference_names:
            out[:, reference_names.index(rate_ref)] += c.rate(t_s)
        if c.signal not in reference_names or c.signal.endswith(RATE_SUFFIX):
            raise InputError(
                f"command on {c.signal!r}: the controller has no such reference; allowed: "
                + (", ".join(r for r in reference_names if not r.endswith(RATE_SUFFIX)) or "(none)")
            )
        out[:, reference_names.index(c.signal)] += c.sample(t_s)
    return out
