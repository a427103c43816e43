"""The playground in a real browser: headless Chromium (Debian's ``chromium`` and
``chromium-driver``) driven by Selenium against the session's live server.

It plans both paper examples on load, adds, drags and removes waypoints with the mouse and
plans them, shows a 422 next to the field it names, and loads nothing from another host.
Skipped, with the reason, where no browser is installed (``.ci/run`` installs one). Set
``SPM_PLAYGROUND_SCREENSHOT=docs/playground.png`` to write the documentation's screenshot.
"""

from __future__ import annotations

import json
import os
import shutil
import tempfile
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import httpx
import pytest

from api.schemas import PlanRequest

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

pytestmark = pytest.mark.server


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
        browser.save_screenshot(target)


def blob_text(browser: WebDriver, call: str) -> str:
    """The text of the Blob that ``window.spmPlayground.<call>`` gives (or resolves to)."""
    script = (
        "const done = arguments[arguments.length - 1];"
        f"Promise.resolve(window.spmPlayground.{call}).then(b => b.text()).then(done);"
    )
    return str(browser.execute_async_script(script))


def click_map(browser: WebDriver, pose: tuple[float, float]) -> None:
    """Click the map at ``pose`` (phi_y, phi_x) [deg] of its default ±25 deg extent."""
    extent = js(
        browser,
        "const m = window.spmPlayground.state.map; const s = m.phi_y[1] - m.phi_y[0];"
        "return [m.phi_y[0] - s / 2, m.phi_y[m.phi_y.length - 1] + s / 2];",
    )
    scale = MAP_SIZE / (extent[1] - extent[0])  # [px/deg]
    svg = browser.find_element(By.ID, "map-svg")
    offset = (round(pose[0] * scale), round(-pose[1] * scale))  # from the map's centre
    ActionChains(browser).move_to_element_with_offset(svg, *offset).click().perform()


def waypoints(browser: WebDriver) -> list[list[float]]:
    return list(js(browser, "return window.spmPlayground.state.waypoints"))


def test_waypoints_by_mouse_then_plan(browser: WebDriver, live_server: str) -> None:
    assert open_page(browser, f"{live_server}/", "ready") == "ready"
    assert waypoints(browser) == []
    methods = js(browser, "return [...document.getElementById('method').options].map(o => o.value)")
    assert methods == PlanRequest.model_json_schema()["properties"]["method"]["enum"]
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
