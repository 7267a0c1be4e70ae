"""The main job as a pipeline: one module per stage, each returning a typed result.

``flightval.pipeline.run.run_scenario`` calls the stages in the order of the chain:

- ``validate``: before-work checks of the scenario and the Dask scheduler;
- ``trim_stage``: trim and linearise every envelope point on every model;
- ``design_stage``: every ``[[design]]`` recipe at every trimmed point;
- ``check_stage``: robustness checks, margins and flying qualities;
- ``schedule_stage``: the gain-schedule check;
- ``simulate_stage``: closed-loop nonlinear runs, logged and replayed;
- ``montecarlo_stage``: Monte Carlo runs through an executor;
- ``differences``: CasADi vs JSBSim trims and runs;
- ``aborted``: results.json of a run that stopped early.

``results`` holds the result dataclasses every stage returns (and ``RunResult``); the report
(``flightval.report.run_report``) reads them and never runs a stage. This package imports
nothing at import time so that ``flightval.pipeline.results`` stays cheap to import.
"""
