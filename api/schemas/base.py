"""What every body is built of: a finite JSON number, a request body that refuses unknown
members and a response body (``api.schemas`` and its parts import them from here).

Both build their validators when first used (``defer_build``), not when the class is made, so
that a one-shot ``spm-planner plan`` builds only the models of the request it validates (all of
them at import: 30 ms more). The service builds every one with ``build_deferred`` before it
declares a route, so that FastAPI's adapters of them are built as the routes are declared, as
they would be without the deferral."""

from __future__ import annotations

from typing import Annotated

from pydantic import BaseModel, ConfigDict, Field

__all__ = ["Number", "build_deferred"]

# A JSON number, finite; strings and booleans are not numbers here.
Number = Annotated[float, Field(strict=True, allow_inf_nan=False)]


class _Request(BaseModel):
    model_config = ConfigDict(extra="forbid", defer_build=True)


class _Response(BaseModel):
    model_config = ConfigDict(defer_build=True)


def build_deferred() -> None:
    """Build the validator of every body defined so far (the subclasses of ``_Request`` and
    ``_Response``) and stop deferring it, so that an adapter made of one later (FastAPI's of a
    route's body and response) is built at once too."""
    pending: list[type[BaseModel]] = [_Request, _Response]
    while pending:
        model = pending.pop()
        pending.extend(model.__subclasses__())
        model.model_config["defer_build"] = False
        model.model_rebuild()
