"""The tools around a plan on the command line: ``spm-planner workspace``, ``--mechanism`` and
``--working-mode``, ``--url`` (a running service, its bytes and problems), ``--end-on-grid``, a
plan that imports only what it uses, and the newcomer's path of docs/cli.md run as written."""

from __future__ import annotations

import json
import os
import re
import subprocess
import sys
import urllib.request
import warnings
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest
from click.testing import CliRunner, Result

from api.cli import EXIT_INVALID, EXIT_SOLVER, cli
from api.main import create_app
from api.settings import Settings

with warnings.catch_warnings():
    warnings.filterwarnings("ignore", message="Using `httpx` with `starlette.testclient`")
    from fastapi.testclient import TestClient

REPO_ROOT = Path(__file__).resolve().parents[2]
CLI_DOC = REPO_ROOT / "docs" / "cli.md"
NEWCOMER = {"alpha1": 35, "alpha2": 40, "beta": 45}  # [deg] a mechanism other than Table 1
EQ29 = {
    "waypoints": [[10, -10], [-10, 10]],
    "angle_unit": "deg",
    "limits": {"torque": [2.5, 2.5], "velocity": [114.59, 114.59]},
    "sample_period": 0.05,
}
UNREACHABLE = {**EQ29, "waypoints": [[10, -10], [-25, 10]]}
INFEASIBLE = {**EQ29, "limits": {"torque": [0.001, 0.001], "velocity": [114.59, 114.59]}}
GRID = ["--deg", "--phi-y", "-20,20", "--phi-x", "-20,20", "--step", "1"]
WORKSPACE = {"angle_unit": "deg", "phi_y": [-20, 20], "phi_x": [-20, 20], "step": 1}
PNG = b"\x89PNG\r\n\x1a\n"


@pytest.fixture(scope="module")
def service() -> Iterator[TestClient]:
    with TestClient(create_app(Settings(workers=1, warm_up=False))) as client:
        yield client


def run(*args: str) -> Result:
    return CliRunner().invoke(cli, list(args), catch_exceptions=False)


def without_timing(body: dict[str, Any]) -> dict[str, Any]:
    return {**body, "stats": {k: v for k, v in body["stats"].items() if k != "solve_time"}}


def test_workspace_json_is_the_routes_and_text_summarises_it(service: TestClient) -> None:
    request = {**WORKSPACE, "mechanism": NEWCOMER, "max_condition": 10}
    result = run(
        "workspace",
        *GRID,
        "--mechanism",
        json.dumps(NEWCOMER),
        "--max-condition",
        "10",
        "-f",
        "json",
    )
    assert result.exit_code == 0, result.stderr
    assert json.loads(result.stdout) == service.post("/v1/workspace", json=request).json()
    text = run("workspace", *GRID, "--mechanism", json.dumps(NEWCOMER), "--max-condition", "10")
    lines = text.stdout.splitlines()
    assert lines[0].startswith(
        "grid: phi_y -20 .. 20 deg, phi_x -20 .. 20 deg, step 1 deg: 41 x 41"
    )
    assert lines[1].startswith("reachable: ") and "unreachable: closure1" in lines[2]
    assert lines[4].startswith("usable (cond(J) <= 10): ") and "|phi_y|, |phi_x| <" in lines[4]


def test_workspace_picture_and_request_file(tmp_path: Path) -> None:
    request = tmp_path / "grid.json"
    request.write_text(json.dumps({**WORKSPACE, "step": 2}))
    out = tmp_path / "map.png"
    result = run("workspace", str(request), "--working-mode", "negative", "-o", str(out))
    assert result.exit_code == 0, result.stderr
    assert out.read_bytes().startswith(PNG)
    as_json = run(
        "workspace", str(request), "--working-mode", "negative", "-o", str(tmp_path / "m.json")
    )
    assert as_json.exit_code == 0
    body = json.loads((tmp_path / "m.json").read_text())
    assert body["working_mode"] == "negative" and body["phi_y"][:2] == [-20.0, -18.0]


def test_workspace_refusals_are_the_routes_problems() -> None:
    result = run("workspace", "--deg", "--phi-y", "20,-20", "--phi-x", "-20,20", "--step", "1")
    assert result.exit_code == EXIT_INVALID
    assert json.loads(result.stderr)["field"] == "phi_y"
    missing = run("workspace", "--deg")
    assert missing.exit_code == EXIT_INVALID and "phi_y" in missing.stderr


def test_mechanism_as_json_text_or_file_on_ik_and_fk(service: TestClient, tmp_path: Path) -> None:
    file = tmp_path / "mechanism.json"
    file.write_text(json.dumps(NEWCOMER))
    for given in (json.dumps(NEWCOMER), str(file)):
        ik = run("ik", "--deg", "0,0", "10,-5", "--mechanism", given, "--working-mode", "negative")
        assert ik.exit_code == 0, ik.stderr
        body = {"orientations": [[0, 0], [10, -5]], "angle_unit": "deg", "mechanism": NEWCOMER,
                "working_mode": "negative"}  # fmt: skip
        assert json.loads(ik.stdout) == service.post("/v1/ik", json=body).json()
        fk = run("fk", "--deg", "60,60", "--mechanism", given)
        expected = {"actuators": [[60, 60]], "angle_unit": "deg", "mechanism": NEWCOMER}
        assert json.loads(fk.stdout) == service.post("/v1/fk", json=expected).json()
    bad = run("ik", "0,0", "--mechanism", "[35, 40]")
    assert bad.exit_code == 2 and "JSON object" in bad.stderr
    refused = run("ik", "0,0", "--deg", "--mechanism", '{"alpha1": 95}')
    assert refused.exit_code == EXIT_INVALID and "mechanism" in json.loads(refused.stderr)["field"]


def test_plan_with_a_mechanism_and_end_on_grid(service: TestClient, tmp_path: Path) -> None:
    request = tmp_path / "eq29.json"
    request.write_text(json.dumps({**EQ29, "sample_period": 0.002}))
    args = ["plan", str(request), "--mechanism", json.dumps(NEWCOMER), "--torque", "5,5"]
    result = run(*args, "--end-on-grid", "--working-mode", "positive")
    assert result.exit_code == 0, result.stderr
    body = {**EQ29, "sample_period": 0.002, "mechanism": NEWCOMER, "end_on_grid": True,
            "working_mode": "positive", "limits": {**EQ29["limits"], "torque": [5, 5]}}  # fmt: skip
    ours, theirs = json.loads(result.stdout), service.post("/v1/plan", json=body).json()
    assert without_timing(ours) == without_timing(theirs)
    assert ours["stats"]["end_on_grid"] >= 1.0 and round(ours["duration"] / 0.002, 9) % 1 == 0
    ros = run(*args, "--end-on-grid", "-f", "joint_trajectory")
    last = json.loads(ros.stdout)["points"][-1]["time_from_start"]
    assert last["nanosec"] % 2_000_000 == 0


def test_end_on_grid_over_http(service: TestClient) -> None:
    body = {**EQ29, "sample_period": 0.002, "end_on_grid": True, "format": "joint_trajectory"}
    points = service.post("/v1/plan", json=body).json()["points"]
    stamps = [p["time_from_start"]["nanosec"] for p in points]
    assert stamps == [2_000_000 * k for k in range(len(stamps))]
    plain = service.post("/v1/plan", json={**body, "end_on_grid": False}).json()["points"]
    assert plain[-1]["time_from_start"]["nanosec"] % 2_000_000 != 0  # what it is for
    for member in ({"start_speed": 0.5}, {"end_speed": 0.5}, {"sample_period": 0.002,
                   "start": {"position": [72.46, 75.93], "velocity": [10, 0]}}):  # fmt: skip
        refused = service.post("/v1/plan", json={**body, **member})
        assert refused.status_code == 422 and refused.json()["field"] == "end_on_grid", member
    schema = service.get("/openapi.json").json()["components"]["schemas"]["PlanRequest"]
    assert schema["properties"]["end_on_grid"]["default"] is False


def test_batch_takes_a_mechanism(tmp_path: Path) -> None:
    requests = tmp_path / "requests"
    requests.mkdir()
    (requests / "a.json").write_text(
        json.dumps({**EQ29, "limits": {**EQ29["limits"], "torque": [5, 5]}})
    )
    out = tmp_path / "plans"
    result = run(
        "batch",
        str(requests),
        "-o",
        str(out),
        "--workers",
        "1",
        "--mechanism",
        json.dumps(NEWCOMER),
    )
    assert result.exit_code == 0, result.stderr
    table1 = run("plan", str(requests / "a.json"))
    own = json.loads((out / "a.json").read_text())
    assert own["duration"] != pytest.approx(json.loads(table1.stdout)["duration"], rel=1e-3)


# numba: the toppra method's scans run as Python in a one-shot plan; scipy: the paths' and the
# ruckig reference's splines are planner.spline's (socp's program needs scipy.sparse alone);
# asyncio and starlette's requests: no event loop, no route; the response bodies' models: the
# body is rendered without them; importlib.metadata: pydantic's plugin loader is not run
# (api.cli.one_shot)
HEAVY = ("fastapi", "matplotlib", "toppra", "rosbags", "rich", "numba", "asyncio")
HEAVY += ("starlette.requests", "casadi", "scipy.interpolate", "scipy.optimize", "scipy.linalg")
HEAVY += ("scipy.special", "numpy.ma", "api.schemas.responses", "importlib.metadata")


RUCKIG_LIMITS = {"acceleration": [3000, 3000], "jerk": [1e5, 1e5]}  # [deg/s^2], [deg/s^3]


@pytest.mark.parametrize(
    ("method", "limits", "also_unused"),
    [("toppra", {}, ("scipy", "clarabel", "ruckig")), ("ruckig", RUCKIG_LIMITS, ("scipy",))],
)
def test_a_plan_imports_only_what_it_uses(
    tmp_path: Path, method: str, limits: dict[str, Any], also_unused: tuple[str, ...]
) -> None:
    request = tmp_path / "request.json"
    body = {**EQ29, "method": method, "limits": {**EQ29["limits"], **limits}}
    request.write_text(json.dumps(body))
    heavy = HEAVY + also_unused
    out = tmp_path / "plan.json"
    script = (
        "import sys\n"
        "from api.cli import cli\n"
        f"cli.main(['plan', {str(request)!r}, '-o', {str(out)!r}], standalone_mode=False)\n"
        f"print([m for m in {heavy!r} if m in sys.modules])\n"
    )
    done = subprocess.run(
        [sys.executable, "-c", script], capture_output=True, text=True, cwd=REPO_ROOT, check=True
    )
    assert done.stdout.strip().splitlines()[-1] == "[]", done.stdout
    assert json.loads(out.read_text())["method"] == method


@pytest.mark.parametrize(("disabled", "loaded"), [(None, False), ("__all__", False), ("x", True)])
def test_a_plan_runs_pydantics_plugin_loader_only_when_plugins_are_named(
    tmp_path: Path, disabled: str | None, loaded: bool
) -> None:
    """A one-shot plan looks for no pydantic plugin (its loader scans every installed
    distribution), unless PYDANTIC_DISABLE_PLUGINS names some to leave out: then pydantic's own
    loader runs; afterwards the stand-in is gone from sys.modules either way."""
    request = tmp_path / "request.json"
    request.write_text(json.dumps(EQ29))
    script = (
        "import sys\n"
        "from api.cli import cli\n"
        f"cli.main(['plan', {str(request)!r}, '-o', {str(tmp_path / 'p.json')!r}],"
        " standalone_mode=False)\n"
        "loader = sys.modules.get('pydantic.plugin._loader')\n"
        "print('importlib.metadata' in sys.modules, loader is None)\n"
    )
    env = {k: v for k, v in os.environ.items() if k != "PYDANTIC_DISABLE_PLUGINS"}
    if disabled is not None:
        env["PYDANTIC_DISABLE_PLUGINS"] = disabled
    done = subprocess.run(
        [sys.executable, "-c", script], capture_output=True, text=True, cwd=REPO_ROOT, env=env
    )
    assert done.returncode == 0, done.stderr
    # pydantic's own loader in sys.modules when it ran; none at all (not the stand-in) otherwise
    assert done.stdout.split()[-2:] == [str(loaded), str(not loaded)]


def test_the_console_script_pins_blas_and_ends_with_its_whole_output(tmp_path: Path) -> None:
    """``spm-planner plan`` (``api.cli.main``) imports numpy with one BLAS thread unless the
    environment says otherwise, and ends at once after its output (``os._exit``): the output
    whole, on a pipe and in a file, and the exit status 0."""
    request = tmp_path / "request.json"
    request.write_text(json.dumps(EQ29))
    script = (
        "import os, sys\n"
        "def seen(event, args):\n"
        "    if event == 'import' and args[0] == 'numpy':\n"
        "        print(os.environ.get('OPENBLAS_NUM_THREADS'), os.environ.get('OMP_NUM_THREADS'),"
        " file=sys.stderr, flush=True)\n"
        "sys.addaudithook(seen)\n"
        "from api.cli import main\n"
        "sys.argv[0] = 'spm-planner'\n"
        "main()\n"
    )
    env = {k: v for k, v in os.environ.items() if not k.endswith("_NUM_THREADS")}
    command = [sys.executable, "-c", script, "plan", str(request)]
    piped = subprocess.run(command, capture_output=True, cwd=REPO_ROOT, env=env)
    assert piped.returncode == 0, piped.stderr
    assert piped.stderr.decode().split() == ["1", "1"]
    body = json.loads(piped.stdout)
    assert body["method"] == "toppra" and len(body["time"]) == len(body["actuators"]["torque"]) > 10
    out = tmp_path / "plan.csv"
    chosen = {**env, "OPENBLAS_NUM_THREADS": "2"}
    written = subprocess.run(
        [*command, "-o", str(out)], capture_output=True, cwd=REPO_ROOT, env=chosen
    )
    assert written.returncode == 0, written.stderr
    assert written.stderr.decode().split()[:2] == ["2", "1"]
    assert f"wrote {out} ({out.stat().st_size} bytes)" in written.stderr.decode()
    rows = out.read_text().splitlines()
    assert len(rows) == len(body["time"]) + 1 and rows[-1].count(",") == rows[0].count(",")


def test_the_response_models_are_api_schemas_own_when_named() -> None:
    """api.schemas names every response body of api.schemas.responses (imported when one is
    first asked for), the same classes, and nothing else."""
    import api.schemas
    from api.schemas import responses

    defined = {
        name
        for name, value in vars(responses).items()
        if isinstance(value, type) and value.__module__ == responses.__name__
    }
    assert api.schemas._RESPONSES == defined == set(responses.__all__)
    for name in responses.__all__:
        assert getattr(api.schemas, name) is getattr(responses, name), name
    with pytest.raises(AttributeError, match="no attribute 'PlanReply'"):
        api.schemas.PlanReply  # noqa: B018


# -- --url: a running service ---------------------------------------------------------------


def post(url: str, path: str, body: dict[str, Any]) -> bytes:
    request = urllib.request.Request(
        url + path, data=json.dumps(body).encode(), headers={"Content-Type": "application/json"}
    )
    with urllib.request.urlopen(request, timeout=120) as response:
        answer: bytes = response.read()
        return answer


@pytest.mark.server
def test_url_prints_what_the_service_answers(live_server: str, tmp_path: Path) -> None:
    request = tmp_path / "eq29.json"
    request.write_text(json.dumps(EQ29))
    theirs = json.loads(post(live_server, "/v1/plan", EQ29))
    result = run("plan", str(request), "--url", live_server)
    assert result.exit_code == 0, result.stderr
    assert without_timing(json.loads(result.stdout)) == without_timing(theirs)
    out = tmp_path / "plan.csv"
    assert run("plan", str(request), "--url", live_server, "-o", str(out)).exit_code == 0
    assert out.read_bytes() == post(live_server, "/v1/plan.csv", EQ29)
    ik = run("ik", "--deg", "0,0", "--mechanism", json.dumps(NEWCOMER), "--url", live_server)
    assert ik.stdout == run("ik", "--deg", "0,0", "--mechanism", json.dumps(NEWCOMER)).stdout
    grid = run("workspace", *GRID, "--url", live_server)
    assert grid.exit_code == 0 and grid.stdout == run("workspace", *GRID).stdout
    picture = run("workspace", *GRID, "--url", live_server, "-f", "png")
    assert picture.stdout_bytes.startswith(PNG)


@pytest.mark.server
def test_url_problems_exit_as_local_ones(live_server: str, tmp_path: Path) -> None:
    for body, code, kind in ((UNREACHABLE, EXIT_INVALID, "unreachable"),
                             (INFEASIBLE, EXIT_SOLVER, "infeasible")):  # fmt: skip
        request = tmp_path / f"{kind}.json"
        request.write_text(json.dumps(body))
        remote, local = run("plan", str(request), "--url", live_server), run("plan", str(request))
        assert remote.exit_code == local.exit_code == code
        assert json.loads(remote.stderr)["type"].endswith(kind)
        assert json.loads(remote.stderr) == json.loads(local.stderr)
    nobody = run("plan", str(request), "--url", "http://127.0.0.1:9")
    assert nobody.exit_code == 1 and "cannot reach the service" in nobody.stderr


# -- the newcomer's path of docs/cli.md ----------------------------------------------------


def newcomer_blocks() -> tuple[str, str]:
    """The sh block of docs/cli.md's newcomer section, and the text block it prints."""
    section = CLI_DOC.read_text().split("## A mechanism of your own", 1)[1].split("\n## ", 1)[0]
    blocks = re.findall(r"```(\w+)\n(.*?)```", section, flags=re.S)
    (commands,) = [text for lang, text in blocks if lang == "sh"]
    (printed,) = [text for lang, text in blocks if lang == "text"]
    return commands, printed


def test_the_newcomers_path_of_cli_md_runs_as_written(tmp_path: Path) -> None:
    commands, printed = newcomer_blocks()
    env = {**os.environ, "PATH": f"{Path(sys.executable).parent}{os.pathsep}{os.environ['PATH']}"}
    done = subprocess.run(
        ["bash", "-e", "-c", commands], cwd=tmp_path, env=env, capture_output=True, text=True
    )
    assert done.returncode == 0, done.stderr
    assert done.stdout == printed  # the summary the page shows is the one printed
    assert (tmp_path / "workspace.png").read_bytes().startswith(PNG)
    trajectory = json.loads((tmp_path / "trajectory.json").read_text())
    points = trajectory["points"]
    stamps = [p["time_from_start"]["sec"] * 10**9 + p["time_from_start"]["nanosec"] for p in points]
    assert all(t % 2_000_000 == 0 for t in stamps)  # every point on the 500 Hz grid, the last too
    assert stamps == [2_000_000 * k for k in range(len(stamps))]
    assert stamps[-1] == 970_000_000 and trajectory["joint_names"] == ["actuator1", "actuator2"]
