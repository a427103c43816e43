"""The service against its own OpenAPI schema: schemathesis, its default checks, bounded.

schemathesis drives the ASGI app in-process with its lifespan, so plans run in the app's real
solver processes; the app caps ``time_limit`` at PLAN_TIME_LIMIT (a setting, which the schema
states) so that no plan takes more than a few seconds. Each operation gets at most MAX_EXAMPLES
generated examples (fewer for the renderings and the sizing: EXAMPLES), besides
schemathesis's explicit and coverage cases.

Two default checks are configured, not switched off:

- ``positive_data_acceptance`` takes 422 as an expected answer to a schema-valid request: the
  physics refuses some that JSON Schema cannot (an unreachable pose, a mechanism without a home
  pose, an infeasible plan, lists of unequal lengths). The added check ``refused_by_the_physics``
  makes that precise: such a 422 must be a problem of the library naming its field, never a
  schema violation (``errors``), which would mean that the schema and the validator disagree.
- ``not_a_server_error`` takes 503, the documented answer of a service that cannot take the
  plan now (or, for ``/readyz``, is not ready yet); the added check ``unavailable_as_documented``
  requires a busy, worker-failed, draining or starting problem with ``Retry-After``.
"""

from __future__ import annotations

import re
from typing import Any

import pytest
import schemathesis
from hypothesis import settings
from schemathesis.config import SchemathesisConfig

from api.main import create_app
from api.problems import PROBLEM_MEDIA_TYPE, TYPE_PREFIX
from api.settings import Settings

pytestmark = pytest.mark.slow(seconds=60)

# generated examples per operation: half schemathesis's default 100, for the suite's time budget
# (its coverage phase adds the boundary cases of every field besides)
MAX_EXAMPLES = 50
# The renderings of a plan or a workspace take the body of their JSON operation, whose schema
# the JSON operation's MAX_EXAMPLES already explore; each rendering costs a plan plus a picture
# or a file, so they get fewer (the suite's time budget).
RENDERINGS = ("/v1/plan.csv", "/v1/plan.png", "/v1/plan.mcap", "/v1/workspace.png")
RENDERING_EXAMPLES = 20
# A sizing takes a plan's body too, and costs up to 16 plans: fewer examples still
SIZING = "/v1/sizing"
SIZING_EXAMPLES = 8
EXAMPLES = {**dict.fromkeys(RENDERINGS, RENDERING_EXAMPLES), SIZING: SIZING_EXAMPLES}
PLAN_TIME_LIMIT = 1.0  # [s] largest time_limit of the app under test
PLAN_MARGIN = 2.0  # [s] past which its solver processes are stopped
REQUEST_TIMEOUT = 120.0  # [s] per request
EXPECTED_STATUSES = ["2xx", "3xx", "401", "403", "404", "409", "422", "429", "5xx"]

CONFIG = SchemathesisConfig.from_dict(
    {
        "generation": {"max-examples": MAX_EXAMPLES},
        # The first plans wait for the app's solver processes to start (seconds, more on a
        # busy machine): schemathesis's default 10 s would cut them off.
        "request-timeout": REQUEST_TIMEOUT,
        "checks": {
            "positive_data_acceptance": {"expected-statuses": EXPECTED_STATUSES},
            "not_a_server_error": {"expected-statuses": ["2xx", "3xx", "4xx", "503"]},
        },
    }
)
APP = create_app(
    Settings(
        max_time_limit=PLAN_TIME_LIMIT,
        solve_margin=PLAN_MARGIN,
        queue_timeout=60.0,
        warm_up=False,  # the solver processes start with the first plan, unwarmed
    )
)
schema = schemathesis.openapi.from_asgi("/openapi.json", APP, config=CONFIG)


def _problem(response: Any) -> dict[str, Any]:
    assert response.headers.get("content-type") == [PROBLEM_MEDIA_TYPE], response.headers
    body: dict[str, Any] = response.json()
    return body


def refused_by_the_physics(ctx: Any, response: Any, case: Any) -> bool | None:
    """A 422 to a schema-valid request is the library's, naming its field."""
    if response.status_code != 422 or case.meta is None:
        return None
    if not case.meta.generation.mode.is_positive:
        return None
    problem = _problem(response)
    assert "errors" not in problem, f"a schema-valid request failed validation: {problem}"
    assert problem["field"], f"a 422 that names no field: {problem}"
    return None


def unavailable_as_documented(ctx: Any, response: Any, case: Any) -> bool | None:
    """A 503 is a busy, failed-worker or stopping service, and says when to come back."""
    if response.status_code != 503:
        return None
    problem = _problem(response)
    kinds = {TYPE_PREFIX + kind for kind in ("busy", "worker-failed", "draining", "starting")}
    assert problem["type"] in kinds, problem
    assert int(response.headers["retry-after"][0]) > 0
    return None


def test_the_schema_states_the_time_limit_setting() -> None:
    prop = APP.openapi()["components"]["schemas"]["PlanRequest"]["properties"]["time_limit"]
    assert {"type": "number", "exclusiveMinimum": 0.0, "maximum": PLAN_TIME_LIMIT} in prop["anyOf"]


def _keeps_its_schema(method: str, path: str, name: str) -> Any:
    """The schema test of one operation, as a test function of its own: ``schema.parametrize()``
    gives every operation the same test id, and pytest-xdist (``make test``) runs one test per
    id, so one test for all would test one operation of eleven."""

    @schema.include(method=method.upper(), path=path).parametrize()
    @settings(max_examples=EXAMPLES.get(path, MAX_EXAMPLES))
    def test(case: schemathesis.Case) -> None:
        case.call_and_validate(
            additional_checks=[refused_by_the_physics, unavailable_as_documented]
        )

    test.__name__ = test.__qualname__ = name
    return test


OPERATIONS = [result.ok() for result in schema.get_all_operations()]
for _operation in OPERATIONS:
    _name = "test_keeps_its_schema_" + re.sub(r"\W+", "_", _operation.label.lower()).strip("_")
    globals()[_name] = _keeps_its_schema(_operation.method, _operation.path, _name)


def test_every_operation_has_a_schema_test_of_its_own() -> None:
    paths = APP.openapi()["paths"]
    operations = {f"{method.upper()} {path}" for path, item in paths.items() for method in item}
    names = {name for name in globals() if name.startswith("test_keeps_its_schema_")}
    assert {operation.label for operation in OPERATIONS} == operations
    assert len(names) == len(operations) >= 10
