"""The dashboard in headless Chromium (Debian's chromium + chromedriver, driven by selenium): it is
loaded during a run, the numbers move, the per-level bars, throughput, ETA and isometric views
render, and screenshots are saved (under the test's tmp folder, and ``$CADFORGE_ARTIFACTS`` if set)."""

from __future__ import annotations

import os
import shutil
from pathlib import Path

import httpx
import pytest

from .conftest import API_KEY, unavailable, wait_complete, wait_for

webdriver = pytest.importorskip("selenium.webdriver")
SAMPLES = 16


@pytest.fixture
def browser():
    from selenium.webdriver.chrome.options import Options
    from selenium.webdriver.chrome.service import Service

    binary = next(filter(None, (shutil.which(b) for b in ("chromium", "chromium-browser", "google-chrome"))), None)
    driver_path = shutil.which("chromedriver")
    if not binary or not driver_path:
        unavailable("chromium and chromedriver are not installed (apt-get install chromium chromium-driver)")
    options = Options()
    options.binary_location = binary
    for arg in ("--headless=new", "--no-sandbox", "--disable-dev-shm-usage", "--disable-gpu", "--window-size=1360,1100"):
        options.add_argument(arg)
    driver = webdriver.Chrome(service=Service(driver_path), options=options)
    driver.set_page_load_timeout(60)
    yield driver
    driver.quit()


def _screenshot(driver, tmp_path: Path, name: str) -> Path:
    path = tmp_path / name
    assert driver.save_screenshot(str(path)) and path.stat().st_size > 10_000
    if os.environ.get("CADFORGE_ARTIFACTS"):
        target = Path(os.environ["CADFORGE_ARTIFACTS"])
        target.mkdir(parents=True, exist_ok=True)
        shutil.copy(path, target / name)
    return path


def test_dashboard_updates_live_during_a_run(stack_factory, engine, redis_url, browser, tmp_path):
    from selenium.webdriver.common.by import By

    stack = stack_factory(redis_url)
    stack.worker("w1")
    stack.scheduler()
    stack.packager()
    api = stack.api()
    response = httpx.post(f"{api}/releases", headers={"X-API-Key": API_KEY}, timeout=10,
                          json={"name": "dashboard", "samples": SAMPLES, "seed": 2, "quotas": [25, 25, 25, 25]})
    assert response.status_code == 201, response.text
    rid = response.json()["id"]

    browser.get(f"{api}/?release={rid}")
    text_of = lambda css: browser.find_element(By.CSS_SELECTOR, css).text  # noqa: E731
    first = wait_for(lambda: browser.find_element(By.ID, "release").is_displayed()
                     and 0 < int(text_of("#accepted-total") or 0) < SAMPLES and int(text_of("#accepted-total")),
                     120, "the dashboard to show a first accepted sample", stack, interval=0.1)
    moved = wait_for(lambda: 0 < (n := int(text_of("#accepted-total"))) - first and n < SAMPLES and n, 120,
                     "the accepted count to move", stack, interval=0.1)
    assert moved > first
    assert text_of("#release-status") == "running" and text_of("#samples-total") == str(SAMPLES)
    wait_for(lambda: float(text_of("#rate")) > 0 and text_of("#eta") not in ("", "–"), 30, "rate and ETA", stack)
    # read in one script: each poll re-renders the rows, so elements found earlier may be gone
    levels = browser.execute_script("return [...document.querySelectorAll('#levels .level')].map(e => "
                                    "[e.getAttribute('data-level'), getComputedStyle(e.querySelector('.fill')).width])")
    assert [level for level, _ in levels] == ["1", "2", "3", "4"]
    assert any(width not in ("0px", "") for _, width in levels)
    wait_for(lambda: browser.find_element(By.ID, "throughput-line").get_attribute("points"), 30, "throughput", stack)
    wait_for(lambda: browser.execute_script(
        "const imgs = [...document.querySelectorAll('#recent img')];"
        "return imgs.length > 0 && imgs.every(i => i.complete && i.naturalWidth > 0);"), 30, "isometric views", stack)
    assert int(text_of("#worker-count")) >= 1
    _screenshot(browser, tmp_path, "dashboard-running.png")

    wait_complete(engine, rid, stack)
    wait_for(lambda: text_of("#release-status") == "complete" and text_of("#accepted-total") == str(SAMPLES), 30,
             "the dashboard to show the release complete", stack)
    assert text_of("#eta") == "done"
    rows = browser.find_elements(By.CSS_SELECTOR, "#releases tbody tr")
    assert any(r.get_attribute("data-id") == str(rid) for r in rows)
    _screenshot(browser, tmp_path, "dashboard-complete.png")
