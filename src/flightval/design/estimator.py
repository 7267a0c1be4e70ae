"""``Estimator``: a state estimator designed at one envelope point, as the software runs it.

An estimator is not a controller: it commands no plant input and closes no loop. It is a
continuous linear system from the measurements and the known inputs (e.g. the elevator
command) to the estimated signals, all deviations from the calm-air trim in the units of
``docs/architecture.md`` (nz [g], q [rad/s], elevator [deg]). A ``Design`` that carries one
(``Design.estimator``) is an estimator design; the stages decide by that, never by a recipe
name.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from flightval.lti import LinearSystem

__all__ = ["Estimator"]


@dataclass(frozen=True)
class Estimator:
    """A continuous linear estimator and the assumptions it was designed for.

    Attributes
    ----------
    system : x̂' = A x̂ + B v, ŷ = C x̂ + D v with v = [measurements; known inputs] (its
        ``inputs``) and ŷ the estimates (its ``outputs``), deviations from the calm-air trim
    measurements : names of the measured signals, the first inputs of ``system`` (e.g. 'nz'
        [g], 'q' [rad/s])
    known_inputs : names of the known plant inputs, the last inputs of ``system`` (e.g.
        'elevator' [deg], the actuator command)
    measurement_noise : assumed continuous white-noise intensity of each measurement, as a
        standard deviation per sqrt(rad/s) (e.g. [g], [rad/s]); a sampled sensor at step dt
        [s] has per-sample standard deviation ``measurement_noise / sqrt(dt)``
    process_noise : assumed intensity of each process-noise input of the design model (the
        gust shaping filters' white noise, bias random walks), in the model's noise order
    predicted_error_rms : steady-state RMS of the estimation error of each estimate
        (``estimates`` order), from the filter's error covariance [unit of the estimate]
    name : what the estimator is (e.g. 'alpha/gust Kalman estimator')
    """

    system: LinearSystem
    measurements: tuple[str, ...]
    known_inputs: tuple[str, ...]
    measurement_noise: tuple[float, ...]
    process_noise: tuple[float, ...]
    predicted_error_rms: tuple[float, ...]
    name: str = ""

    def __post_init__(self) -> None:
        expected = (*self.measurements, *self.known_inputs)
        if tuple(self.system.inputs) != expected:
            raise ValueError(
                f"estimator {self.name!r}: system inputs {self.system.inputs} are not the "
                f"measurements then the known inputs {expected}"
            )
        if len(self.measurement_noise) != len(self.measurements):
            raise ValueError(
                f"estimator {self.name!r}: {len(self.measurement_noise)} noise intensities for "
                f"{len(self.measurements)} measurements"
            )
        if len(self.predicted_error_rms) != len(self.estimates):
            raise ValueError(
                f"estimator {self.name!r}: {len(self.predicted_error_rms)} predicted error RMS "
                f"values for {len(self.estimates)} estimates"
            )

    @property
    def estimates(self) -> tuple[str, ...]:
        """Names of the estimated signals (the outputs of ``system``)."""
        return tuple(self.system.outputs)

    def predicted_rms(self, estimate: str) -> float:
        """The predicted steady-state error RMS of one estimate [its unit].

        Raises
        ------
        KeyError
            For a name that is not one of ``estimates``.
        """
        if estimate not in self.estimates:
            raise KeyError(f"{estimate!r} is not an estimate of {self.name!r}: {self.estimates}")
        return self.predicted_error_rms[self.estimates.index(estimate)]

    def discretize(self, dt_s: float) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """The estimator as sampled software: exact zero-order-hold (Ad, Bd, Cd, Dd) at step
        ``dt_s`` [s], x̂[k+1] = Ad x̂[k] + Bd v[k], ŷ[k] = Cd x̂[k] + Dd v[k]."""
        s = self.system
        import scipy.signal

        ad, bd, cd, dd, _ = scipy.signal.cont2discrete((s.A, s.B, s.C, s.D), dt_s, method="zoh")
        return ad, bd, cd, dd
