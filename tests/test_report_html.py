"""report.html in a real browser: headless Chromium (Debian's `chromium`) driven by Playwright.

Each report must open with no JavaScript error and no network request, draw the robot (non-empty 3D
canvas), animate (two screenshots at different times differ), load every plot, and list one
certificate row per constraint. Skipped, saying why, only where Chromium or Playwright is missing."""

from __future__ import annotations

import io
import json
import shutil
import time
from pathlib import Path

import numpy as np
import pytest

from safemotion.cli import main
from safemotion.replan.kick import Atlas, default_atlas_path

CHROMIUM = shutil.which("chromium") or shutil.which("chromium-browser")
playwright = pytest.importorskip(
    "playwright.sync_api", reason="Playwright (pip: playwright) is not installed"
)
pytestmark = pytest.mark.skipif(
    CHROMIUM is None,
    reason="Debian's chromium is not installed (.ci/run installs it with apt-get; it could not here)",
)
FLAGS = [
    "--no-sandbox",
    "--disable-gpu",
    "--enable-unsafe-swiftshader",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--no-first-run",
    "--disable-default-apps",
]


@pytest.fixture(scope="module")
def browser():
    with playwright.sync_playwright() as p:
        b = p.chromium.launch(executable_path=CHROMIUM, args=FLAGS)
        yield b
        b.close()


@pytest.fixture(scope="module")
def demo_report(tmp_path_factory):
    out = tmp_path_factory.mktemp("demo")
    assert main(["demo", "-o", str(out)]) == 0
    return out


@pytest.fixture(scope="module")
def kick_report(tmp_path_factory):
    atlas = Atlas.load(default_atlas_path())
    entry = min(atlas.entries, key=lambda e: abs(e.x_m - 0.01) + abs(e.h_m - 0.03))
    out = tmp_path_factory.mktemp("kick")
    assert (
        main(
            [
                "kick",
                "replan",
                "--x-cm",
                str(entry.x_m * 100 + 0.1),
                "--h-cm",
                str(entry.h_m * 100),
                "-o",
                str(out),
            ]
        )
        == 0
    )
    return out


def _open(browser, report: Path):
    page = browser.new_page(viewport={"width": 1200, "height": 900})
    errors, requests = [], []
    page.on("pageerror", lambda e: errors.append(f"page error: {e}"))
    page.on("console", lambda m: errors.append(f"console {m.type}: {m.text}") if m.type == "error" else None)
    page.on("request", lambda r: requests.append(r.url))
    page.goto(report.resolve().as_uri())
    page.wait_for_load_state("load")
    viewer = next(f for f in page.frames if f != page.main_frame)
    viewer.wait_for_function("typeof animator !== 'undefined' && animator.actions.length > 0", timeout=30_000)
    return page, viewer, errors, requests


def _canvas_png(viewer):
    from PIL import Image

    return np.asarray(
        Image.open(io.BytesIO(viewer.locator("canvas").first.screenshot())).convert("RGB"), float
    )


def _check_report(browser, folder: Path, constraints: int | None):
    page, viewer, errors, requests = _open(browser, folder / "report.html")
    try:
        first = _canvas_png(viewer)
        t0 = viewer.evaluate("animator.actions[0].time")
        time.sleep(0.8)
        second = _canvas_png(viewer)
        t1 = viewer.evaluate("animator.actions[0].time")
        assert first.std() > 5, "the 3D canvas is blank"
        # the robot is drawn: a region differs from the background gradient of an empty scene
        assert np.abs(first - second).max() > 30 and t1 != t0, "the animation does not advance"
        images = page.evaluate("Array.from(document.images).map(i => [i.complete, i.naturalWidth])")
        assert images and all(ok and w > 0 for ok, w in images), f"a plot did not load: {images}"
        rows = page.evaluate("document.querySelectorAll('#certificate tbody tr').length")
        assert rows == (constraints or 0)
        if constraints:  # the table sorts on click: by name, then rows are in name order
            heading = page.locator("#certificate th[data-col='0']")
            heading.scroll_into_view_if_needed()
            time.sleep(0.3)  # let the scroll settle: a click computed mid-scroll lands elsewhere
            heading.click()
            names = page.evaluate(
                "Array.from(document.querySelectorAll('#certificate tbody tr td:first-child'))"
                ".map(c => c.textContent)"
            )
            assert names == sorted(names)
        # pause, scrub: the viewer follows the slider
        viewer.click("#play")
        viewer.evaluate(
            "document.getElementById('scrub').value = 0.01; "
            "document.getElementById('scrub').dispatchEvent(new Event('input'))"
        )
        assert abs(viewer.evaluate("animator.actions[0].time") - 0.01) < 1e-6
        assert errors == [], errors
        local = [u for u in requests if u.startswith(("file:", "data:", "about:", "blob:"))]
        assert requests == local and len([u for u in requests if u.startswith("file:")]) == 1, requests
    finally:
        page.close()


def test_demo_step_report_opens_renders_and_animates(browser, demo_report):
    data = json.loads((demo_report / "motion.json").read_text())
    _check_report(browser, demo_report, len(data["certificate"]["constraints"]))
    html = (demo_report / "report.html").read_text()
    assert "Physics replay (MuJoCo)" in html  # the demo replays before it writes the report
    assert (demo_report / "motion.gif").stat().st_size > 10_000


def test_kick_report_shows_the_ball_and_the_boxes_certificate(browser, kick_report):
    atlas = Atlas.load(default_atlas_path())
    n = len(atlas.entries[0].box.certificate.constraints)
    _check_report(browser, kick_report, n)
    html = (kick_report / "report.html").read_text()
    assert "impact point" in html and "re-planned" in html


def test_walk_report_shows_the_walk(browser, tmp_path):
    out = tmp_path / "walk"
    scene = Path(__file__).parents[1] / "examples" / "scene_obstacles.json"
    assert main(["walk", str(scene), "-o", str(out)]) == 0
    _check_report(browser, out, None)
    html = (out / "report.html").read_text()
    assert "floor rectangles the feet avoid" in html and "Footsteps" in html
    walk = json.loads((out / "walk.json").read_text())
    rows = html.split('<table id="walk-certificates"')[1].split("</table>")[0].count("<tr>") - 1
    assert rows == 2 * len(walk["steps"])  # a swing and a transfer per step, each read from its library file
    assert html.count("<td>certified</td>") >= rows and "NO (changed)" not in html


def test_report_command_rewrites_a_motion_file_and_refuses_other_files(demo_report, tmp_path, capsys):
    out = tmp_path / "again"
    assert main(["report", str(demo_report / "motion.json"), "-o", str(out)]) == 0
    assert (out / "report.html").exists() and (out / "zmp.png").exists()
    bad = tmp_path / "scene.json"
    shutil.copyfile(Path(__file__).parents[1] / "examples" / "scene_obstacles.json", bad)
    for path in (bad, demo_report / "rounds.json", tmp_path / "missing.json"):
        target = tmp_path / f"no_{path.stem}"
        assert main(["report", str(path), "-o", str(target)]) == 3
        assert "error:" in capsys.readouterr().err
        assert not target.exists()
