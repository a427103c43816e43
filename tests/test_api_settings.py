"""Settings from the environment."""

from __future__ import annotations

import pytest

from api.limits import DEFAULT_MAX_BODY_BYTES
from api.settings import Settings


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
