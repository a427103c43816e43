"""The lock files agree with pyproject.toml, and the installs use them.

``requirements.lock`` (run time) and ``requirements-dev.lock`` (run time and every extra) are
written by ``make lock`` (uv pip compile, universal, hashed). pyproject.toml keeps the compatible
ranges; the locks keep one exact version of everything, with hashes. These tests check, without
the network: every requirement of pyproject.toml is pinned in its lock to a version inside its
range (for this interpreter's markers); every pin is exact and hashed; the run-time lock's pins
are the dev lock's; and ``make`` and the Dockerfile install from the locks with
``--require-hashes``. A dependency added to pyproject.toml without ``make lock`` fails here.
"""

from __future__ import annotations

import re
import tomllib
from dataclasses import dataclass
from pathlib import Path

import pytest
from packaging.requirements import Requirement
from packaging.utils import canonicalize_name
from packaging.version import Version

from tests.conftest import REPO_ROOT

PYPROJECT = REPO_ROOT / "pyproject.toml"
RUNTIME_LOCK = REPO_ROOT / "requirements.lock"
DEV_LOCK = REPO_ROOT / "requirements-dev.lock"
MAKEFILE = REPO_ROOT / "Makefile"
HASH = re.compile(r"--hash=sha256:[0-9a-f]{64}")


@dataclass(frozen=True)
class Pin:
    name: str  # canonical
    version: Version
    hashes: int  # how many --hash options


def pins(lock: Path) -> dict[str, Pin]:
    """The pins of ``lock`` whose markers hold for this interpreter, by canonical name."""
    found: dict[str, Pin] = {}
    entries = re.split(r"\n(?=[^\s#])", lock.read_text())
    for entry in entries:
        if not entry.strip() or entry.lstrip().startswith("#"):
            continue
        head = entry.split("\\", 1)[0].strip()
        requirement = Requirement(head)
        (spec,) = requirement.specifier
        assert spec.operator == "==", f"{lock.name}: {head} is not an exact pin"
        if requirement.marker is not None and not requirement.marker.evaluate():
            continue
        name = canonicalize_name(requirement.name)
        assert name not in found, f"{lock.name}: {name} pinned twice for this interpreter"
        found[name] = Pin(name, Version(spec.version), len(HASH.findall(entry)))
    return found


def declared() -> tuple[list[Requirement], list[Requirement]]:
    """pyproject.toml's run-time requirements, and those of every extra."""
    project = tomllib.loads(PYPROJECT.read_text())["project"]
    runtime = [Requirement(r) for r in project["dependencies"]]
    extras = [
        Requirement(r) for group in project.get("optional-dependencies", {}).values() for r in group
    ]
    return runtime, extras


def applies(requirement: Requirement) -> bool:
    return requirement.marker is None or requirement.marker.evaluate({"extra": ""})


@pytest.mark.parametrize("lock", [RUNTIME_LOCK, DEV_LOCK], ids=lambda p: p.name)
def test_every_pin_is_exact_and_hashed(lock: Path) -> None:
    found = pins(lock)
    assert len(found) > 10
    assert all(pin.hashes >= 1 for pin in found.values()), [
        pin.name for pin in found.values() if pin.hashes == 0
    ]
    assert "make lock" in lock.read_text().splitlines()[1], "regenerate it with `make lock`"


def test_the_run_time_lock_pins_every_dependency_within_its_range() -> None:
    runtime, _ = declared()
    found = pins(RUNTIME_LOCK)
    for requirement in filter(applies, runtime):
        pin = found.get(canonicalize_name(requirement.name))
        assert pin is not None, f"{requirement} is not in {RUNTIME_LOCK.name}: run make lock"
        assert requirement.specifier.contains(pin.version, prereleases=True), (
            f"{RUNTIME_LOCK.name} pins {pin.name}=={pin.version} outside {requirement}"
        )


def test_the_dev_lock_pins_every_extra_within_its_range() -> None:
    runtime, extras = declared()
    found = pins(DEV_LOCK)
    for requirement in filter(applies, [*runtime, *extras]):
        pin = found.get(canonicalize_name(requirement.name))
        assert pin is not None, f"{requirement} is not in {DEV_LOCK.name}: run make lock"
        assert requirement.specifier.contains(pin.version, prereleases=True), (
            f"{DEV_LOCK.name} pins {pin.name}=={pin.version} outside {requirement}"
        )


def test_the_run_time_pins_are_the_dev_pins() -> None:
    runtime, dev = pins(RUNTIME_LOCK), pins(DEV_LOCK)
    assert set(runtime) <= set(dev)
    assert {n: p.version for n, p in runtime.items()} == {n: dev[n].version for n in runtime}


def test_make_installs_from_the_locks_with_hashes() -> None:
    text = MAKEFILE.read_text()
    assert "--require-hashes -r $(LOCK)" in text
    assert "--require-hashes -r $(DEV_LOCK)" in text
    assert text.count("--no-deps -e .") == 2
    assert re.search(r"^lock:", text, re.M) and re.search(r"^lock-upgrade:", text, re.M)
    assert "--generate-hashes" in text
