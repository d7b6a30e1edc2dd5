"""The plan viewer (/viewer) in a real browser: Debian's chromium and chromedriver, driven by
selenium, against a real uvicorn on loopback. No console errors, no request outside the service;
a plan animates; plots and report render; an infeasible plan highlights its failing leg;
compare overlays three back-ends; an API key works; clicking the workspace map sets the goal."""

from __future__ import annotations

import os
import shutil
import tempfile
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import httpx
import pytest
from live import live_server

CHROMIUM = shutil.which("chromium") or shutil.which("chromium-browser")
CHROMEDRIVER = shutil.which("chromedriver")
SCREENSHOTS = Path(tempfile.gettempdir()) / "hexapose-viewer"  # for people to look at

pytestmark = pytest.mark.skipif(
    CHROMEDRIVER is None and not os.environ.get("CI"), reason="no chromedriver here"
)


@pytest.fixture(scope="module")
def url() -> Iterator[str]:
    with live_server() as u:
        yield u


@pytest.fixture(scope="module")
def keyed() -> Iterator[str]:
    with live_server({"HEXAPOSE_API_KEY": "bench-key"}) as u:
        yield u


@pytest.fixture(scope="module")
def chromium() -> Iterator[Any]:
    """One headless Chromium for the module's tests (its start is most of a short test)."""
    assert CHROMIUM is not None and CHROMEDRIVER is not None, "CI installs chromium-driver"
    from selenium import webdriver
    from selenium.webdriver.chrome.service import Service

    opts = webdriver.ChromeOptions()
    opts.binary_location = CHROMIUM
    for flag in ("--headless=new", "--no-sandbox", "--disable-gpu", "--window-size=1500,1400"):
        opts.add_argument(flag)
    for flag in ("--disable-background-networking", "--disable-component-update", "--no-first-run"):
        opts.add_argument(flag)
    opts.set_capability("goog:loggingPrefs", {"browser": "ALL"})
    with tempfile.TemporaryDirectory() as profile:
        opts.add_argument(f"--user-data-dir={profile}")
        driver = webdriver.Chrome(service=Service(executable_path=CHROMEDRIVER), options=opts)
        driver.set_page_load_timeout(60)
        try:
            yield driver
        finally:
            driver.quit()


@pytest.fixture
def browser(chromium: Any) -> Any:
    """The module's Chromium on a blank page, its console read out: each test starts clean
    (every page a test opens is new; the keyed server is another origin, its storage apart)."""
    chromium.get("about:blank")
    chromium.get_log("browser")  # drained: a test sees only its own console
    return chromium


def _wait(driver: Any, js: str, timeout: float = 60.0) -> Any:
    """Until the script ``js`` returns something truthy; that value."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        value = driver.execute_script(js)
        if value:
            return value
        time.sleep(0.1)
    raise AssertionError(f"timed out waiting for: {js}")


def _open(driver: Any, url: str) -> None:
    driver.get(f"{url}/viewer")
    _wait(driver, "return document.getElementById('status').textContent === 'ready'")


def _set(driver: Any, **values: Any) -> None:
    for k, v in values.items():
        driver.execute_script(
            "const el = document.getElementById(arguments[0]); el.value = arguments[1];"
            "el.dispatchEvent(new Event('change'));",
            k,
            str(v),
        )


def _plan(driver: Any) -> str:
    driver.find_element("id", "plan").click()
    return _wait(
        driver,
        "const s = document.getElementById('status').textContent;return s !== 'planning…' && s",
    )


def _errors(driver: Any) -> list[str]:
    return [e["message"] for e in driver.get_log("browser") if e["level"] == "SEVERE"]


def _outside(driver: Any, url: str) -> list[str]:
    names = driver.execute_script(
        "return performance.getEntriesByType('resource').map((e) => e.name)"
    )
    return [n for n in names if not n.startswith(url) and not n.startswith("data:")]


def test_a_plan_animates_with_its_plots_and_report(url: str, browser: Any) -> None:
    assert httpx.get(f"{url}/viewer").headers["content-security-policy"].count("script-src 'self';")
    _open(browser, url)
    assert "planned" in _plan(browser), browser.find_element("id", "status").text
    legs = browser.execute_script("return document.getElementById('scene').data.map((t) => t.name)")
    assert {"RF", "RM", "RR", "LR", "LM", "LF", "body", "support polygon"} <= set(legs)
    n_joint_traces = browser.execute_script("return document.getElementById('joints').data.length")
    assert n_joint_traces == 12  # 3 joints × q, q̇, q̈, τ of the selected leg
    rows = browser.find_elements("css selector", "#report tr")
    assert len(rows) > 10 and not browser.find_elements("css selector", "#report tr.failed")
    browser.find_element("id", "play").click()
    first = browser.find_element("id", "time").text
    _wait(browser, f"return document.getElementById('time').textContent !== {first!r}", 10)
    SCREENSHOTS.mkdir(exist_ok=True)
    browser.save_screenshot(str(SCREENSHOTS / "viewer.png"))
    assert _errors(browser) == [] and _outside(browser, url) == []


def test_an_infeasible_plan_highlights_the_failing_leg(url: str, browser: Any) -> None:
    _open(browser, url)
    _set(browser, duration=0.15)
    _plan(browser)
    message = browser.find_element("id", "message").text
    assert "infeasible" in message and "fails:" in message
    failing = browser.execute_script(
        "return document.getElementById('scene').data.filter((t) => / \\(fails\\)$/.test(t.name))"
        ".map((t) => [t.name, t.line.color])"
    )
    assert len(failing) == 1 and failing[0][1] == "#d00", failing
    leg = failing[0][0].split()[0]
    assert leg in message and browser.find_element("id", "leg").get_attribute("value") == leg
    assert browser.find_elements("css selector", "#report tr.failed")
    assert _errors(browser) == []


def test_compare_overlays_three_backends(url: str, browser: Any) -> None:
    _open(browser, url)
    browser.find_element("id", "compare").click()
    _wait(browser, "return /compared/.test(document.getElementById('status').textContent)", 120)
    groups = browser.execute_script(
        "return [...new Set(document.getElementById('joints').data.map((t) => t.legendgroup))]"
    )
    assert sorted(groups) == ["quintic", "ruckig", "toppra"], groups
    assert len(browser.find_elements("css selector", "#comparetable tr")) == 4
    assert _errors(browser) == []


def test_clicking_the_workspace_map_sets_the_goal(url: str, browser: Any) -> None:
    from selenium.webdriver.common.action_chains import ActionChains

    _open(browser, url)
    browser.find_element("id", "wsmap").click()
    _wait(browser, "return document.getElementById('status').textContent === 'workspace mapped'")
    plot = browser.find_element("id", "ws")
    # wholly in view: selenium clicks relative to the centre of the element's visible part
    browser.execute_script("arguments[0].scrollIntoView({block: 'center'})", plot)
    before = browser.find_element("id", "pitch").get_attribute("value")
    # where pitch 12.5°, roll 12.5° is on the map, by plotly's own axes (pixels in the div)
    px, py = browser.execute_script(
        "const l = document.getElementById('ws')._fullLayout;"
        "return [l.xaxis._offset + l.xaxis.l2p(12.5), l.yaxis._offset + l.yaxis.l2p(12.5)];"
    )
    w, h = plot.size["width"], plot.size["height"]
    # a real click there (selenium's offsets are from the element's centre)
    ActionChains(browser).move_to_element_with_offset(
        plot, int(px - w / 2), int(py - h / 2)
    ).click().perform()
    _wait(browser, "return /goal set/.test(document.getElementById('status').textContent)")
    pitch = float(browser.find_element("id", "pitch").get_attribute("value"))
    roll = float(browser.find_element("id", "roll").get_attribute("value"))
    assert before != str(pitch)
    assert pitch == pytest.approx(12.5, abs=1.3) and roll == pytest.approx(12.5, abs=1.3)
    assert _errors(browser) == []


def test_with_an_api_key_the_page_asks_for_it_and_works(keyed: str, browser: Any) -> None:
    browser.get(f"{keyed}/viewer")
    _wait(browser, "return /API key/.test(document.getElementById('status').textContent)")
    _set(browser, apikey="bench-key")
    _wait(browser, "return document.getElementById('status').textContent === 'ready'")
    assert "planned" in _plan(browser)
    # the page's own 401 before the key is in the console; nothing else
    assert all("401" in e for e in _errors(browser))


def test_hexapose_view_prints_the_page_and_starts_the_service_if_needed(url: str) -> None:
    import subprocess
    import sys

    from live import free_port

    port = url.rsplit(":", 1)[1]
    out = subprocess.run(
        [sys.executable, "-m", "app.cli", "view", "--port", port],
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert out.returncode == 0 and out.stdout.strip() == f"{url}/viewer", out
    fresh = free_port()
    proc = subprocess.Popen(
        [sys.executable, "-m", "app.cli", "view", "--port", str(fresh)],
        stdout=subprocess.PIPE,
        text=True,
    )
    try:
        assert proc.stdout is not None
        page = proc.stdout.readline().strip()
        assert page == f"http://127.0.0.1:{fresh}/viewer"
        deadline = time.monotonic() + 60
        while True:
            try:
                if httpx.get(page, timeout=1).status_code == 200:
                    break
            except httpx.HTTPError:
                pass
            assert time.monotonic() < deadline, "hexapose view did not start the service"
            time.sleep(0.2)
    finally:
        proc.terminate()
        proc.wait(timeout=30)


def test_an_uploaded_robot_file_is_planned(url: str, browser: Any, tmp_path: Path) -> None:
    desc = httpx.get(f"{url}/v1/robots/pxmark4").json()
    path = tmp_path / "pxmark4.json"
    path.write_text(__import__("json").dumps(desc))
    _open(browser, url)
    browser.find_element("id", "robotfile").send_keys(str(path))
    assert "planned" in _plan(browser)
    hips = browser.execute_script(
        "const t = document.getElementById('scene').data.find((t) => t.name === 'RF');"
        "return [t.x[0], t.y[0]]"
    )
    rf = next(leg for leg in desc["legs"] if leg["name"] == "RF")["hip_body"]
    assert hips[0] == pytest.approx(rf[0], abs=2e-3) and hips[1] == pytest.approx(rf[1], abs=2e-3)
