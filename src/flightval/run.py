"""The main job (``flightval run``): a façade over ``flightval.pipeline`` (the stages and
``run_scenario``) and ``flightval.report.run_report`` (the run's report and summary)."""

from flightval.pipeline.differences import model_differences
from flightval.pipeline.results import PointRun, RunResult, SimRun
from flightval.pipeline.run import run_scenario
from flightval.pipeline.simulate_stage import run_estimator_on
from flightval.pipeline.validate import check_scheduler
from flightval.report.run_report import terminal_summary

__all__ = [
    "PointRun",
    "RunResult",
    "SimRun",
    "check_scheduler",
    "model_differences",
    "run_estimator_on",
    "run_scenario",
    "terminal_summary",
]
