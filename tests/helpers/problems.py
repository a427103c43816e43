"""Assertions on the service's problem responses (RFC 9457) shared by the API tests."""

from __future__ import annotations

from typing import Any

from api.problems import PROBLEM_MEDIA_TYPE, TYPE_PREFIX


def refused(response: Any, field: str, index: int | None) -> dict[str, Any]:
    """The problem body of ``response``, asserted a 422 invalid-input naming field and index."""
    assert response.status_code == 422, response.text
    assert response.headers["content-type"] == PROBLEM_MEDIA_TYPE
    problem: dict[str, Any] = response.json()
    assert problem["type"] == TYPE_PREFIX + "invalid-input", problem
    assert (problem["field"], problem["index"]) == (field, index), problem
    return problem
