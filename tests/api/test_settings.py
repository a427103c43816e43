"""Settings from the environment."""

from __future__ import annotations

import pytest

from api.limits import (
    DEFAULT_CACHE_BYTES,
    DEFAULT_MAX_BODY_BYTES,
    DEFAULT_MAX_TIME_LIMIT,
    DEFAULT_WORKER_MAX_RSS_MB,
    DEFAULT_WORKERS,
    MAX_DEFAULT_DRAIN_TIMEOUT,
    MAX_TIME_LIMIT,
)
from api.settings import Settings
from planner.problem import DEFAULT_TIME_LIMIT


def test_defaults_without_variables() -> None:
    assert Settings.from_env({}) == Settings(max_body_bytes=DEFAULT_MAX_BODY_BYTES)


def test_max_body_bytes_from_the_environment() -> None:
    assert Settings.from_env({"SPM_MAX_BODY_BYTES": "2048"}).max_body_bytes == 2048


@pytest.mark.parametrize("raw", ["", "1.5", "4MiB", "0", "-1"])
def test_invalid_max_body_bytes(raw: str) -> None:
    with pytest.raises(ValueError, match=r"max_body_bytes|MAX_BODY_BYTES"):
        Settings.from_env({"SPM_MAX_BODY_BYTES": raw})


def test_settings_are_frozen() -> None:
    settings = Settings()
    with pytest.raises(AttributeError):
        settings.max_body_bytes = 1  # type: ignore[misc]


def test_plan_settings_from_the_environment() -> None:
    settings = Settings.from_env(
        {
            "SPM_WORKERS": "4",
            "SPM_MAX_TIME_LIMIT": "5",
            "SPM_SOLVE_MARGIN": "2.5",
            "SPM_QUEUE_TIMEOUT": "7",
        }
    )
    assert (settings.workers, settings.max_time_limit) == (4, 5.0)
    assert (settings.solve_margin, settings.queue_timeout) == (2.5, 7.0)
    assert settings.default_time_limit == 5.0  # the library's 30 s, within the cap
    assert Settings().default_time_limit == DEFAULT_TIME_LIMIT


def test_plan_setting_defaults() -> None:
    settings = Settings()
    assert (settings.workers, settings.max_time_limit) == (DEFAULT_WORKERS, DEFAULT_MAX_TIME_LIMIT)
    assert settings.solve_margin > 0 and settings.queue_timeout > 0


@pytest.mark.parametrize(
    ("name", "raw"),
    [
        ("SPM_WORKERS", "0"),
        ("SPM_WORKERS", "two"),
        ("SPM_WORKERS", "1.5"),
        ("SPM_MAX_TIME_LIMIT", "0"),
        ("SPM_MAX_TIME_LIMIT", str(MAX_TIME_LIMIT + 1)),
        ("SPM_MAX_TIME_LIMIT", "nan"),
        ("SPM_SOLVE_MARGIN", "-1"),
        ("SPM_SOLVE_MARGIN", "inf"),
        ("SPM_QUEUE_TIMEOUT", "0"),
    ],
)
def test_invalid_plan_settings(name: str, raw: str) -> None:
    field = name.removeprefix("SPM_").lower()
    with pytest.raises(ValueError, match=f"{field}|{name}"):
        Settings.from_env({name: raw})


def test_operation_settings_from_the_environment() -> None:
    settings = Settings.from_env(
        {"SPM_DRAIN_TIMEOUT": "12", "SPM_CACHE_BYTES": "0", "SPM_LOG_FORMAT": " json "}
    )
    assert (settings.drain_timeout, settings.grace_period) == (12.0, 12.0)
    assert (settings.cache_bytes, settings.log_format) == (0, "json")
    assert Settings.from_env({"SPM_WARM_UP": "0"}).warm_up is False
    assert Settings.from_env({"SPM_WARM_UP": "yes"}).warm_up is True


def test_operation_setting_defaults() -> None:
    settings = Settings()
    assert settings.cache_bytes == DEFAULT_CACHE_BYTES and settings.log_format == "text"
    assert settings.warm_up is True
    # the longest plan (time_limit + margin) capped: Kubernetes' default 30 s still covers it
    expected = min(DEFAULT_MAX_TIME_LIMIT + settings.solve_margin, MAX_DEFAULT_DRAIN_TIMEOUT)
    assert settings.drain_timeout is None and settings.grace_period == expected


@pytest.mark.parametrize(
    ("name", "raw"),
    [
        ("SPM_DRAIN_TIMEOUT", "-1"),
        ("SPM_DRAIN_TIMEOUT", "inf"),
        ("SPM_CACHE_BYTES", "-5"),
        ("SPM_CACHE_BYTES", "1e6"),
        ("SPM_LOG_FORMAT", "yaml"),
        ("SPM_WARM_UP", "maybe"),
    ],
)
def test_invalid_operation_settings(name: str, raw: str) -> None:
    field = name.removeprefix("SPM_").lower()
    with pytest.raises(ValueError, match=f"{field}|{name}"):
        Settings.from_env({name: raw})


def test_memory_bound_of_the_solver_processes() -> None:
    assert Settings().worker_max_rss == DEFAULT_WORKER_MAX_RSS_MB * 2**20
    assert Settings.from_env({"SPM_WORKER_MAX_RSS_MB": "512"}).worker_max_rss == 512 * 2**20
    assert Settings.from_env({"SPM_WORKER_MAX_RSS_MB": "0"}).worker_max_rss is None  # never
    for raw in ("-1", "1.5", "lots"):
        with pytest.raises(ValueError, match=r"worker_max_rss_mb|SPM_WORKER_MAX_RSS_MB"):
            Settings.from_env({"SPM_WORKER_MAX_RSS_MB": raw})
    with pytest.raises(ValueError, match="SPM_CHEAP_WORKERS must be an integer"):
        Settings.from_env({"SPM_CHEAP_WORKERS": "one"})
