"""What several ``spm-planner`` commands share: the options that set a request's mechanism,
working mode and target service (``--mechanism``, ``--working-mode``, ``--url``), and how an
answer or a problem is printed (``emit``, ``fail``)."""

from __future__ import annotations

import sys
from collections.abc import Callable
from pathlib import Path
from typing import Any, TypeVar

import click

from api.cli.request import RequestFailed

__all__ = ["WORKING_MODES", "emit", "fail", "mechanism_option", "url_option", "working_mode_option"]

WORKING_MODES = ("positive", "negative")
F = TypeVar("F", bound=Callable[..., Any])


def mechanism_option(command: F) -> F:
    return click.option(
        "--mechanism",
        help="the request's mechanism: JSON text or a JSON file, e.g. "
        '\'{"alpha1": 35, "alpha2": 40, "beta": 45}\' (angles in angle_unit; mass, radius, '
        "cog_height, gravity SI; the others keep Table 1)",
    )(command)


def working_mode_option(command: F) -> F:
    return click.option(
        "--working-mode",
        type=click.Choice(WORKING_MODES),
        help="the inverse-kinematics branch (default positive)",
    )(command)


def url_option(command: F) -> F:
    return click.option(
        "--url",
        help="send the request to the service at this URL (e.g. http://127.0.0.1:8000) and "
        "print what it answers, instead of answering here",
    )(command)


def fail(failed: RequestFailed) -> None:
    """Print the service's problem on stderr and exit with its status."""
    sys.stderr.buffer.write(failed.body.rstrip(b"\n") + b"\n")
    sys.stderr.flush()
    raise SystemExit(failed.exit_code) from None


def emit(body: bytes, output: Path | None) -> None:
    """``body`` on stdout, or into ``output``."""
    if output is None:
        sys.stdout.buffer.write(body)
        sys.stdout.flush()
    else:
        output.write_bytes(body)
        click.echo(f"wrote {output} ({len(body)} bytes)", err=True)
