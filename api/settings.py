"""Typed settings of the service, read once from environment variables.

===========================  ======================  ==========================================
variable                     default                 meaning
===========================  ======================  ==========================================
``SPM_MAX_BODY_BYTES``       4194304                 [B] largest request body; larger gets 413
``SPM_WORKERS``              2                       [-] solver processes of ``POST /v1/plan``
``SPM_MAX_TIME_LIMIT``       60                      [s] largest ``time_limit`` of a plan, at
                                                     most ``api.limits.MAX_TIME_LIMIT``
``SPM_SOLVE_MARGIN``         10                      [s] a plan may overrun its ``time_limit``
                                                     by this much before its process is stopped
``SPM_QUEUE_TIMEOUT``        30                      [s] longest wait for a free solver process
``SPM_DRAIN_TIMEOUT``        max time_limit + margin [s] after SIGTERM, how long the plans in
                             capped at 25            flight may take to finish (api.drain)
``SPM_CACHE_BYTES``          67108864                [B] recent plan results kept (api.plan.cache);
                                                     0 turns the cache off
``SPM_LOG_FORMAT``           text                    ``json``: one JSON object per log line
``SPM_WARM_UP``              1                       0: start the solver processes on the first
                                                     plan, unwarmed, and be ready at once (tests)
===========================  ======================  ==========================================

The defaults are in ``api.limits``.
"""

from __future__ import annotations

import math
import os
from collections.abc import Callable, Mapping
from dataclasses import dataclass, fields
from typing import Any

from api.limits import (
    DEFAULT_CACHE_BYTES,
    DEFAULT_MAX_BODY_BYTES,
    DEFAULT_MAX_TIME_LIMIT,
    DEFAULT_QUEUE_TIMEOUT,
    DEFAULT_SOLVE_MARGIN,
    DEFAULT_WORKERS,
    MAX_DEFAULT_DRAIN_TIMEOUT,
    MAX_TIME_LIMIT,
)
from api.logs import LOG_FORMATS
from planner.problem import DEFAULT_TIME_LIMIT

__all__ = ["ENV_PREFIX", "Settings"]

ENV_PREFIX = "SPM_"
_BOOLEANS = {"1": True, "true": True, "yes": True, "0": False, "false": False, "no": False}


def _boolean(raw: str) -> bool:
    try:
        return _BOOLEANS[raw.strip().lower()]
    except KeyError:
        raise ValueError(raw) from None


_PARSERS: dict[str, Callable[[str], Any]] = {"int": int, "str": str.strip, "bool": _boolean}


@dataclass(frozen=True)
class Settings:
    """What the service can be configured with; every field has a documented default."""

    max_body_bytes: int = DEFAULT_MAX_BODY_BYTES  # [B] largest accepted request body
    workers: int = DEFAULT_WORKERS  # [-] solver processes
    max_time_limit: float = DEFAULT_MAX_TIME_LIMIT  # [s] largest time_limit of a plan
    solve_margin: float = DEFAULT_SOLVE_MARGIN  # [s] past time_limit before a worker is stopped
    queue_timeout: float = DEFAULT_QUEUE_TIMEOUT  # [s] longest wait for a free worker
    drain_timeout: float | None = None  # [s] grace after SIGTERM; None: see grace_period
    cache_bytes: int = DEFAULT_CACHE_BYTES  # [B] of recent plan results kept; 0: no cache
    log_format: str = "text"  # "text" or "json" (api.logs)
    warm_up: bool = (
        True  # start and warm the solver processes at start-up (api.plan.worker.warm_up)
    )

    def __post_init__(self) -> None:
        if self.max_body_bytes <= 0:
            raise ValueError(f"max_body_bytes must be > 0, got {self.max_body_bytes}")
        if self.workers < 1:
            raise ValueError(f"workers must be >= 1, got {self.workers}")
        if not (0 < self.max_time_limit <= MAX_TIME_LIMIT):
            raise ValueError(
                f"max_time_limit must be in (0, {MAX_TIME_LIMIT:g}] s, got {self.max_time_limit}"
            )
        for name in ("solve_margin", "queue_timeout"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0):
                raise ValueError(f"{name} must be finite and > 0 s, got {value}")
        if self.drain_timeout is not None and not (
            math.isfinite(self.drain_timeout) and self.drain_timeout >= 0
        ):
            raise ValueError(f"drain_timeout must be finite and >= 0 s, got {self.drain_timeout}")
        if self.cache_bytes < 0:
            raise ValueError(f"cache_bytes must be >= 0, got {self.cache_bytes}")
        if self.log_format not in LOG_FORMATS:
            raise ValueError(
                f"log_format must be one of {', '.join(LOG_FORMATS)}, got {self.log_format!r}"
            )

    @property
    def grace_period(self) -> float:
        """[s] after SIGTERM for the plans in flight: ``drain_timeout``, by default the longest
        plan (max_time_limit + solve_margin) capped at MAX_DEFAULT_DRAIN_TIMEOUT."""
        if self.drain_timeout is not None:
            return self.drain_timeout
        return min(self.max_time_limit + self.solve_margin, MAX_DEFAULT_DRAIN_TIMEOUT)

    @property
    def default_time_limit(self) -> float:
        """[s] time_limit of a plan that gives none: the library's default, within the cap."""
        return min(DEFAULT_TIME_LIMIT, self.max_time_limit)

    @classmethod
    def from_env(cls, environ: Mapping[str, str] | None = None) -> Settings:
        """Settings from ``SPM_*`` variables of ``environ`` (default ``os.environ``)."""
        env = os.environ if environ is None else environ
        values: dict[str, Any] = {}
        for f in fields(cls):
            name = f"{ENV_PREFIX}{f.name.upper()}"
            raw = env.get(name)
            if raw is None:
                continue
            parse: Callable[[str], Any] = _PARSERS.get(str(f.type), float)
            try:
                values[f.name] = parse(raw)
            except ValueError:
                kind = {"int": "an integer", "bool": "1 or 0"}.get(str(f.type), "a number")
                raise ValueError(f"{name} must be {kind}, got {raw!r}") from None
        return cls(**values)
