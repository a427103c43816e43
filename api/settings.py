"""Typed settings of the service, read once from environment variables.

``SPM_MAX_BODY_BYTES``: largest accepted request body [B], default
``api.limits.DEFAULT_MAX_BODY_BYTES``. Requests with a larger body get 413.
"""

from __future__ import annotations

import os
from collections.abc import Mapping
from dataclasses import dataclass

from api.limits import DEFAULT_MAX_BODY_BYTES

__all__ = ["ENV_PREFIX", "Settings"]

ENV_PREFIX = "SPM_"


@dataclass(frozen=True)
class Settings:
    """What the service can be configured with; every field has a documented default."""

    max_body_bytes: int = DEFAULT_MAX_BODY_BYTES  # [B] largest accepted request body

    def __post_init__(self) -> None:
        if self.max_body_bytes <= 0:
            raise ValueError(f"max_body_bytes must be > 0, got {self.max_body_bytes}")

    @classmethod
    def from_env(cls, environ: Mapping[str, str] | None = None) -> Settings:
        """Settings from ``SPM_*`` variables of ``environ`` (default ``os.environ``)."""
        env = os.environ if environ is None else environ
        name = f"{ENV_PREFIX}MAX_BODY_BYTES"
        raw = env.get(name)
        if raw is None:
            return cls()
        try:
            value = int(raw)
        except ValueError:
            raise ValueError(f"{name} must be an integer number of bytes, got {raw!r}") from None
        return cls(max_body_bytes=value)
