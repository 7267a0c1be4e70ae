"""Gain schedules over the envelope and their robustness check between neighbouring points.

``run_schedule(settings, workers=N)`` (or ``scheduler='tcp://HOST:PORT'`` for a Dask
cluster; ``run_schedules`` for several schedules through one executor) designs a recipe at every
node of a VT × altitude grid, tabulates the gains (:class:`GainSchedule`), checks each node's
controller against its neighbours (ΔA/ΔB/ΔC bound to first order and exactly, closed loops at
the neighbour and the midpoint, optionally CasADi vs JSBSim) and refines the grid where a check
fails.
"""

from flightval.schedule.gains import GainSchedule, ScheduledGains
from flightval.schedule.run import (
    PairCheck,
    PointDesign,
    ScheduleResult,
    ScheduleSettings,
    default_omega,
    make_executor,
    run_schedule,
    run_schedules,
    schedule_executor,
    scheduled_settings,
    settings_from_scenario,
)

__all__ = [
    "GainSchedule",
    "PairCheck",
    "PointDesign",
    "ScheduleResult",
    "ScheduleSettings",
    "ScheduledGains",
    "default_omega",
    "make_executor",
    "run_schedule",
    "run_schedules",
    "schedule_executor",
    "scheduled_settings",
    "settings_from_scenario",
]
