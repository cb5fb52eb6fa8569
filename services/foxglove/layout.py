"""A Foxglove layout for a run: a top-down map, a chase 3-D view, plots of heading and clearance.

May touch: nothing (it builds a dict; the caller writes it).

Import it in Foxglove (Layouts, Import from file) after opening an exported run or connecting
to ``shipsim run --foxglove``. The panels read the topics of :mod:`.scene` and the json
topics of :mod:`.sink` (``/shipsim/vessel/<id>/guidance`` and ``.../clearance``).
"""

from __future__ import annotations


def _topics(vessel_ids: list[str]) -> dict:
    out = {"/world/obstacles": {"visible": True}}
    for vid in vessel_ids:
        for part in ("hull", "mission", "track"):
            out[f"/vessel/{vid}/{part}"] = {"visible": True}
        out[f"/vessel/{vid}/scan"] = {"visible": True, "colorMode": "flat", "flatColor": "#1f77b4ff", "pointSize": 3}
    return out


def _plot(title: str, paths: list[tuple[str, str]], unit: str) -> dict:
    return {
        "title": f"{title} ({unit})",
        "paths": [
            {"value": p, "label": label, "enabled": True, "timestampMethod": "receiveTime"} for p, label in paths
        ],
        "showXAxisLabels": True,
        "showYAxisLabels": True,
        "showLegend": True,
        "legendDisplay": "top",
        "isSynced": True,
        "xAxisVal": "timestamp",
    }


def layout(vessel_ids: list[str]) -> dict:
    """The layout for a run with these vessels (the first one is followed by the chase view)."""
    vids = list(vessel_ids) or ["own"]
    lead = vids[0]
    grid = {
        "grid": {
            "layerId": "foxglove.Grid",
            "visible": True,
            "frameId": "world",
            "size": 400,
            "divisions": 40,
            "lineWidth": 1,
            "color": "#24854080",
            "position": [0, 0, 0],
            "rotation": [0, 0, 0],
        }
    }
    heading = [(f"/shipsim/vessel/{v}/guidance.{f}.@degrees", f"{v} {f}") for v in vids for f in ("psi", "psi_d")]
    clearance = [(f"/shipsim/vessel/{v}/clearance.min_clearance", f"{v} clearance") for v in vids]
    return {
        "configById": {
            "3D!map": {
                "followMode": "follow-none",
                "followTf": "world",
                "layers": grid,
                "topics": _topics(vids),
                "cameraState": {
                    "perspective": False,
                    "distance": 180,
                    "phi": 0,
                    "thetaOffset": 0,
                    "targetOffset": [0, 0, 0],
                    "target": [0, 0, 0],
                    "targetOrientation": [0, 0, 0, 1],
                    "fovy": 45,
                    "near": 0.5,
                    "far": 5000,
                },
                "scene": {"enableStats": False, "transforms": {"showLabel": False}},
            },
            "3D!chase": {
                "followMode": "follow-pose",
                "followTf": lead,
                "layers": grid,
                "topics": _topics(vids),
                "cameraState": {
                    "perspective": True,
                    "distance": 25,
                    "phi": 65,
                    "thetaOffset": 180,
                    "targetOffset": [0, 0, 0],
                    "target": [0, 0, 0],
                    "targetOrientation": [0, 0, 0, 1],
                    "fovy": 45,
                    "near": 0.5,
                    "far": 5000,
                },
                "scene": {"enableStats": False},
            },
            "Plot!heading": _plot("Heading and desired heading", heading, "deg"),
            "Plot!clearance": _plot("Minimum clearance", clearance, "m"),
        },
        "globalVariables": {},
        "userNodes": {},
        "playbackConfig": {"speed": 1},
        "layout": {
            "direction": "row",
            "splitPercentage": 55,
            "first": "3D!map",
            "second": {
                "direction": "column",
                "splitPercentage": 50,
                "first": "3D!chase",
                "second": {"direction": "column", "first": "Plot!heading", "second": "Plot!clearance"},
            },
        },
    }
