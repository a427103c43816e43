"""The command line, ``spm-planner`` (the console script ``api.cli:main``).

- ``api.cli.commands``: the click commands, plan, batch, ik, fk, workspace, serve, bench (and
  size, replay, mjcf);
- ``api.cli.request``: a body validated, converted and refused exactly as the service does it;
- ``api.cli.options``: the options several commands share (--mechanism, --working-mode,
  --url) and how an answer or a problem is printed;
- ``api.cli.remote``: --url, the request sent to a running service (urllib);
- ``api.cli.workspace``: the workspace command's request, outputs and text summary;
- ``api.cli.sizing``: the size command: its request, its JSON and its text table;
- ``api.cli.replay``: the replay command: a plan replayed in MuJoCo, its summary and table;
- ``api.cli.mjcf``: the mjcf command: the mechanism's MuJoCo model, the route's bytes;
- ``api.cli.batch``: many requests in the service's solver processes or on a Dask cluster
  (``api.cli.runners``), resumable (``api.cli.resume``), and their summary.

Heavy imports (numpy, the planner) happen inside the commands: a solver process of ``batch``
spawned from the console script imports this package before its initializer pins the BLAS
threads (api.plan.pool), so numpy must not come with it.
"""

from api.cli.commands import cli, main
from api.cli.request import (
    EXIT_INTERRUPTED,
    EXIT_INVALID,
    EXIT_OK,
    EXIT_SATURATED,
    EXIT_SOLVER,
    EXIT_SOME_FAILED,
)

__all__ = [
    "EXIT_INTERRUPTED",
    "EXIT_INVALID",
    "EXIT_OK",
    "EXIT_SATURATED",
    "EXIT_SOLVER",
    "EXIT_SOME_FAILED",
    "cli",
    "main",
]
