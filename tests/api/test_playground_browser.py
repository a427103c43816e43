"""The playground in a real browser: headless Chromium (Debian's ``chromium`` and
``chromium-driver``) driven by Selenium against the session's live server.

It plans both paper examples on load, adds, drags and removes waypoints with the mouse and
plans them, shows a 422 next to the field it names, and loads nothing from another host. In the
live mode it runs the scripted drag of ``/?live=demo`` over ``/v1/stream`` (re-plans counted
against the service's metrics, the mechanism's drawing and the plots' time cursor moving) and
drags the target by mouse, checking that each re-plan starts from the shown motion's state.
Skipped, with the reason, where no browser is installed (``.ci/run`` installs one). Set
``SPM_PLAYGROUND_SCREENSHOT=docs/playground.png`` to write the documentation's screenshot.
"""

from __future__ import annotations

import bisect
import hashlib
import json
import os
import re
import shutil
import tempfile
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import httpx
import pytest

from api.schemas import PlanRequest
from tests.conftest import REPO_ROOT, clean_env, free_port, server_process, uvicorn_command

CHROMIUM = Path("/usr/bin/chromium")
CHROMEDRIVER = Path("/usr/bin/chromedriver")
CHROMIUM_FLAGS = (
    "--headless",
    "--no-sandbox",
    "--disable-gpu",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--no-first-run",
    "--window-size=1500,1000",
)
PLAN_TIMEOUT = 30.0  # [s] for a page to reach data-state planned or error
SCREENSHOT_VARIABLE = "SPM_PLAYGROUND_SCREENSHOT"
MAP_SIZE = 440  # [px] of the workspace map (api/static/index.html)
LIVE_TIMEOUT = 30.0  # [s] for the scripted drag of /?live=demo to end
DEMO_MOVES = 8  # the scripted drag's moves (DEMO in api/static/live.js)
FRAME_PERIOD = 0.1  # [s] between two looks at the drawing and the cursor while streaming
REPLAY_LOOKS = 15  # looks at a replayed plan (longer than its rest between two replays)
START_TOL = 1e-9  # [deg, deg/s] a re-plan's start against the shown motion's state at its time
REPRODUCED_TOL = 1e-6  # [deg, deg/s] a plan's first sample against its start
MIN_INKED_PIXELS = 2000  # [-] of the mechanism's canvas (320 x 300) a drawing colours at least
SCREENSHOT_SIZE = (1500, 1250)  # [px] window of the documentation's screenshot
TOKEN = "a token/with+characters=base64 changes"  # of a service with SPM_API_TOKEN

webdriver = pytest.importorskip("selenium.webdriver", reason="selenium is not installed")
if not (CHROMIUM.exists() and CHROMEDRIVER.exists()):
    pytest.skip(
        f"no browser: {CHROMIUM} and {CHROMEDRIVER} are needed (Debian: apt-get install "
        "chromium chromium-driver; .ci/run does it)",
        allow_module_level=True,
    )

from selenium.webdriver.chrome.service import Service  # noqa: E402
from selenium.webdriver.common.action_chains import ActionChains  # noqa: E402
from selenium.webdriver.common.by import By  # noqa: E402
from selenium.webdriver.remote.webdriver import WebDriver  # noqa: E402
from selenium.webdriver.support.ui import WebDriverWait  # noqa: E402

pytestmark = [pytest.mark.server, pytest.mark.slow(seconds=35)]


@pytest.fixture(scope="module")
def browser() -> Iterator[WebDriver]:
    profile = tempfile.mkdtemp(prefix="spm-chromium-")
    options = webdriver.ChromeOptions()
    options.binary_location = str(CHROMIUM)
    for flag in (*CHROMIUM_FLAGS, f"--user-data-dir={profile}"):
        options.add_argument(flag)
    driver = webdriver.Chrome(options=options, service=Service(str(CHROMEDRIVER)))
    try:
        yield driver
    finally:
        driver.quit()
        shutil.rmtree(profile, ignore_errors=True)


def state(browser: WebDriver) -> str:
    return str(browser.find_element(By.TAG_NAME, "body").get_attribute("data-state"))


def wait_for(browser: WebDriver, *states: str) -> str:
    WebDriverWait(browser, PLAN_TIMEOUT).until(lambda b: state(b) in states)
    return state(browser)


def open_page(browser: WebDriver, url: str, *states: str) -> str:
    browser.get(url)
    return wait_for(browser, *states)


def js(browser: WebDriver, script: str) -> Any:
    return browser.execute_script(script)


def polyline_points(browser: WebDriver, selector: str) -> list[int]:
    elements = browser.find_elements(By.CSS_SELECTOR, selector)
    return [len((e.get_attribute("points") or "").split()) for e in elements]


@pytest.mark.parametrize("example", ["eq29", "eq30"])
def test_paper_examples_plan_on_load(browser: WebDriver, live_server: str, example: str) -> None:
    assert open_page(browser, f"{live_server}/?example={example}", "planned", "error") == "planned"
    request = httpx.get(f"{live_server}/playground/examples/{example}").json()
    expected = httpx.post(f"{live_server}/v1/plan", json=request, timeout=60).json()
    shown = browser.find_element(By.ID, "summary-duration").text
    assert shown == f"{expected['duration']:.4f} s"
    samples = len(expected["time"])
    assert samples > 40
    # the three plots: two actuators each, every sample; the path over the map
    for plot in ("position", "velocity", "torque"):
        assert polyline_points(browser, f"#plot-{plot} polyline.series") == [samples, samples]
    assert polyline_points(browser, "#map-path") == [samples]
    # the limits as dashed lines, the binding one highlighted and named
    assert len(browser.find_elements(By.CSS_SELECTOR, "#plot-torque line.limit")) == 4
    binding = browser.find_elements(By.CSS_SELECTOR, ".plot line.limit.binding")
    assert len(binding) == 2  # +limit and -limit of the binding actuator
    ratios = {
        (quantity, i): r
        for quantity in ("torque", "velocity")
        for i, r in enumerate(expected["verification"][f"max_{quantity}_ratio"])
    }
    (quantity, actuator), ratio = max(ratios.items(), key=lambda item: item[1])
    assert browser.find_element(By.ID, "summary-binding").text == (
        f"{quantity}, actuator {actuator + 1} ({ratio:.4f})"
    )
    # the map: the reachable region shaded, its boundary drawn
    assert js(browser, "return window.spmPlayground.state.map.phi_y.length") == 101
    assert (browser.find_element(By.ID, "map-boundary").get_attribute("d") or "").startswith("M")
    rows = browser.find_elements(By.CSS_SELECTOR, "#waypoints tbody tr")
    assert len(rows) == len(request["waypoints"])
    # the downloads: the plan as CSV and as a JointTrajectory, the request as JSON
    if example == "eq29":
        csv = blob_text(browser, "downloadBlob('csv')")
        service_csv = httpx.post(
            f"{live_server}/v1/plan", json=request, headers={"Accept": "text/csv"}, timeout=60
        )
        assert csv == service_csv.text
        joint = json.loads(blob_text(browser, "downloadBlob('jt')"))
        assert joint["joint_names"] == ["actuator1", "actuator2"]
        assert len(joint["points"]) == samples
        sent = PlanRequest.model_validate_json(blob_text(browser, "requestBlob()"))
        assert sent == PlanRequest.model_validate(request)
    target = os.environ.get(SCREENSHOT_VARIABLE)
    if example == "eq30" and target:
        size = browser.get_window_size()
        browser.set_window_size(*SCREENSHOT_SIZE)
        time.sleep(0.5)  # the mechanism a moment into its replay
        browser.save_screenshot(target)
        browser.set_window_size(size["width"], size["height"])


def blob_text(browser: WebDriver, call: str) -> str:
    """The text of the Blob that ``window.spmPlayground.<call>`` gives (or resolves to)."""
    script = (
        "const done = arguments[arguments.length - 1];"
        f"Promise.resolve(window.spmPlayground.{call}).then(b => b.text()).then(done);"
    )
    return str(browser.execute_async_script(script))


def map_scale(browser: WebDriver) -> float:
    """[px/deg] of the map (the same along both axes)."""
    extent = js(
        browser,
        "const m = window.spmPlayground.state.map; const s = m.phi_y[1] - m.phi_y[0];"
        "return [m.phi_y[0] - s / 2, m.phi_y[m.phi_y.length - 1] + s / 2];",
    )
    return float(MAP_SIZE / (extent[1] - extent[0]))


def click_map(browser: WebDriver, pose: tuple[float, float]) -> None:
    """Click the map at ``pose`` (phi_y, phi_x) [deg] of its default ±25 deg extent."""
    scale = map_scale(browser)
    svg = browser.find_element(By.ID, "map-svg")
    offset = (round(pose[0] * scale), round(-pose[1] * scale))  # from the map's centre
    ActionChains(browser).move_to_element_with_offset(svg, *offset).click().perform()


def schema_choices(schema: dict[str, Any], member: str) -> list[str]:
    """The enum of a member of a JSON schema, inline or in the component it refers to."""
    prop = schema["properties"][member]
    if "$ref" in prop:
        prop = schema["$defs"][prop["$ref"].rsplit("/", 1)[1]]
    return list(prop["enum"])


def waypoints(browser: WebDriver) -> list[list[float]]:
    return list(js(browser, "return window.spmPlayground.state.waypoints"))


def test_waypoints_by_mouse_then_plan(browser: WebDriver, live_server: str) -> None:
    assert open_page(browser, f"{live_server}/", "ready") == "ready"
    assert waypoints(browser) == []
    methods = js(browser, "return [...document.getElementById('method').options].map(o => o.value)")
    assert methods == schema_choices(PlanRequest.model_json_schema(), "method")
    for pose in ((0.0, 0.0), (8.0, 5.0), (-6.0, -6.0), (5.0, -8.0)):
        click_map(browser, pose)
    added = waypoints(browser)
    assert len(added) == 4 and len(browser.find_elements(By.CSS_SELECTOR, "circle.waypoint")) == 4
    for got, want in zip(added, ((0, 0), (8, 5), (-6, -6), (5, -8)), strict=True):
        assert got == pytest.approx(want, abs=0.15)  # within a pixel of the map
    # drag waypoint 1 by 43 px to the right (5 deg of phi_y), double-click waypoint 3 away
    circles = browser.find_elements(By.CSS_SELECTOR, "circle.waypoint")
    ActionChains(browser).click_and_hold(circles[1]).move_by_offset(43, 0).release().perform()
    moved = waypoints(browser)
    assert len(moved) == 4 and moved[1][0] == pytest.approx(added[1][0] + 5, abs=0.3)
    assert moved[1][1] == pytest.approx(added[1][1], abs=0.15)
    ActionChains(browser).double_click(
        browser.find_elements(By.CSS_SELECTOR, "circle.waypoint")[3]
    ).perform()
    assert len(waypoints(browser)) == 3
    # typed in the table
    cell = browser.find_elements(By.CSS_SELECTOR, "#waypoints tbody tr")[2].find_element(
        By.CSS_SELECTOR, 'input[data-axis="1"]'
    )
    cell.clear()
    cell.send_keys("-4\t")
    assert waypoints(browser)[2][1] == -4
    # the request the page sends is the file spm-planner plan reads
    request = PlanRequest.model_validate_json(
        js(browser, "return JSON.stringify(window.spmPlayground.buildRequest())")
    )
    assert request.angle_unit == "deg" and [list(w) for w in request.waypoints] == waypoints(
        browser
    )
    browser.find_element(By.ID, "plan").click()
    assert wait_for(browser, "planned", "error") == "planned"
    expected = httpx.post(
        f"{live_server}/v1/plan", json=json.loads(request.model_dump_json(exclude_none=True)),
        timeout=60,
    ).json()  # fmt: skip
    assert polyline_points(browser, "#map-path") == [len(expected["time"])]
    assert browser.find_element(By.ID, "summary-duration").text == f"{expected['duration']:.4f} s"


def field_error(browser: WebDriver, field: str) -> str:
    return browser.find_element(By.CSS_SELECTOR, f'[data-error-for="{field}"]').text


def test_a_422_is_shown_next_to_its_field(browser: WebDriver, live_server: str) -> None:
    assert open_page(browser, f"{live_server}/?example=eq29", "planned") == "planned"
    velocity = browser.find_element(By.ID, "velocity2")
    velocity.clear()
    velocity.send_keys("-1")
    browser.find_element(By.ID, "plan").click()
    assert wait_for(browser, "error") == "error"
    assert "greater than 0" in field_error(browser, "limits.velocity")
    assert field_error(browser, "limits.velocity").startswith("[1]")  # the actuator's index
    problem = browser.find_element(By.ID, "problem")
    assert problem.is_displayed() and "limits.velocity" in problem.text and "422" in problem.text
    label = browser.find_element(By.CSS_SELECTOR, '[data-field="limits.velocity"]')
    assert "has-error" in (label.get_attribute("class") or "")
    assert polyline_points(browser, "#map-path") == [0]  # no plan drawn for a refused request
    # an unreachable waypoint: named, its row and its circle marked
    velocity.clear()
    velocity.send_keys("114.59")
    cell = browser.find_elements(By.CSS_SELECTOR, "#waypoints tbody tr")[1].find_element(
        By.CSS_SELECTOR, 'input[data-axis="0"]'
    )
    cell.clear()
    cell.send_keys("-25\t")
    browser.find_element(By.ID, "plan").click()
    assert wait_for(browser, "error") == "error"
    assert field_error(browser, "limits.velocity") == ""
    assert "unreachable" in field_error(browser, "waypoints")
    rows = browser.find_elements(By.CSS_SELECTOR, "#waypoints tbody tr")
    assert "bad" in (rows[1].get_attribute("class") or "")
    assert "bad" not in (rows[0].get_attribute("class") or "")
    circles = browser.find_elements(By.CSS_SELECTOR, "circle.waypoint")
    assert ["bad" in (c.get_attribute("class") or "") for c in circles] == [False, True]
    # fixed, it plans again
    cell.clear()
    cell.send_keys("-10\t")
    browser.find_element(By.ID, "plan").click()
    assert wait_for(browser, "planned", "error") == "planned"
    assert browser.find_element(By.ID, "problem").is_displayed() is False


def test_nothing_comes_from_another_host(browser: WebDriver, live_server: str) -> None:
    browser.get_log("browser")  # drop the earlier tests' entries (their 422s) ...
    started = 1000 * time.time()  # [ms] ... and any that arrive late
    assert open_page(browser, f"{live_server}/?example=eq29", "planned") == "planned"
    loaded = js(browser, "return performance.getEntriesByType('resource').map(e => e.name)")
    loaded.append(browser.current_url)
    assert len(loaded) >= 5  # the css, the js, the schema, the example, the map, the plan
    assert all(url.startswith(live_server + "/") for url in loaded), loaded
    errors = [
        entry
        for entry in browser.get_log("browser")
        if entry["level"] == "SEVERE" and entry["timestamp"] >= started
    ]
    assert not errors, errors  # no script error, no failed request


# -- the live mode ---------------------------------------------------------------------------


def body_counts(browser: WebDriver) -> dict[str, int]:
    """The live mode's counts, as the page sets them on ``body`` (data-replans, ...)."""
    names = ("replans", "sent", "superseded", "declined", "errors", "coalesced", "fallbacks")
    body = browser.find_element(By.TAG_NAME, "body")
    return {name: int(body.get_attribute(f"data-{name}") or -1) for name in names}


def stream_answers(live_server: str) -> dict[str, float]:
    """spm_stream_updates_total of the service, by status."""
    text = httpx.get(f"{live_server}/metrics").text
    found = re.findall(r'^spm_stream_updates_total\{status="([^"]+)"\} (\S+)$', text, re.M)
    return {status: float(value) for status, value in found}


def look(browser: WebDriver) -> tuple[str, str]:
    """A digest of the mechanism's drawing and the position plot's cursor x, now."""
    image, cursor = js(
        browser,
        "return [document.getElementById('mechanism-canvas').toDataURL(),"
        "document.querySelector('#plot-position line.cursor').getAttribute('x1')];",
    )
    return hashlib.sha256(image.encode()).hexdigest(), str(cursor)


def inked_pixels(browser: WebDriver) -> int:
    """Pixels of the mechanism's canvas that are not white."""
    return int(
        js(
            browser,
            "const c = document.getElementById('mechanism-canvas');"
            "const d = c.getContext('2d').getImageData(0, 0, c.width, c.height).data;"
            "let n = 0; for (let k = 0; k < d.length; k += 4)"
            "  if (d[k] < 250 || d[k + 1] < 250 || d[k + 2] < 250) n++;"
            "return n;",
        )
    )


def shown_state(plan: dict[str, Any], t: float) -> tuple[list[float], list[float]]:
    """Position and velocity of a plan body at time t, as api/static/motion.js interpolates
    them: the cubic through the samples' positions and velocities; velocity linear."""
    times, actuators = plan["time"], plan["actuators"]
    if t >= times[-1]:
        return actuators["position"][-1], actuators["velocity"][-1]
    k = max(0, min(bisect.bisect_right(times, t) - 1, len(times) - 2))
    h = times[k + 1] - times[k]
    s = (t - times[k]) / h
    p0, p1 = actuators["position"][k], actuators["position"][k + 1]
    v0, v1 = actuators["velocity"][k], actuators["velocity"][k + 1]
    weights = (2 * s**3 - 3 * s**2 + 1, s**3 - 2 * s**2 + s, 3 * s**2 - 2 * s**3, s**3 - s**2)
    position = [
        weights[0] * p0[i] + weights[1] * h * v0[i] + weights[2] * p1[i] + weights[3] * h * v1[i]
        for i in range(2)
    ]
    return position, [v0[i] + s * (v1[i] - v0[i]) for i in range(2)]


def check_last_replan(browser: WebDriver) -> dict[str, Any]:
    """The last frame sent: its start is the shown motion's state when it was sent, and the
    plan shown now (its answer) begins exactly there. Returns the frame's request."""
    last = js(
        browser,
        "const f = window.spmPlayground.state.live.last;"
        "return {request: f.request, time: f.time, previous: f.previous,"
        "        shown: window.spmPlayground.state.plan};",
    )
    start = last["request"]["start"]
    position, velocity = shown_state(last["previous"], last["time"])
    assert start["position"] == pytest.approx(position, abs=START_TOL)
    assert start["velocity"] == pytest.approx(velocity, abs=START_TOL)
    shown = last["shown"]["actuators"]
    assert shown["position"][0] == pytest.approx(start["position"], abs=REPRODUCED_TOL)
    assert shown["velocity"][0] == pytest.approx(start["velocity"], abs=REPRODUCED_TOL)
    request: dict[str, Any] = last["request"]
    return request


def script_errors(browser: WebDriver, since: float) -> list[dict[str, Any]]:
    """The browser's SEVERE log entries (a script error, a failed request) since ``since``
    [ms, epoch]."""
    log = browser.get_log("browser")
    return [entry for entry in log if entry["level"] == "SEVERE" and entry["timestamp"] >= since]


def test_live_demo_streams_and_animates(browser: WebDriver, live_server: str) -> None:
    before = stream_answers(live_server)
    browser.get_log("browser")  # drop the earlier tests' entries
    started = 1000 * time.time()  # [ms]
    browser.get(f"{live_server}/?live=demo")
    WebDriverWait(browser, PLAN_TIMEOUT, poll_frequency=0.05).until(
        lambda b: state(b) in ("streaming", "streamed", "error")
    )
    looks = []
    deadline = time.monotonic() + LIVE_TIMEOUT
    while state(browser) == "streaming" and time.monotonic() < deadline:
        looks.append(look(browser))
        time.sleep(FRAME_PERIOD)
    assert state(browser) == "streamed"
    states = js(browser, "return window.spmPlayground.state.states")
    assert states[-2:] == ["streaming", "streamed"] and "planned" in states
    moves = len(js(browser, "return window.spmPlayground.DEMO.moves"))
    assert moves == DEMO_MOVES
    assert browser.find_element(By.TAG_NAME, "body").get_attribute("data-moves") == str(moves)
    counts = body_counts(browser)
    assert counts["replans"] >= moves, counts  # every move answered 200 (declines retried)
    assert counts["errors"] == 0 and counts["coalesced"] == 0, counts
    assert counts["sent"] == counts["replans"] + counts["declined"] + counts["superseded"]
    assert browser.find_element(By.ID, "live-replans").text == str(counts["replans"])
    assert browser.find_element(By.ID, "live-latency").text.endswith(" ms")
    after = stream_answers(live_server)  # the service answered what the page counted
    assert after["200"] - before.get("200", 0.0) == counts["replans"]
    assert after.get("superseded", 0.0) - before.get("superseded", 0.0) == counts["superseded"]
    # the mechanism drawn and moving, the time cursor moving across the plots
    assert inked_pixels(browser) >= MIN_INKED_PIXELS
    assert len({image for image, _ in looks}) >= 2, "the drawing never changed"
    assert len({cursor for _, cursor in looks}) >= 2, "the time cursor never moved"
    check_last_replan(browser)
    url = js(browser, "return window.spmPlayground.state.live.url")
    assert url == live_server.replace("http://", "ws://", 1) + "/v1/stream"
    loaded = js(browser, "return performance.getEntriesByType('resource').map(e => e.name)")
    assert any(name.endswith("/v1/linkage") for name in loaded)
    assert all(name.startswith(live_server + "/") for name in loaded), loaded
    assert not script_errors(browser, started)


def replanned(browser: WebDriver) -> bool:
    """Whether the live mode has re-planned and has nothing in flight or waiting."""
    idle = js(browser, "return !window.spmPlayground.state.live.busy")
    return bool(idle) and body_counts(browser)["replans"] >= 1


def test_live_drag_replans_from_the_shown_motion(browser: WebDriver, live_server: str) -> None:
    browser.get_log("browser")
    started = 1000 * time.time()  # [ms]
    assert open_page(browser, f"{live_server}/?example=eq29", "planned") == "planned"
    looks = set()
    for _ in range(REPLAY_LOOKS):  # the plan replayed: the mechanism and the cursor move
        looks.add(look(browser))
        time.sleep(FRAME_PERIOD)
    assert len(looks) >= 2
    before = waypoints(browser)[-1]
    browser.find_element(By.ID, "live").click()
    assert wait_for(browser, "streaming") == "streaming"
    target = browser.find_elements(By.CSS_SELECTOR, "circle.waypoint")[-1]
    assert "target" in (target.get_attribute("class") or "")
    drag = ActionChains(browser).click_and_hold(target)
    for _ in range(4):
        drag = drag.move_by_offset(0, -9).pause(0.05)
    drag.release().perform()
    WebDriverWait(browser, PLAN_TIMEOUT).until(replanned)
    counts = body_counts(browser)
    assert counts["errors"] == 0 and counts["sent"] >= 1, counts
    request = check_last_replan(browser)
    final = waypoints(browser)[-1]
    assert request["waypoints"] == [final]  # the latest target; the start pose is behind it
    assert final == pytest.approx([before[0], before[1] + 36 / map_scale(browser)], abs=0.15)
    browser.find_element(By.ID, "live").click()
    assert wait_for(browser, "planned") == "planned"
    assert not script_errors(browser, started)


def test_with_a_token_the_page_asks_for_it_then_plans_and_streams(
    browser: WebDriver, tmp_path: Path
) -> None:
    """A service with SPM_API_TOKEN: the page's calls are refused (401) and the token field
    says so; once the token is typed (kept in the tab's sessionStorage) the map, a plan and the
    live demo over /v1/stream (the token as a subprotocol) all work."""
    port = free_port()
    env = {**clean_env(), "SPM_API_TOKEN": TOKEN, "SPM_WORKERS": "1", "SPM_WARM_UP": "0"}
    log = tmp_path / "uvicorn.log"
    with server_process(uvicorn_command(port), port, REPO_ROOT, env, log) as server:
        assert open_page(browser, f"{server.url}/?example=eq29", "error") == "error"
        assert "API token" in field_error(browser, "token")
        assert "401" in browser.find_element(By.ID, "problem").text
        states = len(js(browser, "return window.spmPlayground.state.states"))
        browser.find_element(By.ID, "api-token").send_keys(TOKEN + "\t")  # the change event
        WebDriverWait(browser, PLAN_TIMEOUT).until(
            lambda b: len(js(b, "return window.spmPlayground.state.states")) > states
        )
        assert state(browser) == "ready", browser.find_element(By.ID, "problem").text
        assert field_error(browser, "token") == ""
        browser.find_element(By.ID, "plan").click()
        assert wait_for(browser, "planned", "error") == "planned"
        assert js(browser, "return sessionStorage.getItem('spm-planner.api-token')") == TOKEN
        before = stream_answers(server.url)
        browser.get(f"{server.url}/?live=demo")  # the same tab: the token is still there
        WebDriverWait(browser, LIVE_TIMEOUT).until(lambda b: state(b) in ("streamed", "error"))
        assert state(browser) == "streamed"
        assert browser.find_element(By.ID, "api-token").get_attribute("value") == TOKEN
        counts = body_counts(browser)
        assert counts["errors"] == 0 and counts["replans"] >= DEMO_MOVES, counts
        after = stream_answers(server.url)
        assert after["200"] - before.get("200", 0.0) == counts["replans"]
    assert TOKEN not in log.read_text()  # neither in a URL nor anywhere else of the log
