"""Report figures of a point's nonlinear runs: the calm-air command response of each model
beside its linear prediction, and the gusty run beside the linear gust-RMS band.

One compact figure per point replaces the full time-history overlay of the logs (which stay
one click away, in Foxglove or ``flightval replay``).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from flightval.flightlog import (
    TOPIC_OUTPUTS,
    TOPIC_PREDICTION,
    TOPIC_REFERENCE,
    TOPIC_STATE,
    LogData,
)

__all__ = ["plot_point_responses"]

#: Model colours: the same in every figure of a report.
MODEL_COLOURS = {"casadi": "#1565c0", "jsbsim": "#e65100"}
#: Gust-response signals: log topic and field, prediction key (linear_gust_rms), label, scale.
_GUST_SIGNALS = (
    (TOPIC_STATE, "alpha_rad", "alpha", "α [deg]", 180.0 / np.pi),
    (TOPIC_OUTPUTS, "nz_g", "nz", "nz [g]", 1.0),
)
_LABELS = {
    "q_rps": ("q [deg/s]", 180.0 / np.pi),
    "phi_rad": ("φ [deg]", 180.0 / np.pi),
    "beta_rad": ("β [deg]", 180.0 / np.pi),
    "alpha_rad": ("α [deg]", 180.0 / np.pi),
    "nz_g": ("nz [g]", 1.0),
}


def _model(log: LogData) -> str:
    return log.run.get("model", "?")


def _response_topic(log: LogData, field: str) -> str | None:
    for topic in (TOPIC_STATE, TOPIC_OUTPUTS):
        if log.has(topic, field):
            return topic
    return None


def plot_point_responses(
    calm: Sequence[LogData],
    gusty: Sequence[LogData],
    predicted_rms: Mapping[str, Mapping[str, float]],
    path: Path,
    title: str,
) -> Path:
    """The nonlinear runs at one point, compact: commands on the left, gusts on the right.

    Left column, one panel per commanded channel (the /reference fields of the calm-air logs):
    the reference (black, dashed), each model's calm-air nonlinear response (solid) and its
    linear prediction (thin dotted, the log's /prediction/linear topic, from the sampled
    linearised closed loop, ``flightval.simulate.linear_check.linear_command_response``).
    Right column, α and nz of each model's gusty run (solid) over the band of the calm-air
    linear prediction ± the predicted gust RMS (Lyapunov, ``linear_gust_rms``) of that model:
    about 68 % of a Gaussian response lies inside the band.

    Parameters
    ----------
    calm : the calm-air logs of the point (one per model)
    gusty : the gusty logs of the point (one per model and seed)
    predicted_rms : model -> signal ('alpha' [rad], 'nz' [g], ...) -> predicted RMS
    path : PNG file to write
    title : figure title
    """
    from matplotlib.figure import Figure

    fields = list(dict.fromkeys(f for log in calm for f in log.topics.get(TOPIC_REFERENCE, {})))
    fields = [f for f in fields if f in _LABELS]
    rows = max(len(fields), len(_GUST_SIGNALS), 1)
    fig = Figure(figsize=(8.0, 1.55 * rows + 0.7), dpi=72)
    axes = fig.subplots(rows, 2, sharex="col", squeeze=False)
    for r, field in enumerate(fields):
        ax = axes[r, 0]
        label, scale = _LABELS[field]
        for k, log in enumerate(calm):
            colour = MODEL_COLOURS.get(_model(log), "#2e7d32")
            topic = _response_topic(log, field)
            t = log.time_s.get(topic or TOPIC_STATE)
            if topic is not None and t is not None:
                ax.plot(t, scale * log.field(topic, field), color=colour, lw=1.3,
                        label=f"{_model(log)} nonlinear")  # fmt: skip
            if log.has(TOPIC_PREDICTION, field):
                ax.plot(log.time_s[TOPIC_PREDICTION], scale * log.field(TOPIC_PREDICTION, field),
                        ":", color=colour, lw=1.2, label=f"{_model(log)} linear")  # fmt: skip
            if k == 0 and log.has(TOPIC_REFERENCE, field):
                ax.plot(log.time_s[TOPIC_REFERENCE], scale * log.field(TOPIC_REFERENCE, field),
                        "--", color="k", lw=0.9, label="command")  # fmt: skip
        ax.set_ylabel(label, fontsize=8)
        ax.grid(True, alpha=0.3)
        if r == 0:
            ax.set_title("calm air: command response", fontsize=9)
            ax.legend(fontsize=6, ncol=2, loc="best", frameon=False)
    for r, (topic, field, key, label, scale) in enumerate(_GUST_SIGNALS):
        ax = axes[r, 1]
        for log in gusty:
            model = _model(log)
            colour = MODEL_COLOURS.get(model, "#2e7d32")
            if log.has(topic, field):
                ax.plot(log.time_s[topic], scale * log.field(topic, field), color=colour, lw=1.0,
                        label=f"{model} seed {log.run.get('seed', '?')}")  # fmt: skip
            centre = next((c for c in calm if _model(c) == model), None)
            sigma = predicted_rms.get(model, {}).get(key)
            if centre is not None and centre.has(TOPIC_PREDICTION, field) and sigma:
                t = centre.time_s[TOPIC_PREDICTION]
                mid = scale * centre.field(TOPIC_PREDICTION, field)
                ax.fill_between(t, mid - scale * sigma, mid + scale * sigma, color=colour,
                                alpha=0.18, lw=0, label=f"{model} linear ±RMS")  # fmt: skip
        ax.set_ylabel(label, fontsize=8)
        ax.grid(True, alpha=0.3)
        if r == 0:
            ax.set_title("gusts: nonlinear run and linear ±RMS band", fontsize=9)
            ax.legend(fontsize=6, ncol=2, loc="best", frameon=False)
    for r in range(len(fields), rows):
        axes[r, 0].set_visible(False)
    for r in range(len(_GUST_SIGNALS), rows):
        axes[r, 1].set_visible(False)
    for col in range(2):
        axes[rows - 1, col].set_xlabel("time [s]", fontsize=8)
    for ax in axes.flat:
        ax.tick_params(labelsize=7)
    fig.suptitle(title, fontsize=9)
    fig.tight_layout()
    out = Path(path)
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, pil_kwargs={"optimize": True})
    return out


def predicted_rms_by_model(sims: Sequence[Any]) -> dict[str, dict[str, float]]:
    """model -> the linear predicted gust RMS of the first run of that model that has one."""
    out: dict[str, dict[str, float]] = {}
    for s in sims:
        rms = (s.linear_rms or {}).get("predicted_rms")
        if rms and s.model not in out:
            out[s.model] = dict(rms)
    return out
