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
``SPM_WARM_UP_COLLOCATION``  1                       0: the warm-up builds no collocation NLP;
                                                     each is built at its first plan (tests)
``SPM_CHEAP_WORKERS``        1 (0 with one worker)   [-] solver processes kept for cheap plans
                                                     (api.plan.cost), fewer than SPM_WORKERS
``SPM_WORKER_MAX_RSS_MB``    2048                    [MB] a solver process resident past this
                                                     after a plan is replaced; 0: never
``SPM_API_TOKEN``            (none)                  the bearer token every /v1 route requires
``SPM_API_TOKEN_FILE``       (none)                  a file holding it (a mounted secret)
``SPM_METRICS_PUBLIC``       1                       0: /metrics needs the token too
``SPM_RATE_LIMIT``           0                       [1/s] requests to /v1 per client address
                                                     (a token bucket); 0: no limit
``SPM_RATE_BURST``           2 s of the rate         [-] the bucket's depth (requests at once)
``SPM_TRUSTED_PROXIES``      0                       [-] proxies in front that append the
                                                     client to X-Forwarded-For; 0: ignore it
``SPM_CLIENT_MAX_INFLIGHT``  0                       [-] plans of one client at once; 0: any
``SPM_CORS_ORIGINS``         (none)                  comma-separated origins allowed by CORS
===========================  ======================  ==========================================

Access, rate and browser rules: api.access, api.rate_limit, api.browser (docs/operations.md).

The defaults are in ``api.limits``.
"""

from __future__ import annotations

import math
import os
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field, fields
from pathlib import Path
from typing import Any

from api.limits import (
    DEFAULT_CACHE_BYTES,
    DEFAULT_MAX_BODY_BYTES,
    DEFAULT_MAX_TIME_LIMIT,
    DEFAULT_QUEUE_TIMEOUT,
    DEFAULT_RATE_BURST_FACTOR,
    DEFAULT_SOLVE_MARGIN,
    DEFAULT_WORKER_MAX_RSS_MB,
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


def _text(raw: str) -> str | None:
    """A text setting; empty (or blank) is unset."""
    return raw.strip() or None


_PARSERS: dict[str, Callable[[str], Any]] = {
    "int": int,
    "int | None": int,
    "str": str.strip,
    "str | None": _text,
    "bool": _boolean,
}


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
        True  # start and warm the solver processes at start-up (api.plan.worker.start_process)
    )
    warm_up_collocation: bool = True  # ... the warm-up building the common collocation NLPs
    cheap_workers: int | None = None  # [-] kept for cheap plans; None: see reserved_workers
    worker_max_rss_mb: int = DEFAULT_WORKER_MAX_RSS_MB  # [MB] replace a worker past it; 0: never
    # -- who may ask (api.access, api.rate_limit) and what browsers may do (api.browser)
    api_token: str | None = field(default=None, repr=False)  # the bearer token of /v1
    api_token_file: str | None = None  # a file holding the token, read at start-up
    metrics_public: bool = True  # /metrics without the token
    rate_limit: float = 0.0  # [1/s] requests to /v1 per client address; 0: no limit
    rate_burst: float | None = None  # [-] bucket depth; None: DEFAULT_RATE_BURST_FACTOR s of it
    trusted_proxies: int = 0  # [-] proxies in front appending to X-Forwarded-For; 0: ignore it
    client_max_inflight: int = 0  # [-] plans of one client address at once; 0: no cap
    cors_origins: str = ""  # comma-separated origins CORS allows; empty: none

    def __post_init__(self) -> None:
        self._check_plan_settings()
        self._check_client_settings()

    def _check_plan_settings(self) -> None:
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
        if self.cheap_workers is not None and not (0 <= self.cheap_workers < self.workers):
            raise ValueError(
                f"cheap_workers must be in [0, workers - 1] = [0, {self.workers - 1}] (an "
                f"expensive plan needs a worker of its own), got {self.cheap_workers}"
            )
        if self.worker_max_rss_mb < 0:
            raise ValueError(f"worker_max_rss_mb must be >= 0, got {self.worker_max_rss_mb}")

    def _check_client_settings(self) -> None:
        if self.api_token is not None and self.api_token_file is not None:
            raise ValueError("api_token and api_token_file are both set: set one of them")
        if self.api_token is not None and not self.api_token.strip():
            raise ValueError("api_token must not be empty")
        if not self.metrics_public and self.api_token is None and self.api_token_file is None:
            raise ValueError("metrics_public = false needs api_token or api_token_file")
        for name in ("rate_limit", "rate_burst"):
            value = getattr(self, name)
            if value is not None and not (math.isfinite(value) and value >= 0):
                raise ValueError(f"{name} must be finite and >= 0, got {value}")
        if self.rate_limit > 0 and self.burst < 1:
            raise ValueError(f"rate_burst must be >= 1 request, got {self.burst}")
        for name in ("trusted_proxies", "client_max_inflight"):
            if getattr(self, name) < 0:
                raise ValueError(f"{name} must be >= 0, got {getattr(self, name)}")
        for origin in self.cors_origin_list:
            if origin != "*" and "://" not in origin:
                raise ValueError(f"cors_origins: {origin!r} is not an origin (scheme://host)")

    @property
    def reserved_workers(self) -> int:
        """[-] solver processes kept for cheap plans: ``cheap_workers``, by default 1 when there
        are two or more (api.plan.pool's lanes)."""
        if self.cheap_workers is not None:
            return self.cheap_workers
        return 1 if self.workers >= 2 else 0

    @property
    def worker_max_rss(self) -> int | None:
        """[B] resident memory past which a solver process is replaced after a plan; None:
        never."""
        return self.worker_max_rss_mb * 2**20 if self.worker_max_rss_mb else None

    @property
    def burst(self) -> float:
        """[-] depth of a client's token bucket: ``rate_burst``, by default
        DEFAULT_RATE_BURST_FACTOR seconds of ``rate_limit``."""
        if self.rate_burst is not None:
            return self.rate_burst
        return max(1.0, DEFAULT_RATE_BURST_FACTOR * self.rate_limit)

    @property
    def cors_origin_list(self) -> list[str]:
        """The origins of ``cors_origins``, without blanks."""
        return [o.strip().rstrip("/") for o in self.cors_origins.split(",") if o.strip()]

    def token(self) -> str | None:
        """The bearer token of /v1: ``api_token``, or the contents of ``api_token_file``
        (surrounding whitespace removed); None: no access control. Raises ValueError for a
        file that cannot be read or is empty."""
        if self.api_token_file is None:
            return None if self.api_token is None else self.api_token.strip()
        try:
            token = Path(self.api_token_file).read_text().strip()
        except (OSError, UnicodeDecodeError) as exc:
            raise ValueError(f"SPM_API_TOKEN_FILE {self.api_token_file!r}: {exc}") from None
        if not token:
            raise ValueError(f"SPM_API_TOKEN_FILE {self.api_token_file!r} is empty")
        return token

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
                kind = {"bool": "1 or 0"}.get(str(f.type), "a number")
                kind = "an integer" if str(f.type).startswith("int") else kind
                raise ValueError(f"{name} must be {kind}, got {raw!r}") from None
        return cls(**values)
