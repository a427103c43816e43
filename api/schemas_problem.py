"""The body of every refusal: RFC 9457 problem details (``application/problem+json``), and its
schemas for the OpenAPI components. api.problems builds the bodies; this is their description.
"""

from __future__ import annotations

from typing import Any

from pydantic import BaseModel, ConfigDict, Field

__all__ = ["Problem", "ValidationIssue", "problem_schemas"]


class ValidationIssue(BaseModel):
    pointer: str = Field(description="RFC 6901 pointer into the request body")
    type: str
    msg: str
    loc: list[str | int]
    position: int | None = Field(None, description="character offset of a JSON syntax error")


class Problem(BaseModel):
    """RFC 9457 problem details, media type application/problem+json."""

    model_config = ConfigDict(extra="allow")

    type: str
    title: str
    status: int
    detail: str
    field: str | None = Field(None, description="the offending input, e.g. orientations")
    index: int | None = Field(None, description="its row, where it has rows")
    errors: list[ValidationIssue] | None = Field(None, description="each schema violation")
    max_body_bytes: int | None = Field(None, description="the limit, on a 413")
    rate_limit: float | None = Field(None, description="[1/s] the limit, on a 429 rate-limited")
    retry_after: int | None = Field(
        None,
        description="[s] on a 429 rate-limited: when a token is back, as Retry-After says (a "
        "/v1/stream frame has no headers)",
    )


def problem_schemas() -> dict[str, Any]:
    """JSON schemas of Problem and what it refers to, for the OpenAPI components."""
    schema = Problem.model_json_schema(ref_template="#/components/schemas/{model}")
    defs = schema.pop("$defs", {})
    return {"Problem": schema, **defs}
