"""What every request body is built of: a finite JSON number, and a body that refuses unknown
members (``api.schemas`` and its parts import them from here)."""

from __future__ import annotations

from typing import Annotated

from pydantic import BaseModel, ConfigDict, Field

__all__ = ["Number"]

# A JSON number, finite; strings and booleans are not numbers here.
Number = Annotated[float, Field(strict=True, allow_inf_nan=False)]


class _Request(BaseModel):
    model_config = ConfigDict(extra="forbid")
