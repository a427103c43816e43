"""The workspace as data: ``POST /v1/workspace`` (JSON, or a picture to ``Accept: image/png``)
and ``POST /v1/workspace.png`` (the picture, for clients generated from the OpenAPI schema).

The grid's axes are built in the request's angle_unit, each value exact to the step
(planner.model.workspace.grid_axis: from -60 every 0.5 deg, -60.0 and -59.5, never
-59.99999999999999), and converted to SI; planner.model.workspace classifies every pose of the
grid, computes cond(J) where it is reachable, the usable region (cond(J) at most
``max_condition``) and traces both boundaries; the result goes back in the request's
angle_unit, or is drawn by planner.workspace_plot. ``workspace_of``, ``as_response`` and
``as_png`` are the route's steps, which ``spm-planner workspace`` calls too.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from fastapi import APIRouter, Request, Response
from numpy.typing import NDArray

from api import convert
from api.accept import OCTET_STREAM
from api.limits import MAX_ABS_ANGLE
from api.media_type import JSON_MEDIA_TYPE
from api.plan.formats import quality
from api.plan.render import PNG_MEDIA_TYPE
from api.problems import PROBLEM_RESPONSES
from api.schemas import AngleUnit, WorkspaceRequest, WorkspaceResponse
from planner import InvalidInput
from planner.model.workspace import (
    REASON_TEXT,
    REASONS,
    WorkspaceGrid,
    grid_axis,
    grid_size,
    workspace_on_axes,
)
from planner.workspace_plot import plot_workspace

__all__ = ["MAX_WORKSPACE_CELLS", "as_png", "as_response", "router", "workspace_of"]

router = APIRouter(prefix="/v1", tags=["model"])

MAX_WORKSPACE_CELLS = 200_000  # [-] poses of one grid the service computes (about 450 x 450)
FloatArray = NDArray[np.float64]
_BINARY = {"schema": {"type": "string", "format": "binary"}}
_PNG_OK = {
    "description": "The workspace map: reachable poses shaded by cond(J) (log scale), "
    "unreachable ones grey, the boundary of the reachable region and, with max_condition, of "
    "the usable one (dashed)",
    "content": {PNG_MEDIA_TYPE: _BINARY, OCTET_STREAM: _BINARY},
}


def _check_bounds(bounds: tuple[float, float], unit: AngleUnit, field: str) -> None:
    """Each of (low, high) in ``unit`` within the service's angle limit (index 0 or 1)."""
    for i, value in enumerate(bounds):
        if not abs(float(value) * convert.RAD_PER_UNIT[unit]) <= MAX_ABS_ANGLE:
            limit = MAX_ABS_ANGLE / convert.RAD_PER_UNIT[unit]
            raise InvalidInput(
                f"{field}[{i}] = {value} {unit} is outside the service's limit "
                f"|value| <= {limit:.6g} {unit}",
                field=field,
                index=i,
            )


def workspace_of(body: WorkspaceRequest) -> tuple[WorkspaceGrid, FloatArray, FloatArray]:
    """The grid of ``body`` (SI) and its two axes in the request's unit, phi_y (M,) and
    phi_x (L,), exact to the step; InvalidInput naming the field where refused."""
    unit = body.angle_unit
    mech = convert.mechanism(body.mechanism, unit)
    mode = convert.working_mode(body.working_mode)
    for name in ("phi_y", "phi_x"):
        _check_bounds(getattr(body, name), unit, name)
    convert.scalar_to_si(body.step, unit, "step", MAX_ABS_ANGLE, "rad")
    cells = grid_size(*body.phi_y, body.step, "phi_y", unit)
    cells *= grid_size(*body.phi_x, body.step, "phi_x", unit)
    if cells > MAX_WORKSPACE_CELLS:
        raise InvalidInput(
            f"the grid has {cells} poses, above the service's limit of {MAX_WORKSPACE_CELLS}: "
            "choose a larger step or smaller bounds",
            field="step",
        )
    axis_y = grid_axis(*body.phi_y, body.step, "phi_y", unit)
    axis_x = grid_axis(*body.phi_x, body.step, "phi_x", unit)
    scale = convert.RAD_PER_UNIT[unit]
    grid = workspace_on_axes(axis_y * scale, axis_x * scale, mech, mode, body.max_condition)
    return grid, axis_y, axis_x


def _nullable(values: FloatArray) -> list[list[float | None]]:
    return [[x if math.isfinite(x) else None for x in row] for row in values.tolist()]


def as_response(
    body: WorkspaceRequest, grid: WorkspaceGrid, axis_y: FloatArray, axis_x: FloatArray
) -> WorkspaceResponse:
    """The JSON body of ``grid``, its angles in the request's unit (the axes as given)."""
    unit = body.angle_unit
    names = np.array([None, *REASONS[1:]], dtype=object)[grid.reason]
    finite = grid.condition[np.isfinite(grid.condition)]
    usable = grid.usable
    return WorkspaceResponse(
        angle_unit=unit,
        working_mode=body.working_mode,
        phi_y=axis_y.tolist(),
        phi_x=axis_x.tolist(),
        reachable=grid.reachable.tolist(),
        condition_number=_nullable(grid.condition),
        reason=names.tolist(),
        reasons=dict(REASON_TEXT),
        boundary=[convert.angles_from_si(ring, unit) for ring in grid.boundary],
        reachable_fraction=grid.reachable_fraction,
        condition_range=(float(finite.min()), float(finite.max())) if finite.size else None,
        max_condition=body.max_condition,
        usable=None if usable is None else usable.tolist(),
        usable_boundary=None
        if usable is None
        else [convert.angles_from_si(ring, unit) for ring in grid.usable_boundary],
        usable_fraction=grid.usable_fraction,
    )


def as_png(body: WorkspaceRequest, grid: WorkspaceGrid) -> bytes:
    """The picture of ``grid`` (planner.workspace_plot), titled with the mechanism."""
    mech = convert.mechanism(body.mechanism, body.angle_unit)
    angles = ", ".join(
        f"{name} {math.degrees(getattr(mech, name)):.6g}" for name in ("alpha1", "alpha2", "beta")
    )
    return plot_workspace(grid, body.angle_unit, f"{angles} deg, {body.working_mode}")


@router.post(
    "/workspace",
    operation_id="workspace",
    response_model=WorkspaceResponse,
    responses=PROBLEM_RESPONSES,
)
def workspace(body: WorkspaceRequest, request: Request) -> Any:
    """The reachable poses of a grid, why the others are unreachable (which closure, or the
    assembly mode), the Jacobian's condition number, the usable region (cond(J) at most
    max_condition) and the boundaries as closed rings; with ``Accept: image/png`` (preferred
    to JSON), the map as a picture (also ``POST /v1/workspace.png``).

    Row j, column i of each (L, M) member is the pose (phi_y[i], phi_x[j]): rows run along
    phi_x, columns along phi_y. At most 200000 poses (field step).
    """
    grid, axis_y, axis_x = workspace_of(body)
    accept = request.headers.get("accept")
    if accept and quality(accept, PNG_MEDIA_TYPE) > quality(accept, JSON_MEDIA_TYPE):
        return Response(as_png(body, grid), media_type=PNG_MEDIA_TYPE)
    return as_response(body, grid, axis_y, axis_x)


@router.post(
    "/workspace.png",
    operation_id="workspace_png",
    response_class=Response,
    responses={200: _PNG_OK, **PROBLEM_RESPONSES},
)
def workspace_png(body: WorkspaceRequest) -> Response:
    """The workspace map of POST /v1/workspace as a picture, whatever the Accept header."""
    grid, _, _ = workspace_of(body)
    return Response(as_png(body, grid), media_type=PNG_MEDIA_TYPE)
