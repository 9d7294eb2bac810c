"""The request bodies and query parameters of the service's POST endpoints, for its OpenAPI schema.

The endpoints read their bodies themselves (a JSON object or an uploaded file, decoded in a
worker), so FastAPI cannot derive these from annotations; they are stated here and given to
the routes as ``openapi_extra``. Units: times [s], positions [m], heights and δ [m].
"""

from __future__ import annotations

from typing import Any

from ifrecon.service.archive import ARCHIVES

_NUMBERS: dict[str, Any] = {"type": "array", "items": {"type": "number"}}
EXPORT_FORMATS = ("lerobot", "robomimic", "joint-trajectory", "joint-csv")
"""An export job's formats (:data:`ifrecon.io.exports.EXPORTERS`, not imported here: the
schema loads without the exporters' dependencies; a test keeps the two the same)."""


def _rows(width: int) -> dict[str, Any]:
    return {"type": "array", "items": {"type": "array", "items": {"type": "number"},
                                       "minItems": width, "maxItems": width}}


POSES: dict[str, Any] = {
    "type": "object", "required": ["time", "position", "orientation"],
    "properties": {
        "time": _NUMBERS | {"description": "sample times [s], strictly increasing"},
        "position": _rows(3) | {"description": "tool positions [m], base frame"},
        "orientation": _rows(4) | {"description": "unit quaternions (x, y, z, w)"},
    },
}
"""A pose trajectory: what a check needs."""

INTERFACE: dict[str, Any] = {"oneOf": [
    {"type": "string", "description": "a built-in interface: sip-puff or joystick"},
    {"type": "object", "required": ["modes"], "description": "an inline definition",
     "properties": {"name": {"type": "string"}, "modes": {"type": "array", "items": {
         "type": "array", "items": {"type": "string"}}}, "cycles": {"type": "boolean"},
         "frame": {"type": "string", "enum": ["base", "tool"]}}}]}

DEMONSTRATION: dict[str, Any] = {
    "type": "object",
    "required": ["time", "position", "orientation", "gripper", "mode", "interface"],
    "properties": POSES["properties"] | {
        "gripper": _NUMBERS | {"description": "gripper command in [0, 1], 0 open"},
        "mode": {"type": "array", "items": {"type": "integer"},
                 "description": "1-based control mode; 0 in a lifted sample (with a mask)"},
        "interface": INTERFACE,
        "mask": {"type": "array", "items": {"type": "array", "items": {"type": "integer"}}},
        "clearance": _NUMBERS | {"description": "distance to the nearest obstacle [m]"},
        "joints": {"type": "array", "items": _NUMBERS, "description": "joint angles [rad]"},
        "robot": {"type": "string"},
    },
}
"""A demonstration: what a lift needs, and what it answers."""

_CHECK_OPTIONS: dict[str, dict[str, Any]] = {
    "robot": {"type": "string", "description": "a served robot, e.g. xarm7"},
    "frame": {"type": "string", "description": "the frame the poses are of"},
    "solver": {"type": "string", "description": "the IK's QP backend (active-set)"},
    "search": {"type": "boolean"}, "self_collision": {"type": "boolean"},
    "table": {"type": ["number", "null"], "description": "table height [m]; null: none"},
}
PARAMS: dict[str, Any] = {
    "type": "object", "description": "the lift's parameters (ReconstructionParams)",
    "properties": {"epsilon": {"type": "integer", "minimum": 1,
                               "description": "minimum segment length [samples]"},
                   "delta": {"type": "number", "minimum": 0,
                             "description": "environment threshold [m]"}}}

SCENE: dict[str, Any] = {
    "type": "object", "description": "obstacles in the robot's base frame (the scene format of "
    "ifrecon.robot.scene, JSON form; no meshes in a request): sizes, radii, xyz [m], rpy [rad]",
    "properties": {"obstacles": {"type": "array", "items": {
        "type": "object", "required": ["type"],
        "properties": {"name": {"type": "string"},
                       "type": {"type": "string", "enum": ["box", "sphere", "cylinder"]},
                       "size": _NUMBERS, "radius": {"type": "number"},
                       "length": {"type": "number"}, "xyz": _NUMBERS, "rpy": _NUMBERS}}}}}
"""An inline scene of a check, a lift or a job."""

_FILES: dict[str, Any] = {
    "text/csv": {"schema": {"type": "string", "description": "a CSV demonstration file"}},
    "application/octet-stream": {"schema": {"type": "string", "format": "binary",
                                            "description": "an NPZ demonstration file"}},
}


def _query(names: dict[str, dict[str, Any]]) -> list[dict[str, Any]]:
    return [{"name": k, "in": "query", "required": False, "schema": v,
             "description": "with an uploaded file: " + v.get("description", k)}
            for k, v in names.items()]


_UPLOAD_OPTIONS: dict[str, dict[str, Any]] = {
    "interface": {"type": "string", "description": "a file's interface"},
    "name": {"type": "string", "description": "the file's name in messages"},
    "scene": {"type": "string", "description": "an inline scene as JSON text"}}

CHECK: dict[str, Any] = {
    "requestBody": {"required": True, "content": {"application/json": {"schema": {
        "type": "object", "required": ["demonstration", "robot"],
        "properties": {"demonstration": POSES, "scene": SCENE} | _CHECK_OPTIONS}}} | _FILES},
    "parameters": _query(_CHECK_OPTIONS | _UPLOAD_OPTIONS),
}
"""``POST /v1/check``: a JSON body, or a file with the options in the query."""

RECONSTRUCT: dict[str, Any] = {
    "requestBody": {"required": True, "content": {"application/json": {"schema": {
        "type": "object", "required": ["demonstration"],
        "properties": {"demonstration": DEMONSTRATION, "params": PARAMS,
                       "robot": _CHECK_OPTIONS["robot"], "frame": _CHECK_OPTIONS["frame"],
                       "solver": _CHECK_OPTIONS["solver"], "scene": SCENE}}}} | _FILES},
    "parameters": [
        {"name": "format", "in": "query", "required": False,
         "schema": {"type": "string", "enum": ["json", "csv"]},
         "description": "csv: the lifted demonstration's CSV file"},
        *_query({k: _CHECK_OPTIONS[k] for k in ("robot", "frame", "solver")} | _UPLOAD_OPTIONS
                | {"epsilon": PARAMS["properties"]["epsilon"],
                   "delta": PARAMS["properties"]["delta"]})],
}
"""``POST /v1/reconstruct``: a JSON body, or a file with the options in the query."""

_ARCHIVE: dict[str, Any] = {"schema": {
    "type": "string", "format": "binary", "description": "a dataset archive of CSV/NPZ files "
    "(and a scene file), or with topics / features of ROS bags / LeRobot datasets (and their "
    "map's TOML file), extracted under --data-dir; the options in the query"}}

JOB: dict[str, Any] = {
    "requestBody": {"required": True, "content": {"application/json": {"schema": {
        "type": "object", "required": ["kind", "path"],
        "properties": {"kind": {"type": "string", "enum": ["check", "reconstruct", "export"]},
                       "path": {"type": "string",
                                "description": "a folder under the server's --data-dir (with "
                                "topics: a bag or a folder of bags; with features: a LeRobot "
                                "dataset or a folder of them)"},
                       "interface": {"type": "string"}, "params": PARAMS,
                       "format": {"type": "string", "enum": list(EXPORT_FORMATS),
                                  "description": "export: the dataset's format"},
                       "lift": {"type": "string", "enum": ["raw", "paper", "kinematic"],
                                "description": "export: the lift (default kinematic with "
                                "a robot, else paper)"},
                       "task": {"type": "string", "description": "export: the task label"},
                       "topics": {"type": "object", "description": "the path is a ROS bag "
                                  "read through this topic map (its TOML as JSON)"},
                       "features": {"type": "object", "description": "the path is a LeRobot "
                                    "dataset read through this feature map (its TOML as "
                                    "JSON)"},
                       "scene": {"oneOf": [SCENE, {"type": "string", "description":
                                                   "a scene file in the job's folder"}]}}
        | _CHECK_OPTIONS}}} | dict.fromkeys(ARCHIVES, _ARCHIVE)},
    "parameters": [{"name": "kind", "in": "query", "required": False, "schema": {
        "type": "string", "enum": ["check", "reconstruct", "export"]},
        "description": "with an archive: what the job does"},
        *_query(_CHECK_OPTIONS | {"interface": _UPLOAD_OPTIONS["interface"],
                                  "scene": {"type": "string", "description": "a scene "
                                            "file in the archive, or an inline scene as "
                                            "JSON text"},
                                  "topics": {"type": "string", "description": "the archive "
                                             "holds ROS bags: a topic map's TOML file in it, "
                                             "or the map as JSON text"},
                                  "features": {"type": "string", "description": "the "
                                               "archive holds LeRobot datasets: a feature "
                                               "map's TOML file in it, or the map as JSON "
                                               "text"}})],
}
"""``POST /v1/jobs``."""
