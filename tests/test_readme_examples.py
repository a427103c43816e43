"""Every curl example of README.md, sent to a real server and compared with its shown output.

An example is a fenced ``sh`` block holding one ``curl`` command, followed directly by a fenced
``json`` block with the response body. Numbers compare to a relative README_RTOL (the README
rounds them), and to an absolute README_ATOL where the true value is zero up to rounding. A
member shown as ``"..."`` (ELIDED) must be there, with any value: the README leaves out what
changes from run to run (solver wall-clock times) and long solver details; a member
``"...": "..."`` in an object stands for further members the README does not show.
"""

from __future__ import annotations

import json
import math
import re
import shlex
from dataclasses import dataclass
from typing import Any
from urllib.parse import urlsplit, urlunsplit

import httpx
import pytest
from conftest import REPO_ROOT

from api.main import create_app

README = REPO_ROOT / "README.md"
README_RTOL = 1e-6  # outputs are shown to 10 significant digits
README_ATOL = 1e-9  # a shown 0.0 may be 1e-16 on another machine
HTTP_TIMEOUT = 30.0  # [s]
ELIDED = "..."  # a member's value left out of the README
BINARY = {"image/png": b"\x89PNG\r\n\x1a\n"}  # media types shown without output: signature

BLOCK = re.compile(r"```(\w*)\n(.*?)```", re.DOTALL)


@dataclass(frozen=True)
class Example:
    command: str
    method: str
    url: str
    headers: dict[str, str]
    data: str | None
    expected: Any


def parse_curl(command: str) -> tuple[str, str, dict[str, str], str | None]:
    """Method, URL, headers and body of a curl command (the options the README uses)."""
    words = shlex.split(command.replace("\\\n", " "))
    assert words[0] == "curl", command
    method, url, data = None, None, None
    headers: dict[str, str] = {}
    it = iter(words[1:])
    for word in it:
        if word in {"-s", "-S", "-sS", "--silent", "--show-error"}:
            continue
        if word in {"-X", "--request"}:
            method = next(it)
        elif word in {"-H", "--header"}:
            name, _, value = next(it).partition(":")
            headers[name.strip()] = value.strip()
        elif word in {"-d", "--data", "--data-raw", "--data-binary"}:
            data = next(it)
        elif word in {"-o", "--output"}:
            next(it)  # a binary body saved to a file: checked by its signature
        elif word.startswith("http://") and url is None:
            url = word
        else:
            pytest.fail(f"curl option {word!r} is not understood by this test: {command}")
    assert url is not None, command
    return method or ("POST" if data is not None else "GET"), url, headers, data


def examples() -> list[Example]:
    blocks = BLOCK.findall(README.read_text())
    found = []
    for k, (lang, text) in enumerate(blocks):
        if lang != "sh" or not text.lstrip().startswith("curl "):
            continue
        method, url, headers, data = parse_curl(text.strip())
        if headers.get("Accept") in BINARY:
            found.append(Example(text.strip(), method, url, headers, data, None))
            continue
        assert k + 1 < len(blocks) and blocks[k + 1][0] == "json", (
            f"the curl example {text!r} is not followed by a json block"
        )
        found.append(
            Example(text.strip(), method, url, headers, data, json.loads(blocks[k + 1][1]))
        )
    return found


def assert_same(actual: Any, expected: Any, where: str = "") -> None:
    """Equal JSON, numbers within README_RTOL (or README_ATOL near zero); ELIDED matches any
    value of a member."""
    if expected == ELIDED:
        return
    if isinstance(expected, bool) or expected is None or isinstance(expected, str):
        assert actual == expected, f"{where}: {actual!r} != {expected!r}"
    elif isinstance(expected, int | float):
        assert isinstance(actual, int | float) and not isinstance(actual, bool), where
        assert math.isclose(actual, expected, rel_tol=README_RTOL, abs_tol=README_ATOL), (
            f"{where}: {actual!r} != {expected!r}"
        )
    elif isinstance(expected, list):
        assert isinstance(actual, list) and len(actual) == len(expected), f"{where}: {actual!r}"
        for i, (a, e) in enumerate(zip(actual, expected, strict=True)):
            assert_same(a, e, f"{where}/{i}")
    else:
        shown = {key: value for key, value in expected.items() if key != ELIDED}
        open_ended = ELIDED in expected  # "...": "..." stands for further members
        assert isinstance(actual, dict), f"{where}: {actual!r}"
        assert set(shown) <= set(actual) if open_ended else set(actual) == set(shown), (
            f"{where}: members {sorted(actual)} != {sorted(shown)}"
        )
        for key, value in shown.items():
            assert_same(actual[key], value, f"{where}/{key}")


EXAMPLES = examples()


def test_every_route_has_an_example() -> None:
    documented = {(e.method, urlsplit(e.url).path) for e in EXAMPLES}
    paths = create_app().openapi()["paths"]
    routes = {(method.upper(), path) for path, item in paths.items() for method in item}
    assert routes, "no routes found"
    assert routes <= documented, f"README has no curl example for {sorted(routes - documented)}"


def test_comparison_can_fail() -> None:
    with pytest.raises(AssertionError):
        assert_same({"x": [1.0, 2.0]}, {"x": [1.0, 2.001]})
    with pytest.raises(AssertionError):
        assert_same({"x": 1, "y": 2}, {"x": 1})
    with pytest.raises(AssertionError):
        assert_same({"x": 1}, {"x": 1, "y": ELIDED})  # an elided member must be there
    assert_same({"x": 1, "y": [1, {"z": None}]}, {"x": 1, "y": ELIDED})


@pytest.mark.server
@pytest.mark.parametrize("example", EXAMPLES, ids=[f"{e.method} {e.url}" for e in EXAMPLES])
def test_readme_example(live_server: str, example: Example) -> None:
    base = urlsplit(live_server)
    url = urlunsplit(urlsplit(example.url)._replace(scheme=base.scheme, netloc=base.netloc))
    response = httpx.request(
        example.method,
        url,
        headers=example.headers,
        content=example.data.encode() if example.data is not None else None,
        timeout=HTTP_TIMEOUT,
    )
    if example.expected is None:
        assert response.status_code == 200, response.text
        media_type = example.headers["Accept"]
        assert response.headers["content-type"] == media_type
        assert response.content.startswith(BINARY[media_type])
        return
    assert_same(response.json(), example.expected)
