"""Model parameters of ``flightval.models.parameters`` applied to JSBSim's F-16, where it can.

JSBSim exposes the F-16's mass properties only through its point masses and fuel tanks:
``inertia/weight-lbs``, ``inertia/cg-x-in``, ``inertia/i??-slugs_ft2`` and
``inertia/empty-weight-lbs`` are read-only, ``inertia/pointmass-weight-lbs[0]`` (the 230 lbf
pilot), ``inertia/pointmass-location-X-inches[0]`` and ``propulsion/tank[i]/contents-lbs`` are
writable. The aerodynamic functions of the bundled ``aircraft/f16/f16.xml`` are products of
tables and flight variables with no scale-factor property, so the aerodynamic multipliers are
not exposed (they could be by patching the XML, which flightval does not do). The mapping is
``JSBSIM_PARAMETERS`` (docs/uncertainty.md, "JSBSim").

Applied (``apply_parameters``, on a freshly loaded FDM, before its trim):

* ``mass`` (multiplier on the total weight) and ``xcg_shift`` [fraction of cbar, positive
  aft] together through the pilot point mass: its weight takes the change of weight (it may
  become negative: JSBSim accepts a negative point mass, which removes weight) and its
  structural X location (positive aft in JSBSim) is set so that ``inertia/cg-x-in`` is the
  nominal c.g. plus ``xcg_shift * metrics/cbarw-ft * 12`` in. The fuel tanks are not used
  (``run_ic`` restores their initial contents). Moving or loading the point mass also changes
  the inertias (parallel-axis terms, a few percent for 0.02 cbar): ``apply_parameters``
  returns what JSBSim reports afterwards.
"""

from __future__ import annotations

from collections.abc import Mapping

from flightval.errors import InputError
from flightval.models.parameters import PARAMETER_NAMES

__all__ = ["JSBSIM_PARAMETERS", "apply_parameters", "mass_properties"]

#: Parameter name -> how JSBSim's F-16 takes it ("not exposed: ..." when it does not).
JSBSIM_PARAMETERS: dict[str, str] = {
    **{
        name: "not exposed: no scale-factor property in f16.xml's aerodynamic functions"
        for name in PARAMETER_NAMES
        if name.endswith(("_static", "_effectiveness")) or name.startswith("damping_")
    },
    "thrust": "not exposed: propulsion/engine[0]/thrust-lbs is computed by FGTurbine each step",
    "mass": "inertia/pointmass-weight-lbs[0] takes the change of weight (c.g. kept)",
    "jxx": "not exposed: inertia/ixx-slugs_ft2 is read-only (the XML <ixx> only)",
    "jyy": "not exposed: inertia/iyy-slugs_ft2 is read-only (the XML <iyy> only)",
    "jzz": "not exposed: inertia/izz-slugs_ft2 is read-only (the XML <izz> only)",
    "jxz": "not exposed: inertia/ixz-slugs_ft2 is read-only (the XML <ixz> only)",
    "xcg_shift": "inertia/pointmass-location-X-inches[0] moved to set inertia/cg-x-in",
    "actuator_bandwidth": "simulation side (flightval's closed loop), not a JSBSim property",
    "actuator_delay_s": "simulation side (flightval's closed loop), not a JSBSim property",
    "sensor_bias": "simulation side (flightval's measurements), not a JSBSim property",
    "sensor_noise": "simulation side (flightval's measurements), not a JSBSim property",
}

#: Parameters ``apply_parameters`` applies on JSBSim.
APPLIED = ("mass", "xcg_shift")

_MASS_PROPS = (
    "inertia/weight-lbs", "inertia/cg-x-in", "inertia/ixx-slugs_ft2", "inertia/iyy-slugs_ft2",
    "inertia/izz-slugs_ft2", "inertia/ixz-slugs_ft2", "propulsion/total-fuel-lbs",
)  # fmt: skip


def mass_properties(fdm) -> dict[str, float]:
    """Weight [lbf], c.g. X [in, structural frame, positive aft], inertias [slug ft^2] and
    fuel [lbf] as JSBSim reports them (after ``run_ic``)."""
    return {p: float(fdm[p]) for p in _MASS_PROPS}


def apply_parameters(fdm, values: Mapping[str, float]) -> dict[str, float]:
    """Apply the parameters JSBSim exposes (``APPLIED``) to a loaded FDM.

    Parameters
    ----------
    fdm : a ``jsbsim.FGFDMExec`` with the F-16 loaded (``new_fdm``), before its trim
    values : parameter name -> value (``mass`` multiplier [-], ``xcg_shift`` [fraction of
        cbar]); other names of ``flightval.models.parameters`` are not applied on JSBSim
        (``JSBSIM_PARAMETERS`` says why)

    Returns
    -------
    dict
        ``mass_properties`` after the change (``run_ic`` has been called).

    Raises
    ------
    InputError
        For an unknown name, or a mass that leaves the point mass without weight.
    """
    unknown = sorted(set(values) - set(PARAMETER_NAMES))
    if unknown:
        raise InputError(f"parameters {unknown}: unknown; allowed: {', '.join(PARAMETER_NAMES)}")
    k_mass = float(values.get("mass", 1.0))
    shift = float(values.get("xcg_shift", 0.0))
    fdm.run_ic()
    nominal = mass_properties(fdm)
    if k_mass == 1.0 and shift == 0.0:
        return nominal
    weight, x_cg = nominal["inertia/weight-lbs"], nominal["inertia/cg-x-in"]
    pm_w, pm_x = "inertia/pointmass-weight-lbs[0]", "inertia/pointmass-location-X-inches[0]"
    w_pm, x_pm = float(fdm[pm_w]), float(fdm[pm_x])
    # the rest of the aircraft keeps its weight and first moment
    rest_w, rest_moment = weight - w_pm, weight * x_cg - w_pm * x_pm
    new_weight = k_mass * weight
    new_w_pm = new_weight - rest_w
    if abs(new_w_pm) < 1.0:
        raise InputError(
            f"JSBSim mass multiplier {k_mass:g}: the point mass that carries the change would "
            f"weigh {new_w_pm:.2f} lbf and could not place the c.g.; allowed: mass != "
            f"{rest_w / weight:.5f}"
        )
    target_in = x_cg + shift * float(fdm["metrics/cbarw-ft"]) * 12.0
    fdm[pm_w] = new_w_pm
    fdm[pm_x] = (new_weight * target_in - rest_moment) / new_w_pm
    fdm.run_ic()
    return mass_properties(fdm)
