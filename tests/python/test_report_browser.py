"""The sweep report (report.html) opened in a real browser: headless Debian
Chromium driven by Playwright (both installed by tools/bootstrap.sh). Every
image loads (natural size > 0), the tables are there, the console has no
errors, and the page makes no request outside its own file (it must work
offline: images are inlined as data: URIs)."""
import json
import os
import pathlib
import shutil
import subprocess
import sys

import pytest

ROOT = pathlib.Path(__file__).resolve().parents[2]
CHROMIUM = shutil.which("chromium") or "/usr/bin/chromium"
FLAGS = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-background-networking",
         "--disable-component-update", "--disable-sync", "--no-first-run"]

try:
    from playwright.sync_api import sync_playwright
except ImportError:  # pragma: no cover - bootstrap installs it
    sync_playwright = None

pytestmark = pytest.mark.skipif(
    sync_playwright is None or not os.access(CHROMIUM, os.X_OK),
    reason="needs Playwright (pip install playwright) and Debian's chromium (apt-get install chromium); "
           "tools/bootstrap.sh installs both")

# The smallest sweep that still makes every part of the report: two families,
# two budgets each, one seed, a tiny scene.
CONFIG = {
    "description": "browser test: the smallest sweep with every report section",
    "set": {"camera.resolution": [24, 18]},
    "threads": 2,
    "seeds": 1,
    "reference": {"spp": 64},
    "metric": "relmse",
    "baselines": ["path", "photon"],
    "families": [
        {"name": "path", "group": "methods", "set": {"render.integrator": "path"}, "ladder": {"render.spp": [2, 8]}},
        {"name": "photon", "group": "methods", "set": {"render.integrator": "photon", "render.spp": 1},
         "ladder": {"render.photons.volume": [500, 2000], "render.photons.indirect": [250, 1000]}},
    ],
}

SCENE = {
    "camera": {"position": [0, 1.0, 4.0], "look_at": [0, 0.7, 0], "fov": 40, "resolution": [24, 18]},
    "lights": [{"type": "quad", "corner": [-0.5, 2.5, -0.5], "u": [1, 0, 0], "v": [0, 0, 1], "radiance": 12},
               {"type": "environment", "radiance": 0.05}],
    "shapes": [{"type": "quad", "corner": [-3, 0, 3], "u": [6, 0, 0], "v": [0, 0, -6]},
               {"type": "box", "min": [-0.4, 0, -0.4], "max": [0.4, 0.8, 0.4]}],
    "media": [{"type": "homogeneous", "min": [-3, 0, -3], "max": [3, 2.6, 3], "sigma_s": 0.25, "sigma_a": 0.02}],
    "render": {"integrator": "path", "max_depth": 6},
}


@pytest.fixture(scope="module")
def report(murk_bin, tmp_path_factory):
    d = tmp_path_factory.mktemp("report")
    (d / "tiny.json").write_text(json.dumps(SCENE))
    (d / "cfg.json").write_text(json.dumps(CONFIG))
    r = subprocess.run([murk_bin, "sweep", str(d / "tiny.json"), "--config", str(d / "cfg.json"), "-o",
                        str(d / "out"), "--cache", str(d / "cache"), "-q"], capture_output=True, text=True,
                       env=dict(os.environ, MURK_PYTHON=sys.executable), timeout=600)
    assert r.returncode == 0, r.stderr
    html = d / "out" / "report.html"
    assert html.exists()
    return html


@pytest.mark.slow
def test_report_loads_offline_in_chromium(report):
    console, page_errors, requests, external = [], [], [], []
    with sync_playwright() as p:
        browser = p.chromium.launch(executable_path=CHROMIUM, args=FLAGS, headless=True)
        try:
            page = browser.new_page()

            def route(r):
                url = r.request.url
                requests.append(url)
                if url.startswith(("file://", "data:")):
                    r.continue_()
                else:
                    external.append(url)
                    r.abort()

            page.route("**/*", route)
            page.on("console", lambda m: console.append((m.type, m.text)))
            page.on("pageerror", lambda e: page_errors.append(str(e)))
            page.goto(report.as_uri(), wait_until="load")
            images = page.eval_on_selector_all(
                "img", "els => els.map(e => ({src: e.src.slice(0, 40), w: e.naturalWidth, h: e.naturalHeight, "
                "complete: e.complete}))")
            tables = page.eval_on_selector_all("table", "els => els.map(e => e.rows.length)")
            # Rows whose cells are all empty (an empty heading row showed in the machine table).
            empty_rows = page.eval_on_selector_all(
                "tr", "els => els.filter(r => r.cells.length && [...r.cells].every(c => !c.textContent.trim()))"
                ".map(r => r.closest('table').textContent.slice(0, 40))")
            title = page.title()
            text = page.inner_text("body")
            page.screenshot(path=str(report.parent / "report-screenshot.png"), full_page=True)
        finally:
            browser.close()
    assert external == [], f"the report requests outside resources: {external}"
    assert requests and requests[0].startswith("file://")
    assert [m for m in console if m[0] == "error"] == [], console
    assert page_errors == []
    assert images, "no images in the report"
    bad = [i for i in images if not (i["complete"] and i["w"] > 0 and i["h"] > 0)]
    assert bad == [], bad
    assert len(tables) >= 3 and all(n >= 2 for n in tables), tables  # reference, summary, machine, runs
    assert empty_rows == [], empty_rows
    assert title
    assert "path" in text and "photon" in text
