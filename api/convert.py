"""Request values to planner inputs (SI numpy arrays, Mechanism, WorkingMode) and back.

Degrees exist only here: a request with ``angle_unit = "deg"`` is converted to rad on the way in
and its results back to deg on the way out. The service's limits (``api.limits``) are checked
after conversion, so a huge number in either unit is refused by name and index.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
from numpy.typing import NDArray

from api.schemas import AngleUnit, MechanismOverrides, WorkingModeName
from planner import InvalidInput, Mechanism, WorkingMode
from planner.model.mechanism import PARAMETERS

FloatArray = NDArray[np.float64]

__all__ = [
    "ANGLE_PARAMETERS",
    "RAD_PER_UNIT",
    "WORKING_MODES",
    "angles_from_si",
    "limit_pair_to_si",
    "mechanism",
    "pairs_to_si",
    "require_equal_lengths",
    "require_finite",
    "scalar_to_si",
    "working_mode",
]

# The mechanism parameters that are angles (alpha1, alpha2, beta).
ANGLE_PARAMETERS = tuple(name for name, spec in PARAMETERS.items() if spec.unit == "rad")
WORKING_MODES: dict[WorkingModeName, WorkingMode] = {
    "positive": WorkingMode(1, 1),
    "negative": WorkingMode(-1, -1),
}
RAD_PER_UNIT: dict[AngleUnit, float] = {"rad": 1.0, "deg": math.pi / 180.0}  # [rad/unit]


def pairs_to_si(
    values: Sequence[tuple[float, float]], unit: AngleUnit, field: str, limit: float, si: str
) -> FloatArray:
    """``values`` (N, 2) in ``unit`` [-, /s or /s^2] as rad-based SI, each within ``limit``.

    ``si`` names the SI unit of ``limit`` ("rad", "rad/s", "rad/s^2") for the message.
    """
    scale = RAD_PER_UNIT[unit]
    array = np.asarray(values, dtype=float).reshape(-1, 2) * scale
    bad = np.flatnonzero(~(np.abs(array) <= limit).all(axis=1))
    if bad.size:
        i = int(bad[0])
        shown = si.replace("rad", unit, 1)
        raise InvalidInput(
            f"{field}[{i}] = {list(values[i])} {shown} is outside the service's limit "
            f"|value| <= {limit / scale:.6g} {shown}",
            field=field,
            index=i,
        )
    return array


def angles_from_si(array: FloatArray, unit: AngleUnit) -> list[tuple[float, float]]:
    """(N, 2) rad-based values as a list of pairs in ``unit``."""
    scaled = np.asarray(array, dtype=float) / RAD_PER_UNIT[unit]
    return [(float(a), float(b)) for a, b in scaled.tolist()]


def mechanism(overrides: MechanismOverrides | None, unit: AngleUnit) -> Mechanism:
    """Table 1 with the given parameters replaced (alpha1, alpha2, beta in ``unit``).

    Mechanism's own checks raise InvalidInput naming ``mechanism`` or ``mechanism.<name>``.
    """
    if overrides is None:
        return Mechanism()
    values = overrides.model_dump(exclude_none=True)
    for name in ANGLE_PARAMETERS:
        if name in values:
            values[name] *= RAD_PER_UNIT[unit]
    return Mechanism(**values)


def working_mode(name: WorkingModeName) -> WorkingMode:
    return WORKING_MODES[name]


def require_equal_lengths(reference: str, lengths: dict[str, int]) -> None:
    """Every list named in ``lengths`` has as many items as the one named ``reference``."""
    expected = lengths[reference]
    for field, length in lengths.items():
        if length != expected:
            raise InvalidInput(
                f"{field} has {length} items but {reference} has {expected}: "
                "they must have equal lengths",
                field=field,
                index=min(length, expected),
            )


def require_finite(array: FloatArray, what: str, field: str) -> None:
    """Refuse a result with a non-finite row, naming the input row it came from."""
    bad = np.flatnonzero(~np.isfinite(array).reshape(len(array), -1).all(axis=1))
    if bad.size:
        i = int(bad[0])
        raise InvalidInput(
            f"the {what} of {field}[{i}] is not finite: the input is at or too near a "
            "singularity of the mechanism",
            field=field,
            index=i,
        )


def scalar_to_si(value: float, unit: AngleUnit, field: str, limit: float, si: str) -> float:
    """``value`` in ``unit`` (per s, per s^2 ...) as rad-based SI, at most ``limit`` [``si``]."""
    scale = RAD_PER_UNIT[unit]
    converted = float(value) * scale
    if not abs(converted) <= limit:
        shown = si.replace("rad", unit, 1)
        raise InvalidInput(
            f"{field} = {value} {shown} is outside the service's limit "
            f"|value| <= {limit / scale:.6g} {shown}",
            field=field,
        )
    return converted


def limit_pair_to_si(
    values: tuple[float, float], unit: AngleUnit, field: str, limit: float, si: str
) -> tuple[float, float]:
    """A per-actuator limit (2,) in ``unit`` as SI, each at most ``limit`` [``si``]; an error
    names the actuator in ``index`` (0 or 1)."""
    scale = RAD_PER_UNIT[unit]
    converted = (float(values[0]) * scale, float(values[1]) * scale)
    for i, v in enumerate(converted):
        if not abs(v) <= limit:
            shown = si.replace("rad", unit, 1)
            raise InvalidInput(
                f"{field}[{i}] (actuator {i + 1}) = {values[i]} {shown} is outside the "
                f"service's limit {limit / scale:.6g} {shown}",
                field=field,
                index=i,
            )
    return converted
