"""Foxglove side of run logs: the JSON schema of the /events messages, the
geodesy and quaternion helpers for /aircraft/pose and /aircraft/fix, and the Foxglove layout
generator (:func:`foxglove_layout`)."""

from __future__ import annotations

import json
import math
from typing import TypeVar

import numpy as np

from flightval.flightlog.schema import (
    TOPIC_COMMAND,
    TOPIC_EVENTS,
    TOPIC_FIX,
    TOPIC_GUST,
    TOPIC_OUTPUTS,
    TOPIC_POSE,
    TOPIC_REFERENCE,
    TOPIC_STATE,
    TOPIC_SURFACE,
)

_F = TypeVar("_F", float, np.ndarray)
_WGS84_A_M = 6378137.0
_WGS84_E2 = 6.69437999014e-3

# JSON schema of the Foxglove message type written as JSON (/events; field names and types
# as in the foxglove schemas' jsonschema definitions; Foxglove recognises it by its title).
# /aircraft/pose and /aircraft/fix are ROS 2 CDR messages (:mod:`flightval.flightlog.cdr`).
_TIME = {
    "type": "object",
    "properties": {"sec": {"type": "integer"}, "nsec": {"type": "integer"}},
}
_FOXGLOVE_SCHEMAS: dict[str, dict] = {
    "foxglove.Log": {
        "title": "foxglove.Log",
        "type": "object",
        "properties": {
            "timestamp": _TIME,
            "level": {"type": "integer"},
            "message": {"type": "string"},
            "name": {"type": "string"},
            "file": {"type": "string"},
            "line": {"type": "integer"},
        },
    },
}


def euler_to_quaternion(phi_rad: float, theta_rad: float, psi_rad: float) -> tuple[float, ...]:
    """Quaternion (x, y, z, w) of the 3-2-1 Euler rotation body -> NED.

    Stevens & Lewis, *Aircraft Control and Simulation*, 3rd ed., eq. (1.8-18).
    """
    cf, sf = math.cos(phi_rad / 2), math.sin(phi_rad / 2)
    ct, st = math.cos(theta_rad / 2), math.sin(theta_rad / 2)
    cp, sp = math.cos(psi_rad / 2), math.sin(psi_rad / 2)
    w = cf * ct * cp + sf * st * sp
    x = sf * ct * cp - cf * st * sp
    y = cf * st * cp + sf * ct * sp
    z = cf * ct * sp - sf * st * cp
    return (x, y, z, w)


def euler_to_quaternions(
    phi_rad: np.ndarray, theta_rad: np.ndarray, psi_rad: np.ndarray
) -> np.ndarray:
    """Quaternions (n, 4) as (x, y, z, w) of 3-2-1 Euler rotations body -> NED, vectorised
    (the formula of :func:`euler_to_quaternion`)."""
    cf, sf = np.cos(phi_rad / 2), np.sin(phi_rad / 2)
    ct, st = np.cos(theta_rad / 2), np.sin(theta_rad / 2)
    cp, sp = np.cos(psi_rad / 2), np.sin(psi_rad / 2)
    out = np.empty((np.size(phi_rad), 4))
    out[:, 0] = sf * ct * cp - cf * st * sp
    out[:, 1] = cf * st * cp + sf * ct * sp
    out[:, 2] = cf * ct * sp - sf * st * cp
    out[:, 3] = cf * ct * cp + sf * st * sp
    return out


def ned_to_geodetic(north_m: _F, east_m: _F, origin: tuple[float, float, float]) -> tuple[_F, _F]:
    """Latitude and longitude [deg] of points north/east [m] of a geodetic origin (floats or
    arrays).

    Flat Earth about the origin with the WGS-84 meridian and prime-vertical radii of curvature
    M = a(1-e²)/(1-e² sin²φ)^1.5, N = a/(1-e² sin²φ)^0.5.
    """
    lat0 = math.radians(origin[0])
    s2 = math.sin(lat0) ** 2
    r_meridian = _WGS84_A_M * (1 - _WGS84_E2) / (1 - _WGS84_E2 * s2) ** 1.5
    r_normal = _WGS84_A_M / math.sqrt(1 - _WGS84_E2 * s2)
    deg = 180.0 / math.pi
    lat = origin[0] + (north_m / r_meridian) * deg
    lon = origin[1] + (east_m / (r_normal * math.cos(lat0))) * deg
    return lat, lon


# --------------------------------------------------------------------------------------------
# Foxglove layout
# --------------------------------------------------------------------------------------------


def _mosaic(direction: str, items: list) -> object:
    """Foxglove (react-mosaic) split tree with equal shares for ``items``."""
    if len(items) == 1:
        return items[0]
    return {
        "direction": direction,
        "first": items[0],
        "second": _mosaic(direction, items[1:]),
        "splitPercentage": round(100.0 / len(items), 3),
    }


def foxglove_layout() -> dict:
    """The Foxglove layout for run logs (the repo's ``foxglove/flightval-layout.json``).

    Classic layout JSON (``configById`` + mosaic ``layout``, as the Foxglove app exports and
    imports it). Left: tabs "Longitudinal" (alpha, q, nz with their references, elevator
    command and surface, gusts) and "Lateral" (beta, phi, p and r, aileron and rudder). Right:
    a 3D panel following the ``aircraft`` frame, a Map on /aircraft/fix, the /events log.
    """
    config: dict[str, dict] = {}

    def plot(pid: str, title: str, *series: tuple[str, str, bool]) -> str:
        config[f"Plot!{pid}"] = {
            "foxglovePanelTitle": title,
            "paths": [
                {
                    "value": path,
                    "label": label,
                    "enabled": True,
                    "timestampMethod": "receiveTime",
                    "lineStyle": "dashed" if dashed else "solid",
                }
                for path, label, dashed in series
            ],
            "showLegend": True,
            "legendDisplay": "floating",
            "showXAxisLabels": True,
            "showYAxisLabels": True,
            "isSynced": True,
            "xAxisVal": "timestamp",
        }
        return f"Plot!{pid}"

    def response(pid: str, topic: str, name: str, title: str) -> str:
        return plot(
            pid,
            title,
            (f"{topic}.{name}", name, False),
            (f"{TOPIC_REFERENCE}.{name}", f"reference {name}", True),
        )

    longitudinal = [
        response("alpha", TOPIC_STATE, "alpha_rad", "alpha [rad]"),
        response("q", TOPIC_STATE, "q_rps", "q [rad/s]"),
        response("nz", TOPIC_OUTPUTS, "nz_g", "nz [g]"),
        plot(
            "elevator",
            "elevator [deg]",
            (f"{TOPIC_COMMAND}.elevator_deg", "command", True),
            (f"{TOPIC_SURFACE}.elevator_deg", "surface", False),
        ),
        plot(
            "gust",
            "gust [ft/s]",
            (f"{TOPIC_GUST}.u_w_fps", "u_w_fps", False),
            (f"{TOPIC_GUST}.v_w_fps", "v_w_fps", False),
            (f"{TOPIC_GUST}.w_w_fps", "w_w_fps", False),
        ),
    ]
    lateral = [
        response("beta", TOPIC_STATE, "beta_rad", "beta [rad]"),
        response("phi", TOPIC_STATE, "phi_rad", "phi [rad]"),
        plot(
            "pr",
            "p, r [rad/s]",
            (f"{TOPIC_STATE}.p_rps", "p_rps", False),
            (f"{TOPIC_REFERENCE}.p_rps", "reference p_rps", True),
            (f"{TOPIC_STATE}.r_rps", "r_rps", False),
        ),
        plot(
            "latsurf",
            "aileron, rudder [deg]",
            (f"{TOPIC_COMMAND}.aileron_deg", "aileron command", True),
            (f"{TOPIC_SURFACE}.aileron_deg", "aileron", False),
            (f"{TOPIC_COMMAND}.rudder_deg", "rudder command", True),
            (f"{TOPIC_SURFACE}.rudder_deg", "rudder", False),
        ),
    ]
    config["Tab!signals"] = {
        "activeTabIdx": 0,
        "tabs": [
            {"title": "Longitudinal", "layout": _mosaic("column", longitudinal)},
            {"title": "Lateral", "layout": _mosaic("column", lateral)},
        ],
    }
    config["3D!aircraft"] = {
        "foxglovePanelTitle": "aircraft",
        "followTf": "aircraft",
        "followMode": "follow-position",
        "scene": {},
        "transforms": {},
        "topics": {TOPIC_POSE: {"visible": True}},
        "layers": {
            "grid": {
                "layerId": "foxglove.Grid",
                "visible": True,
                "frameId": "world",
                "size": 2000,
                "divisions": 20,
                "position": [0, 0, 0],
                "rotation": [0, 0, 0],
            }
        },
        "cameraState": {
            "perspective": True,
            "distance": 80,
            "phi": 60,
            "thetaOffset": 45,
            "target": [0, 0, 0],
            "targetOffset": [0, 0, 0],
            "targetOrientation": [0, 0, 0, 1],
            "fovy": 45,
            "near": 0.5,
            "far": 50000,
        },
    }
    config["Map!track"] = {"layer": "map", "followTopic": TOPIC_FIX, "zoomLevel": 12}
    config["RosOut!events"] = {"topicToRender": TOPIC_EVENTS, "minLogLevel": 1, "searchTerms": []}
    right = {
        "direction": "column",
        "first": "3D!aircraft",
        "second": {
            "direction": "column",
            "first": "Map!track",
            "second": "RosOut!events",
            "splitPercentage": 50,
        },
        "splitPercentage": 50,
    }
    return {
        "configById": config,
        "globalVariables": {},
        "userNodes": {},
        "playbackConfig": {"speed": 1},
        "layout": {
            "direction": "row",
            "first": "Tab!signals",
            "second": right,
            "splitPercentage": 60,
        },
    }


def foxglove_layout_json() -> str:
    """:func:`foxglove_layout` as the text of ``foxglove/flightval-layout.json``."""
    return json.dumps(foxglove_layout(), indent=2) + "\n"
