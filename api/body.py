"""A JSON body read and validated as FastAPI reads a route's body, for a body that does not come
through a route (a ``/v1/stream`` frame): the same exceptions, so api.problems answers it with
the same problem as ``POST`` would.

``parse_json`` is ``json.loads`` (Starlette's ``Request.json``): a ``JSONDecodeError`` becomes a
schema violation ``json_invalid`` at its character (RequestValidationError, 422), anything else
it raises (a body nested too deeply) FastAPI's 400. ``validate_body`` validates the data with a
model in python mode, from attributes, every location under ``body``.
"""

from __future__ import annotations

import json
from typing import Any, TypeVar

from fastapi.exceptions import RequestValidationError
from pydantic import BaseModel, ValidationError
from starlette.exceptions import HTTPException as StarletteHTTPException

from api.problems import FASTAPI_PARSE_ERROR

__all__ = ["parse_json", "validate_body"]

M = TypeVar("M", bound=BaseModel)


def parse_json(raw: str | bytes) -> Any:
    """The value of the JSON text ``raw``; RequestValidationError, or a 400, if JSON cannot
    read it."""
    try:
        return json.loads(raw)
    except json.JSONDecodeError as exc:
        error = {
            "type": "json_invalid",
            "loc": ("body", exc.pos),
            "msg": "JSON decode error",
            "input": {},
            "ctx": {"error": exc.msg},
        }
        raise RequestValidationError([error], body=exc.doc) from None
    except Exception:  # nested too deeply (RecursionError), bytes that are not text
        raise StarletteHTTPException(400, FASTAPI_PARSE_ERROR) from None


def validate_body(model: type[M], data: Any) -> M:
    """``data`` (a parsed body) as ``model``; RequestValidationError listing every violation."""
    try:
        return model.model_validate(data, from_attributes=True)
    except ValidationError as exc:
        errors = [{**e, "loc": ("body", *e["loc"])} for e in exc.errors(include_url=False)]
        raise RequestValidationError(errors, body=data) from None
