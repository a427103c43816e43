"""The workspace as data: ``POST /v1/workspace``.

The request's bounds and step are converted to SI (api.convert); planner.model.workspace classifies
every pose of the grid, computes cond(J) where it is reachable and traces the boundary; the
result goes back in the request's angle_unit.
"""

from __future__ import annotations

import math

import numpy as np
from fastapi import APIRouter

from api import convert
from api.limits import MAX_ABS_ANGLE
from api.problems import PROBLEM_RESPONSES
from api.schemas import AngleUnit, WorkspaceRequest, WorkspaceResponse
from planner import InvalidInput
from planner.model.workspace import REASON_TEXT, REASONS, grid_size, workspace_grid

__all__ = ["MAX_WORKSPACE_CELLS", "router"]

router = APIRouter(prefix="/v1", tags=["model"])

MAX_WORKSPACE_CELLS = 200_000  # [-] poses of one grid the service computes (about 450 x 450)


def _bounds_to_si(bounds: tuple[float, float], unit: AngleUnit, field: str) -> tuple[float, float]:
    """(low, high) in ``unit`` as rad, each within the service's angle limit (index 0 or 1)."""
    low, high = (float(v) * convert.RAD_PER_UNIT[unit] for v in bounds)
    for i, value in enumerate((low, high)):
        if not abs(value) <= MAX_ABS_ANGLE:
            limit = MAX_ABS_ANGLE / convert.RAD_PER_UNIT[unit]
            raise InvalidInput(
                f"{field}[{i}] = {bounds[i]} {unit} is outside the service's limit "
                f"|value| <= {limit:.6g} {unit}",
                field=field,
                index=i,
            )
    return low, high


@router.post("/workspace", responses=PROBLEM_RESPONSES)
def workspace(body: WorkspaceRequest) -> WorkspaceResponse:
    """The reachable poses of a grid, why the others are unreachable (which closure, or the
    assembly mode), the Jacobian's condition number and the boundary as closed rings.

    Row j, column i of each (L, M) member is the pose (phi_y[i], phi_x[j]). At most
    200000 poses (field step).
    """
    unit = body.angle_unit
    mech = convert.mechanism(body.mechanism, unit)
    mode = convert.working_mode(body.working_mode)
    y_range = _bounds_to_si(body.phi_y, unit, "phi_y")
    x_range = _bounds_to_si(body.phi_x, unit, "phi_x")
    step = convert.scalar_to_si(body.step, unit, "step", MAX_ABS_ANGLE, "rad")
    cells = grid_size(*y_range, step, "phi_y") * grid_size(*x_range, step, "phi_x")
    if cells > MAX_WORKSPACE_CELLS:
        raise InvalidInput(
            f"the grid has {cells} poses, above the service's limit of {MAX_WORKSPACE_CELLS}: "
            "choose a larger step or smaller bounds",
            field="step",
        )
    grid = workspace_grid(y_range, x_range, step, mech, mode)
    scale = convert.RAD_PER_UNIT[unit]
    cond = grid.condition
    names = np.array([None, *REASONS[1:]], dtype=object)[grid.reason]
    finite = cond[np.isfinite(cond)]
    return WorkspaceResponse(
        angle_unit=unit,
        working_mode=body.working_mode,
        phi_y=(grid.phi_y / scale).tolist(),
        phi_x=(grid.phi_x / scale).tolist(),
        reachable=grid.reachable.tolist(),
        condition_number=[[x if math.isfinite(x) else None for x in row] for row in cond.tolist()],
        reason=names.tolist(),
        reasons=dict(REASON_TEXT),
        boundary=[convert.angles_from_si(ring, unit) for ring in grid.boundary],
        reachable_fraction=grid.reachable_fraction,
        condition_range=(float(finite.min()), float(finite.max())) if finite.size else None,
    )
