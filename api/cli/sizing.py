"""``spm-planner size``: the body of ``POST /v1/sizing`` answered in process (or by a service,
``--url``), as the route's JSON or as a text table.

``sizing_request`` builds the body from the plan request's file and the candidates' file;
``answer`` gives the route's JSON, computed by the route's own steps (api.plan.sizing) with the
library planning one candidate after the other here (planner.sizing.size), without a pool;
``table`` writes the text from the JSON body alone, so that a service's answer reads the same.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import click

from api.cli.options import emit, fail, url_option
from api.cli.request import RequestFailed, problem, validate

__all__ = ["PATH", "answer", "size", "sizing_request", "table"]

PATH = "/v1/sizing"


def sizing_request(request: Path, candidates: Path) -> bytes:
    """The body of POST /v1/sizing: REQUEST's plan and CANDIDATES' list (a JSON list, or an
    object with a member ``candidates``)."""
    plan = json.loads(request.read_text())
    listed = json.loads(candidates.read_text())
    if isinstance(listed, dict) and "candidates" in listed:
        listed = listed["candidates"]
    if not isinstance(listed, list):
        raise click.BadParameter(
            f"{candidates} is neither a JSON list of candidates nor an object with one",
            param_hint="--candidates",
        )
    return json.dumps({"plan": plan, "candidates": listed}).encode()


def answer(raw: bytes) -> bytes:
    """The JSON body POST /v1/sizing answers ``raw`` with, computed here; RequestFailed with
    the service's problem if it is refused."""
    from api.plan.sizing import sizing_input, sizing_response
    from api.schemas.sizing import SizingRequest
    from api.settings import Settings
    from planner.errors import PlannerError
    from planner.sizing import size

    body: SizingRequest = validate(SizingRequest, raw, PATH)
    try:
        request, candidates = sizing_input(body, Settings.from_env())
        results = size(request, candidates)
    except PlannerError as exc:
        raise problem(exc, raw, PATH) from None
    return sizing_response(request, results, body.plan.angle_unit).model_dump_json().encode()


def _pair(values: list[float] | None) -> str:
    return "-" if values is None else f"{values[0]:.3f} {values[1]:.3f}"


def table(body: dict[str, Any]) -> str:
    """The text table of a ``POST /v1/sizing`` JSON body: one row per candidate."""
    required = body["required_duration"]
    lines = [
        f"method {body['method']}, time-optimal"
        + ("" if required is None else f", required duration {required:g} s"),
        "| candidate | N | duration [s] | torque ratio | speed ratio | RMS ratio | works |",
        "|-----------|---|--------------|--------------|-------------|-----------|-------|",
    ]
    for row in body["candidates"]:
        duration = "-" if row["duration"] is None else f"{row['duration']:.4f}"
        works = "yes" if row["works"] else f"no: {row['reason']['field']}"
        lines.append(
            f"| {row['name']} | {row['gear_ratio']:g} | {duration} | "
            f"{_pair(row['torque_ratio'])} | {_pair(row['speed_ratio'])} | "
            f"{_pair(row['rms_ratio'])} | {works} |"
        )
    fastest = body["fastest"]
    lines.append(
        "no candidate works"
        if fastest is None
        else f"fastest that works: {body['candidates'][fastest]['name']}"
    )
    return "\n".join(lines) + "\n"


@click.command()
@click.argument("request", type=click.Path(exists=True, dir_okay=False, path_type=Path))
@click.option(
    "--candidates",
    "candidates",
    type=click.Path(exists=True, dir_okay=False, path_type=Path),
    required=True,
    help="JSON list of candidate drives (the candidates of POST /v1/sizing)",
)
@click.option("--json", "as_json", is_flag=True, help="the route's JSON instead of the table")
@click.option("-o", "--output", type=click.Path(dir_okay=False, path_type=Path), help="write here")
@url_option
def size(
    request: Path, candidates: Path, as_json: bool, output: Path | None, url: str | None
) -> None:
    """Size the drives: plan REQUEST.json (the body of POST /v1/plan) time-optimally with each
    of the candidate drives of CANDIDATES.json, and print which work (POST /v1/sizing).

    \b
    Example:
      spm-planner size request.json --candidates motors.json
      spm-planner size request.json --candidates motors.json --json --url http://127.0.0.1:8000
    """
    raw = sizing_request(request, candidates)
    try:
        if url is None:
            body = answer(raw)
        else:
            from api.cli.remote import post

            body = post(url, PATH, raw)
    except RequestFailed as failed:
        fail(failed)
    emit(body if as_json else table(json.loads(body)).encode(), output)
