"""What the Docker image would do, proven without a Docker engine.

The static tests read the Dockerfile: a pinned slim Python base, a non-root user, the dependencies
from the hashed lock file and the project without dependencies, a HEALTHCHECK on /readyz, an
exec-form CMD running uvicorn. The slow test replays the Dockerfile in a temporary
directory that stands for the image's file system: it copies what the COPY lines copy, creates a
fresh virtual environment in place of the base image's Python, runs the RUN lines (pip install
and rm, and the point functions' compile; ``useradd`` and ``apt-get`` are skipped, the test runs
as the current user with the machine's packages), and starts the server with
the Dockerfile's own CMD, parsed from the file, from its WORKDIR and with its ENV.

Four substitutions, all needed to run on a shared machine: ``--host 0.0.0.0`` becomes
``127.0.0.1`` and ``--port 8000`` a free port (the HEALTHCHECK's URL gets the same port); pip's
``--no-cache-dir`` is dropped so that pip's cache keeps repeated runs fast, and pip compiles no
bytecode (``--no-compile``: Python compiles what the server imports as it imports it; pip's
compile of every installed module took 20 of the install's 43 s, 2026-12-21); and numba's cache
directory (``NUMBA_CACHE_DIR``) lies in the replay's image root, not the machine's. The install
itself is real: every dependency goes into the new environment, none comes from the test's own.
"""

from __future__ import annotations

import json
import os
import re
import shlex
import shutil
import subprocess
import sys
from collections.abc import Iterator
from dataclasses import dataclass
from fnmatch import fnmatch
from pathlib import Path

import httpx
import pytest

from tests.conftest import LOOPBACK, REPO_ROOT, ServerRunner, clean_env, free_port

DOCKERFILE = REPO_ROOT / "Dockerfile"
DOCKERIGNORE = REPO_ROOT / ".dockerignore"
INSTALL_TIMEOUT = 1200.0  # [s] for pip to install the project and its dependencies
PROBE_TIMEOUT = 60.0  # [s] for one run of the HEALTHCHECK command
IMAGE_PORT = "8000"  # the port the Dockerfile's CMD and HEALTHCHECK use
APT_LISTS = "/var/lib/apt/lists/*"  # what the compiler's install removes after it
# ENV paths the replay writes to, placed in its image root (the suite's SPM_NATIVE=0 writes
# nothing to SPM_CACHE_DIR)
IMAGE_PATH_VARIABLES = ("NUMBA_CACHE_DIR",)
# the modules the build runs: the point functions' compile, a solver process's warm-up
BUILD_STEPS = (["planner.planners.collocation"], ["api.plan"])


@dataclass(frozen=True)
class Instruction:
    keyword: str  # upper case, e.g. "RUN"
    args: str  # the rest of the (continued) line


def instructions(text: str) -> list[Instruction]:
    """The Dockerfile's instructions in order, continuation lines joined, comments dropped."""
    result: list[Instruction] = []
    pending = ""
    for raw in text.splitlines():
        line = raw.strip()
        if not pending and (not line or line.startswith("#")):
            continue
        if line.endswith("\\"):
            pending += line[:-1] + " "
            continue
        line = pending + line
        pending = ""
        keyword, _, args = line.partition(" ")
        result.append(Instruction(keyword.upper(), args.strip()))
    assert not pending, "the Dockerfile ends inside a continued line"
    return result


def the(keyword: str, found: list[Instruction]) -> list[Instruction]:
    return [i for i in found if i.keyword == keyword]


def exec_form(args: str) -> list[str]:
    """A JSON-array (exec-form) argument list; fails on the shell form."""
    value = json.loads(args)
    assert isinstance(value, list) and all(isinstance(v, str) for v in value), args
    return value


def healthcheck_command(instruction: Instruction) -> list[str]:
    """The exec-form command of a ``HEALTHCHECK [OPTIONS] CMD [...]``."""
    options, marker, command = instruction.args.partition("CMD ")
    assert marker, f"HEALTHCHECK without CMD: {instruction.args}"
    assert all(o.startswith("--") for o in options.split()), options
    return exec_form(command)


@pytest.fixture(scope="module")
def dockerfile() -> list[Instruction]:
    return instructions(DOCKERFILE.read_text())


def test_base_image_is_a_pinned_slim_python(dockerfile: list[Instruction]) -> None:
    (base,) = the("FROM", dockerfile)
    match = re.fullmatch(r"python:(3)\.(\d+)\.\d+-slim-[a-z]+", base.args)
    assert match, f"FROM {base.args} is not a pinned python:X.Y.Z-slim-<debian> tag"
    assert (int(match[1]), int(match[2])) == sys.version_info[:2], "test Python != image Python"


def test_runs_as_a_non_root_user_it_creates(dockerfile: list[Instruction]) -> None:
    (user,) = the("USER", dockerfile)
    assert user.args not in {"root", "0", "0:0"}
    assert any(
        "useradd" in run.args and run.args.split()[-1] == user.args
        for run in the("RUN", dockerfile)
    )
    keywords = [i.keyword for i in dockerfile]
    assert keywords.index("USER") > max(i for i, k in enumerate(keywords) if k == "RUN")
    assert keywords.index("USER") < keywords.index("CMD")


def test_installs_the_project_without_extras(dockerfile: list[Instruction]) -> None:
    installs = [r.args for r in the("RUN", dockerfile) if "pip install" in r.args]
    assert len(installs) == 1
    words = shlex.split(installs[0])
    assert "--no-cache-dir" in words
    assert not any("[" in w for w in words), "the image must not install an extra (dev)"
    assert not any(w in {"-e", "--editable"} for w in words)


def test_installs_the_hashed_run_time_lock_then_the_project_alone(
    dockerfile: list[Instruction],
) -> None:
    (install,) = [r.args for r in the("RUN", dockerfile) if "pip install" in r.args]
    steps = [shlex.split(part) for part in install.split("&&") if "pip install" in part]
    assert len(steps) == 2
    locked, project = steps
    assert "--require-hashes" in locked
    assert locked[locked.index("-r") + 1] == "/src/requirements.lock"
    assert "--no-deps" in project and project[-1] == "/src"
    copied = [shlex.split(c.args) for c in the("COPY", dockerfile)]
    assert any("requirements.lock" in c[:-1] and c[-1] == "/src/" for c in copied)


def test_compiles_the_point_functions_after_the_install(dockerfile: list[Instruction]) -> None:
    """A compiler installed, the default model's point functions compiled once the project is,
    into a cache the image keeps (planner/planners/collocation/native.py)."""
    env = dict(
        item.partition("=")[::2] for e in the("ENV", dockerfile) for item in shlex.split(e.args)
    )
    assert Path(env["SPM_CACHE_DIR"]).is_absolute()
    runs = [r.args for r in the("RUN", dockerfile)]
    (compiler,) = [i for i, r in enumerate(runs) if "apt-get install" in r]
    assert {"gcc", "libc6-dev"} <= set(shlex.split(runs[compiler].split("&&")[1]))
    (install,) = [i for i, r in enumerate(runs) if "pip install" in r]
    (compile_,) = [i for i, r in enumerate(runs) if "planner.planners.collocation" in r]
    assert compiler < install < compile_


def test_compiles_the_numba_loops_into_a_cache_its_user_owns(
    dockerfile: list[Instruction],
) -> None:
    """The warm-up run at the build (``python -m api.plan``) compiles the numba loops into
    NUMBA_CACHE_DIR, which the service's user then owns: numba reads only a cache it may write."""
    env = dict(
        item.partition("=")[::2] for e in the("ENV", dockerfile) for item in shlex.split(e.args)
    )
    cache = env["NUMBA_CACHE_DIR"]
    assert Path(cache).is_absolute()
    runs = [r.args for r in the("RUN", dockerfile)]
    (install,) = [i for i, r in enumerate(runs) if "pip install" in r]
    (warm,) = [i for i, r in enumerate(runs) if "python -m api.plan" in r]
    (user,) = [i for i, r in enumerate(runs) if r.startswith("useradd")]
    uid = shlex.split(runs[user])[shlex.split(runs[user]).index("--uid") + 1]
    (owned,) = [i for i, r in enumerate(runs) if r.startswith("chown")]
    assert shlex.split(runs[owned]) == ["chown", "-R", uid, cache]
    assert install < warm < owned and user < owned


def test_healthcheck_probes_readyz_with_python(dockerfile: list[Instruction]) -> None:
    (check,) = the("HEALTHCHECK", dockerfile)
    command = healthcheck_command(check)
    assert command[:2] == ["python", "-c"], "slim images have no curl: probe with python"
    assert f"http://127.0.0.1:{IMAGE_PORT}/readyz" in command[2]


def test_cmd_runs_uvicorn_on_all_interfaces(dockerfile: list[Instruction]) -> None:
    (cmd,) = the("CMD", dockerfile)
    command = exec_form(cmd.args)
    assert command[:4] == ["python", "-m", "uvicorn", "api.main:app"]
    assert command[command.index("--host") + 1] == "0.0.0.0"
    assert command[command.index("--port") + 1] == IMAGE_PORT
    assert the("EXPOSE", dockerfile)[0].args == IMAGE_PORT


def test_dockerignore_keeps_local_state_out() -> None:
    patterns = {line.strip() for line in DOCKERIGNORE.read_text().splitlines()}
    assert {".git", ".venv", "**/__pycache__"} <= patterns


def ignored(relative: str, patterns: list[str]) -> bool:
    """Whether a context path is matched by a .dockerignore pattern (``**/x`` at any depth)."""
    for pattern in patterns:
        bare = pattern.removeprefix("**/")
        if fnmatch(relative, pattern) or any(fnmatch(part, bare) for part in Path(relative).parts):
            return True
    return False


class ImageReplay:
    """The Dockerfile's instructions applied to a directory standing for the image's root."""

    def __init__(self, root: Path, venv: Path) -> None:
        self.root = root
        self.venv = venv
        self.env: dict[str, str] = {}
        self.workdir = root
        self.patterns = [
            line.strip()
            for line in DOCKERIGNORE.read_text().splitlines()
            if line.strip() and not line.startswith("#")
        ]

    def path(self, image_path: str) -> Path:
        """Where an absolute path of the image lives here."""
        assert image_path.startswith("/"), f"use absolute paths in the Dockerfile: {image_path}"
        return self.root / image_path.lstrip("/")

    def copy(self, args: str) -> None:
        *sources, dest = shlex.split(args)
        target = self.path(dest)
        for source in sources:
            src = REPO_ROOT / source
            assert src.exists(), f"COPY {source}: not in the repository"
            assert not ignored(source, self.patterns), f"COPY {source}: excluded by .dockerignore"
            into = target / src.name if dest.endswith("/") else target
            if src.is_dir():
                shutil.copytree(
                    src,
                    into,
                    ignore=lambda d, names: [
                        n
                        for n in names
                        if ignored(str((Path(d) / n).relative_to(REPO_ROOT)), self.patterns)
                    ],
                )
            else:
                into.parent.mkdir(parents=True, exist_ok=True)
                shutil.copy2(src, into)

    def run(self, args: str) -> None:
        for part in args.split("&&"):
            words = shlex.split(part)
            if words[:4] == ["python", "-m", "pip", "install"]:
                targets = [w if w.startswith("-") else str(self.path(w)) for w in words[4:]]
                targets = [w for w in targets if w != "--no-cache-dir"]
                install = [str(self.venv / "bin" / "python"), "-m", "pip", "install"]
                subprocess.run(
                    [*install, "--no-compile", *targets],
                    check=True,
                    env={**clean_env(), **self.env},
                    cwd=self.workdir,
                    timeout=INSTALL_TIMEOUT,
                )
            elif words[:3] in (
                ["python", "-m", "planner.planners.collocation"],
                ["python", "-m", "api.plan"],
            ):
                subprocess.run(  # SPM_NATIVE=0 under the suite: nothing compiled
                    [str(self.venv / "bin" / "python"), *words[1:]],
                    check=True,
                    env=self.runtime_env(),
                    cwd=self.workdir,
                    timeout=INSTALL_TIMEOUT,
                )
            elif words[:2] == ["rm", "-rf"] and words[2:] == [APT_LISTS]:
                continue  # the system packages are the test machine's
            elif words[:2] == ["rm", "-rf"]:
                for w in words[2:]:
                    shutil.rmtree(self.path(w))
            elif words[:1] in (["useradd"], ["apt-get"], ["chown"]):
                continue  # the test runs as the current user, with the machine's packages
            else:
                pytest.fail(f"RUN {part.strip()!r}: this test does not know how to replay it")

    def apply(self, instruction: Instruction) -> None:
        if instruction.keyword == "ENV":
            for item in shlex.split(instruction.args):
                name, _, value = item.partition("=")
                self.env[name] = value
        elif instruction.keyword == "COPY":
            self.copy(instruction.args)
        elif instruction.keyword == "RUN":
            self.run(instruction.args)
        elif instruction.keyword == "WORKDIR":
            self.workdir = self.path(instruction.args)
            self.workdir.mkdir(parents=True, exist_ok=True)

    def runtime_env(self) -> dict[str, str]:
        """The image's environment: its ENV (numba's cache directory in the image's root:
        IMAGE_PATH_VARIABLES), and ``python`` resolving to the new venv."""
        env = {k: v for k, v in clean_env().items() if k not in {"PYTHONPATH", "PYTHONHOME"}}
        env.update(self.env)
        for name in IMAGE_PATH_VARIABLES:
            if name in env:
                env[name] = str(self.path(env[name]))
        env["PATH"] = f"{self.venv / 'bin'}{os.pathsep}{env.get('PATH', '')}"
        env["VIRTUAL_ENV"] = str(self.venv)
        return env


def with_port(command: list[str], port: int) -> list[str]:
    """The CMD with ``--host 127.0.0.1`` and ``--port <port>`` (see the module docstring)."""
    command = list(command)
    command[command.index("--host") + 1] = LOOPBACK
    command[command.index("--port") + 1] = str(port)
    return command


def probe(command: list[str], port: int, replay: ImageReplay) -> int:
    """Exit code of the HEALTHCHECK command aimed at ``port``."""
    localized = [c.replace(f"127.0.0.1:{IMAGE_PORT}", f"{LOOPBACK}:{port}") for c in command]
    return subprocess.run(
        localized, env=replay.runtime_env(), cwd=replay.workdir, timeout=PROBE_TIMEOUT
    ).returncode


@pytest.fixture
def replay(tmp_path: Path, dockerfile: list[Instruction]) -> Iterator[ImageReplay]:
    venv = tmp_path / "venv"
    subprocess.run([sys.executable, "-m", "venv", str(venv)], check=True, timeout=300)
    image = ImageReplay(tmp_path / "image", venv)
    for instruction in dockerfile:
        image.apply(instruction)
    yield image


@pytest.mark.slow(seconds=80)
def test_the_image_recipe_serves_healthz(
    replay: ImageReplay, dockerfile: list[Instruction], server_runner: ServerRunner, tmp_path: Path
) -> None:
    env = replay.runtime_env()
    assert not replay.path("/src").exists(), "the sources should not stay in the image"
    where = subprocess.run(
        ["python", "-c", "import api, planner; print(api.__file__); print(planner.__file__)"],
        env=env,
        cwd=replay.workdir,
        capture_output=True,
        text=True,
        check=True,
    ).stdout.split()
    assert all(Path(p).is_relative_to(replay.venv) for p in where), where
    # the build's warm-up compiled every numba loop of the planner into the image's cache
    loops = sum(f.read_text().count("\n@compiled\n") for f in (REPO_ROOT / "planner").rglob("*.py"))
    indexes = {p.name for p in Path(env["NUMBA_CACHE_DIR"]).rglob("*.nbi")}
    assert loops >= 10 and len(indexes) >= loops, (loops, sorted(indexes))
    port = free_port()
    command = with_port(exec_form(the("CMD", dockerfile)[0].args), port)
    check = healthcheck_command(the("HEALTHCHECK", dockerfile)[0])
    log = tmp_path / "image-server.log"
    with server_runner(command, port, replay.workdir, env, log) as base_url:
        assert httpx.get(f"{base_url}/healthz", timeout=10).json() == {"status": "ok"}
        ik = httpx.post(
            f"{base_url}/v1/ik", json={"orientations": [[0, 0]], "angle_unit": "deg"}, timeout=30
        )
        assert ik.status_code == 200
        assert ik.json()["actuators"][0][0] == pytest.approx(56.2219139, rel=1e-7)
        assert probe(check, port, replay) == 0
    assert probe(check, port, replay) != 0, "the HEALTHCHECK must fail once the server is gone"
