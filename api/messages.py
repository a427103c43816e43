"""Error messages in the request's angle unit: one unit per response, messages included.

The library writes the poses of its messages in deg (``(57.2958, 0) deg is unreachable``) and
its rates in rad/s; the service's own checks write the request's unit. ``in_unit`` rewrites
every angle-based quantity of a message that is in the other unit, ``(a, b) deg``, ``[a, b]
rad/s``, ``x rad/s^2``, ``alpha1=a, beta=b deg``, into ``unit`` (6 significant digits), and
leaves everything else (torques, times, counts) as it is. api.problems applies it to every
PlannerError's detail, in the unit of the request (``request_angle_unit``): one place for all
routes, whatever raised the error (the route, the library, a solver process).
"""

from __future__ import annotations

import json
import math
import re

from starlette.requests import Request

from api.schemas import AngleUnit

__all__ = ["in_unit", "request_angle_unit"]

_NUMBER = r"[-+]?(?:\d+(?:\.\d*)?|\.\d+)(?:[eE][-+]?\d+)?"
_ITEM = rf"(?:[A-Za-z_]\w*\s*=\s*)?{_NUMBER}"  # 25, or a named value alpha1=25
_ITEMS = rf"{_ITEM}(?:,\s*{_ITEM})*"
# A number, a list of them (bare, in parentheses or brackets), then an angle-based unit.
_QUANTITY = re.compile(
    rf"(?<![\w.])(?P<value>\({_ITEMS}\)|\[{_ITEMS}\]|{_ITEMS}) ?"
    r"(?P<unit>deg|rad)(?P<per>/s(?:\^[23])?)?(?![\w^])"
)
_VALUE = re.compile(rf"(?P<name>[A-Za-z_]\w*\s*=\s*)?(?P<number>{_NUMBER})")
_FACTOR: dict[tuple[AngleUnit, AngleUnit], float] = {
    ("rad", "deg"): 180.0 / math.pi,
    ("deg", "rad"): math.pi / 180.0,
}


def in_unit(message: str, unit: AngleUnit) -> str:
    """``message`` with every angle-based quantity in the other unit converted to ``unit``."""

    def convert(match: re.Match[str]) -> str:
        source: AngleUnit = "deg" if match["unit"] == "deg" else "rad"
        if source == unit:
            return match[0]
        factor = _FACTOR[source, unit]

        def number(value: re.Match[str]) -> str:
            return f"{value['name'] or ''}{float(value['number']) * factor:.6g}"

        return f"{_VALUE.sub(number, match['value'])} {unit}{match['per'] or ''}"

    return _QUANTITY.sub(convert, message)


def request_angle_unit(request: Request) -> AngleUnit:
    """The ``angle_unit`` of a request's JSON body, "rad" (the default) when it has none.

    Read from the body as the route parsed it: Starlette keeps it on the request (``_body``)
    that the route and its exception handlers share; a request whose body was never read
    (a GET) has the default.
    """
    raw = getattr(request, "_body", b"")
    try:
        body = json.loads(raw) if raw else None
    except ValueError:
        return "rad"
    unit = body.get("angle_unit") if isinstance(body, dict) else None
    return "deg" if unit == "deg" else "rad"
