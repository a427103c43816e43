"""``spm-planner workspace``: the body of ``POST /v1/workspace`` answered in process (or by a
service, ``--url``) as JSON, as the route's picture, or as a text summary.

``workspace_request`` builds the body from a file and the command's options; ``answer`` gives
the bytes of each output, computed by the route's own steps
(api.routes.workspace: ``workspace_of``, ``as_response``, ``as_png``); ``summary`` writes the
text from the JSON body alone, so that a service's answer reads the same: the grid, the share
reachable and why the rest is not, the range of cond(J) and, with ``max_condition``, the usable
region with its bounding box and the largest square about the home pose (0, 0) inside it, the
box a first path can be drawn in.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import TYPE_CHECKING, Any

import click

from api.cli.request import members_of, pair, problem, validate

if TYPE_CHECKING:
    import numpy as np

__all__ = ["OUTPUTS", "SUFFIXES", "answer", "summary", "workspace_request"]

OUTPUTS = ("text", "json", "png")
SUFFIXES = {".json": "json", ".png": "png", ".txt": "text"}  # of -o, and the output each picks
PATH = "/v1/workspace"


def workspace_request(request: Path | None, members: dict[str, Any]) -> bytes:
    """The body of POST /v1/workspace: REQUEST's, with the command's options ``members``
    (deg, phi_y, phi_x as text, mechanism as text, the others as they are) set where given."""
    body: dict[str, Any] = {}
    if request is not None:
        loaded = json.loads(request.read_text())
        if not isinstance(loaded, dict):
            raise click.BadParameter(f"{request} is not a JSON object", param_hint="REQUEST")
        body = loaded
    if members.pop("deg"):
        body["angle_unit"] = "deg"
    for name in ("phi_y", "phi_x"):
        bounds = pair(members.pop(name), f"--{name.replace('_', '-')}")
        if bounds is not None:
            body[name] = bounds
    members["mechanism"] = members_of(members["mechanism"], "--mechanism")
    body.update({name: value for name, value in members.items() if value is not None})
    return json.dumps(body).encode()


def answer(raw: bytes, output: str) -> bytes:
    """The ``output`` (OUTPUTS) of the workspace request ``raw``, computed here;
    api.cli.request.RequestFailed with the service's problem if it is refused."""
    from api.routes import workspace as route
    from api.schemas import WorkspaceRequest
    from planner.errors import PlannerError

    body: WorkspaceRequest = validate(WorkspaceRequest, raw, PATH)
    try:
        grid, axis_y, axis_x = route.workspace_of(body)
        if output == "png":
            return route.as_png(body, grid)
        text = route.as_response(body, grid, axis_y, axis_x).model_dump_json()
    except PlannerError as exc:
        raise problem(exc, raw, PATH) from None
    return (summary(json.loads(text)) if output == "text" else text).encode()


def _box(mask: np.ndarray, axis_y: np.ndarray, axis_x: np.ndarray) -> str:
    """The bounding box of the True cells of ``mask`` (L, M), as text."""
    import numpy as np

    rows, columns = np.flatnonzero(mask.any(axis=1)), np.flatnonzero(mask.any(axis=0))
    return (
        f"phi_y {axis_y[columns[0]]:g} .. {axis_y[columns[-1]]:g}, "
        f"phi_x {axis_x[rows[0]]:g} .. {axis_x[rows[-1]]:g}"
    )


def _square(mask: np.ndarray, axis_y: np.ndarray, axis_x: np.ndarray) -> float | None:
    """The largest r such that every grid pose with |phi_y| and |phi_x| below r is in
    ``mask``, or None when (0, 0) is not."""
    import numpy as np

    distance = np.maximum(np.abs(axis_y)[None, :], np.abs(axis_x)[:, None])  # (L, M)
    home = distance == distance.min()
    if distance.min() > 0 or not mask[home].all():
        return None
    outside = distance[~mask]
    return float(outside.min() if outside.size else distance.max())


def _region(name: str, mask: np.ndarray, axis_y: np.ndarray, axis_x: np.ndarray, unit: str) -> str:
    count = int(mask.sum())
    line = f"{name}: {100 * count / mask.size:.1f} % ({count} poses)"
    if count:
        line += f", {_box(mask, axis_y, axis_x)} {unit}"
        r = _square(mask, axis_y, axis_x)
        if r is not None:
            line += f"; every pose with |phi_y|, |phi_x| < {r:g} {unit}"
    return line


def summary(body: dict[str, Any]) -> str:
    """The text summary of a ``POST /v1/workspace`` JSON body."""
    import numpy as np  # not at the top: the CLI imports this module (api.cli.commands)

    unit = body["angle_unit"]
    axis_y, axis_x = np.array(body["phi_y"]), np.array(body["phi_x"])
    reachable = np.array(body["reachable"], dtype=bool)
    reason = np.array(body["reason"], dtype=object)
    step = axis_y[1] - axis_y[0] if len(axis_y) > 1 else float("nan")
    lines = [
        f"grid: phi_y {axis_y[0]:g} .. {axis_y[-1]:g} {unit}, phi_x {axis_x[0]:g} .. "
        f"{axis_x[-1]:g} {unit}, step {step:.6g} {unit}: {len(axis_x)} x {len(axis_y)} = "
        f"{reachable.size} poses (rows phi_x, columns phi_y), working mode "
        f"{body['working_mode']}",
        _region("reachable", reachable, axis_y, axis_x, unit),
    ]
    reasons = [name for name in body["reasons"] if name != "reachable"]
    counts = ", ".join(f"{name} {int(np.sum(reason == name))}" for name in reasons)
    lines.append(f"unreachable: {counts}")
    if body["condition_range"] is not None:
        low, high = body["condition_range"]
        lines.append(f"cond(J): {low:.4g} .. {high:.4g}")
    if body.get("usable") is not None:
        usable = np.array(body["usable"], dtype=bool)
        name = f"usable (cond(J) <= {body['max_condition']:g})"
        lines.append(_region(name, usable, axis_y, axis_x, unit))
    rings = f"boundary: {len(body['boundary'])} ring(s)"
    if body.get("usable_boundary") is not None:
        rings += f", usable boundary: {len(body['usable_boundary'])} ring(s)"
    lines.append(rings)
    return "\n".join(lines) + "\n"
