"""``--url``: a command's request sent to a running service instead of answered in process.

``post`` sends the JSON body to ``URL + path`` with the standard library's ``urllib.request``
(no HTTP client package at run time) and gives back exactly the bytes the service answered;
a problem (any status of 400 and above) is raised as the ``RequestFailed`` the command prints
on stderr, with the exit status a local answer would have: EXIT_SOLVER for a plan the solver
could not make (infeasible, solver-failed, time-limit) and for a service that cannot take it
now (5xx), EXIT_INVALID for every other refusal of the request (4xx). With ``SPM_API_TOKEN``
set, the request carries ``Authorization: Bearer <token>`` (a service with access control).
A service that cannot be reached is a ``click.ClickException`` (exit 1) naming the URL.
"""

from __future__ import annotations

import os
import urllib.error
import urllib.request

import click

from api.cli.request import EXIT_INVALID, EXIT_SOLVER, RequestFailed

__all__ = ["REMOTE_TIMEOUT", "SOLVER_PROBLEMS", "TOKEN_VARIABLE", "exit_code_of", "post"]

REMOTE_TIMEOUT = 600.0  # [s] longest wait for the service's answer (a plan's time_limit and more)
TOKEN_VARIABLE = "SPM_API_TOKEN"  # its value is sent as the bearer token, when set
# The problem types (their last segment) of a plan the solver could not make: EXIT_SOLVER
SOLVER_PROBLEMS = frozenset({"infeasible", "solver-failed", "time-limit"})


def exit_code_of(status: int, body: bytes) -> int:
    """The exit status of a refusal with ``status`` and problem ``body``."""
    import json

    try:
        kind = str(json.loads(body).get("type", "")).rsplit("/", 1)[-1]
    except (ValueError, AttributeError):
        kind = ""
    return EXIT_SOLVER if status >= 500 or kind in SOLVER_PROBLEMS else EXIT_INVALID


def post(url: str, path: str, body: bytes, accept: str | None = None) -> bytes:
    """The body the service at ``url`` answers to ``POST path`` with JSON ``body``;
    RequestFailed with its status, bytes and exit status for a problem."""
    headers = {"Content-Type": "application/json"}
    if accept is not None:
        headers["Accept"] = accept
    token = os.environ.get(TOKEN_VARIABLE)
    if token:
        headers["Authorization"] = f"Bearer {token}"
    target = url.rstrip("/") + path
    request = urllib.request.Request(target, data=body, headers=headers, method="POST")
    try:
        with urllib.request.urlopen(request, timeout=REMOTE_TIMEOUT) as response:
            answer: bytes = response.read()
            return answer
    except urllib.error.HTTPError as error:
        refused = error.read()
        raise RequestFailed(error.code, refused, exit_code_of(error.code, refused)) from None
    except (urllib.error.URLError, OSError) as error:
        reason = getattr(error, "reason", error)
        raise click.ClickException(f"cannot reach the service at {target}: {reason}") from None
