"""The viewer in a real Chromium driven by Playwright: page renders, typed input moves the robot, playback.

Needs Debian's ``chromium`` (``.ci/run`` installs it when missing; Playwright cannot download
its own browser here) and the ``playwright`` package.  Each server is ``snakeik view`` in a
subprocess on a free port, killed by the fixture's finalizer; the server's state is read from
its ``--state-file``.  Screenshots are kept in the test's tmp dir, and copied to
``$SNAKEIK_ARTIFACTS`` when that is set.
"""

from __future__ import annotations

import io
import json
import os
import re
import shutil
import subprocess
import sys
import time
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

import numpy as np
import pytest

import snakeik

CHROMIUM = os.environ.get("SNAKEIK_CHROMIUM", "/usr/bin/chromium")
#: WebGL without a GPU: SwiftShader through ANGLE.
CHROMIUM_ARGS = ["--no-sandbox", "--use-gl=angle", "--use-angle=swiftshader", "--enable-unsafe-swiftshader"]
TOL_MM = 1e-6
#: Small enough for SwiftShader to keep up on a loaded 2-core machine.
VIEWPORT = {"width": 800, "height": 500}

if not Path(CHROMIUM).is_file():  # CI fails on this skip (SNAKEIK_REQUIRE_ALL=1): .ci/run installs chromium
    pytest.skip(f"no Chromium at {CHROMIUM} (apt-get install chromium)", allow_module_level=True)
sync_playwright = pytest.importorskip("playwright.sync_api").sync_playwright


class Viewer:
    """A ``snakeik view`` subprocess and its state file."""

    def __init__(self, source: str | Path, tmp: Path) -> None:
        self.state_file = tmp / "state.json"
        self.save_dir = tmp / "saved"
        cmd = [
            sys.executable, "-m", "snakeik", "view", str(source), "--port", "0", "--no-browser",
            "--state-file", str(self.state_file), "--save-dir", str(self.save_dir),
        ]  # fmt: skip
        self.proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
        self.url = ""
        self.log: list[str] = []
        deadline = time.monotonic() + 60
        while time.monotonic() < deadline:
            line = self.proc.stdout.readline() if self.proc.stdout else ""
            if not line and self.proc.poll() is not None:
                break
            self.log.append(line)
            m = re.search(r"snakeik view: (http://127\.0\.0\.1:\d+)", line)
            if m:
                self.url = m.group(1)
                break
        if not self.url:
            self.close()
            raise RuntimeError("snakeik view did not print its URL:\n" + "".join(self.log))

    def state(self) -> dict[str, Any]:
        return json.loads(self.state_file.read_text())

    def wait_for(self, pred: Callable[[dict[str, Any]], bool], timeout: float = 30.0) -> dict[str, Any]:
        end = time.monotonic() + timeout
        st: dict[str, Any] = {}
        while time.monotonic() < end:
            try:
                st = self.state()
                if pred(st):
                    return st
            except (OSError, ValueError):
                pass
            time.sleep(0.05)
        raise AssertionError(f"state never satisfied the condition; last state: {st}")

    def close(self) -> None:
        if self.proc.poll() is None:
            self.proc.terminate()
            try:
                self.proc.wait(10)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait(5)
        if self.proc.stdout:
            self.proc.stdout.close()


@pytest.fixture(scope="module")
def browser() -> Iterator[Any]:
    with sync_playwright() as p:
        b = p.chromium.launch(executable_path=CHROMIUM, args=CHROMIUM_ARGS)
        try:
            yield b
        finally:
            b.close()


@pytest.fixture(scope="module")
def artifacts(tmp_path_factory: pytest.TempPathFactory) -> Iterator[Path]:
    out = tmp_path_factory.mktemp("viewer_screens")
    yield out
    dest = os.environ.get("SNAKEIK_ARTIFACTS")
    if dest:
        Path(dest).mkdir(parents=True, exist_ok=True)
        for f in out.iterdir():
            shutil.copy2(f, Path(dest) / f.name)


@pytest.fixture(scope="module")
def path_result(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A ``snakeik path paper_fig9 --json`` result (the scene's robot, organs and via-points)."""
    out = tmp_path_factory.mktemp("view_fig9") / "fig9_path.json"
    cmd = [sys.executable, "-m", "snakeik", "path", "paper_fig9", "--json"]
    res = subprocess.run(cmd, capture_output=True, text=True)
    assert res.returncode in (0, 1), res.stderr
    out.write_text(res.stdout)
    return out


@pytest.fixture(scope="module")
def fig9_viewer(path_result: Path) -> Iterator[Viewer]:
    """``snakeik view fig9_path.json``: one server and one page for the whole module (page loads are slow)."""
    v = Viewer(path_result, path_result.parent)
    try:
        yield v
    finally:
        v.close()


@pytest.fixture(scope="module")
def page(browser: Any, fig9_viewer: Viewer) -> Iterator[Any]:
    pg = browser.new_page(viewport=VIEWPORT)
    pg.goto(fig9_viewer.url)
    pg.get_by_label("x", exact=True).wait_for(timeout=60000)
    pg.locator("canvas").first.wait_for(timeout=60000)
    pg.wait_for_timeout(1500)  # first frames
    try:
        yield pg
    finally:
        pg.close()


def _png_rgb(data: bytes) -> np.ndarray:
    """A PNG's pixels, (H, W, 3) uint8 (Pillow, from the plot extra that the test extra installs)."""
    from PIL import Image

    with Image.open(io.BytesIO(data)) as im:
        return np.asarray(im.convert("RGB"))


def _canvas_box(page: Any) -> dict[str, float]:
    """The page-pixel box of the 3-D view (the largest canvas)."""
    canvases = page.locator("canvas")
    boxes = [canvases.nth(i).bounding_box() for i in range(canvases.count())]
    return max((b for b in boxes if b), key=lambda b: b["width"] * b["height"])


def _stats(img: np.ndarray) -> tuple[float, float]:
    """(std of the grey levels, fraction of pixels far from the background) of an RGB image."""
    grey = img[::4, ::4].astype(float).mean(axis=-1)  # every 4th pixel: the statistics, quickly
    background = np.median(grey)
    return float(grey.std()), float(np.mean(np.abs(grey - background) > 40))


def _canvas_stats(page: Any, path: Path) -> tuple[float, float]:
    """:func:`_stats` of a screenshot of the 3-D canvas (kept at ``path``)."""
    shot = page.screenshot(path=str(path), clip=_canvas_box(page))  # no wait for a "stable" element
    return _stats(_png_rgb(shot))


def _type(page: Any, label: str, value: str) -> None:
    field = page.get_by_label(label, exact=True)
    field.click()
    page.keyboard.press("Control+A")
    page.keyboard.type(value)
    page.keyboard.press("Tab")


def test_canvas_is_not_blank(page: Any, artifacts: Path) -> None:
    std, drawn = _canvas_stats(page, artifacts / "viewer_fig9_loaded.png")
    assert std > 5.0, std
    assert drawn > 0.01, drawn  # robot, organs, grid: at least 1 % of the canvas differs from the background


def _pixel(cam: dict[str, Any], point_m: np.ndarray) -> tuple[float, float]:
    """Where a scene point (m) appears in the page: viser's camera is OpenCV-style (+z forward, +y down)."""
    w, x, y, z = cam["wxyz"]
    R = np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
            [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
            [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
        ]
    )
    pc = R.T @ (np.asarray(point_m) - cam["position"])
    f = 0.5 * cam["height"] / np.tan(0.5 * cam["fov"])
    return float(0.5 * cam["width"] + f * pc[0] / pc[2]), float(0.5 * cam["height"] + f * pc[1] / pc[2])


def test_gizmo_drag_by_mouse(page: Any, fig9_viewer: Viewer) -> None:
    """Grab the gizmo's x arrow with the mouse and drag: the target moves along x, the tip follows."""
    robot = snakeik.preset("paper-4link")
    page.set_viewport_size({"width": 1280, "height": 800})  # the gizmo clear of the control panel
    try:
        st = fig9_viewer.wait_for(lambda s: s["camera"] is not None and s["camera"]["width"] == 1280)
        before = np.array(st["target"] if st["target"] is not None else st["tip"])  # where the gizmo is
        ax = _pixel(st["camera"], before * 1e-3 + [0.6 * st["gizmo_scale"], 0.0, 0.0])
        # A loaded machine can drop the first grab (the page renders the resized canvas late, so the
        # pointer-down misses the arrow): the same real drag is tried again, at most three times.
        for attempt in range(3):
            page.mouse.move(*ax)
            page.wait_for_timeout(300 * (attempt + 1))  # hover: the gizmo's pick runs on a rendered frame
            page.mouse.down()
            for k in range(1, 11):
                page.mouse.move(ax[0] - 3 * k, ax[1] + k, steps=2)
                page.wait_for_timeout(30 * (attempt + 1))
            page.mouse.up()
            try:
                st = fig9_viewer.wait_for(
                    lambda s: (
                        s["target"] is not None and abs(s["target"][0] - before[0]) > 0.5 and s["reached"]
                    ),
                    timeout=10 if attempt < 2 else 30,
                )
                break
            except AssertionError:
                if attempt == 2:
                    raise
    finally:
        page.set_viewport_size(VIEWPORT)
    after = np.array(st["target"])
    np.testing.assert_allclose(after[1:], before[1:], atol=1e-9)  # moved along the x arrow only
    assert np.linalg.norm(snakeik.fk(robot, st["q"]) - after) <= TOL_MM


def test_typed_target_is_reached(page: Any, fig9_viewer: Viewer) -> None:
    robot = snakeik.preset("paper-4link")
    target = [40.5, 30.25, 50.75]
    for label, value in zip("xyz", target, strict=True):
        _type(page, label, f"{value}")
    st = fig9_viewer.wait_for(lambda s: s["target"] == target and s["method"] == "exact")
    assert st["status"] == "REACHED" and st["reached"]
    assert np.linalg.norm(np.subtract(st["tip"], target)) <= TOL_MM
    assert np.linalg.norm(snakeik.fk(robot, st["q"]) - target) <= TOL_MM  # independently of the server's tip
    # the page says so too
    assert page.get_by_text("REACHED").count() >= 1


def test_other_method_gives_its_own_result(page: Any, fig9_viewer: Viewer) -> None:
    robot = snakeik.preset("paper-4link")
    page.get_by_label("method", exact=True).click()
    page.get_by_role("option", name="dls", exact=True).click()
    st = fig9_viewer.wait_for(lambda s: s["method"] == "dls")
    target = st["target"]
    err = float(np.linalg.norm(snakeik.fk(robot, st["q"]) - target))
    assert st["error_mm"] == pytest.approx(err, abs=1e-9)
    assert st["status"] in {s.name for s in snakeik.Status}
    page.get_by_label("method", exact=True).click()
    page.get_by_role("option", name="exact", exact=True).click()
    st = fig9_viewer.wait_for(lambda s: s["method"] == "exact" and s["reached"])
    assert np.linalg.norm(np.subtract(st["tip"], target)) <= TOL_MM


def test_screenshot_button_writes_a_png(page: Any, fig9_viewer: Viewer, artifacts: Path) -> None:
    page.get_by_role("button", name="save screenshot").click()
    st = fig9_viewer.wait_for(lambda s: s["saved"].endswith(".png"), timeout=30)
    data = Path(st["saved"]).read_bytes()
    assert data[:8] == b"\x89PNG\r\n\x1a\n"
    shutil.copy2(st["saved"], artifacts / "viewer_fig9_render.png")


def test_unreachable_target_and_a_refusal_shown_in_the_page(page: Any, fig9_viewer: Viewer) -> None:
    """An unreachable target is flagged with its nearest point; a slider move then is refused in the page."""
    for label, value in zip("xyz", ("400", "0", "0"), strict=True):
        _type(page, label, value)
    st = fig9_viewer.wait_for(lambda s: s["target"] == [400.0, 0.0, 0.0])
    assert not st["reached"] and st["status"] == "UNREACHABLE"
    assert st["error_mm"] == pytest.approx(400.0 - snakeik.preset("paper-4link").reach, abs=1e-6)
    assert np.linalg.norm(np.subtract(st["nearest_point"], st["tip"])) <= 1e-9
    page.get_by_role("slider").first.focus()  # the self-motion slider, by keyboard
    page.keyboard.press("ArrowRight")
    st = fig9_viewer.wait_for(lambda s: "unreachable" in s["refused"])
    page.get_by_text(re.compile("refused")).first.wait_for(timeout=30000)
    assert st["target"] == [400.0, 0.0, 0.0]  # the refused value changed nothing


def test_ghost_fan_by_mouse_and_readme_screenshot(page: Any, fig9_viewer: Viewer, artifacts: Path) -> None:
    """Tick the ghost fan with the mouse; the page then draws the self-motion (the README's picture)."""
    robot = snakeik.preset("paper-4link")
    for label, value in zip("xyz", (45.0, 20.0, 40.0), strict=True):
        _type(page, label, f"{value}")
    fig9_viewer.wait_for(lambda s: s["target"] == [45.0, 20.0, 40.0] and s["reached"])
    page.get_by_label("ghost fan", exact=True).click()
    st = fig9_viewer.wait_for(lambda s: s["ghosts"] > 0)
    assert np.linalg.norm(snakeik.fk(robot, st["q"]) - [45.0, 20.0, 40.0]) <= TOL_MM
    close = page.locator(".mantine-Notification-closeButton")
    if close.count():  # the "software WebGL rendering" notice
        close.first.click()
    page.set_viewport_size({"width": 1280, "height": 800})
    try:
        page.wait_for_timeout(800)
        box = _canvas_box(page)
        img = _png_rgb(page.screenshot(path=str(artifacts / "viewer_readme.png")))
    finally:
        page.set_viewport_size(VIEWPORT)
    x0, y0 = int(box["x"]), int(box["y"])
    std, _ = _stats(img[y0 : y0 + int(box["height"]), x0 : x0 + int(box["width"])])
    assert std > 5.0


def test_path_result_plays_to_the_end(page: Any, fig9_viewer: Viewer, path_result: Path) -> None:
    """The opened ``snakeik path`` result: set the speed, press play by mouse; it plays to its end."""
    q = json.loads(path_result.read_text())["q"]
    st = fig9_viewer.state()
    assert st["play_end"] == len(q) - 1 and not st["playing"]
    _type(page, "speed (x)", "6")
    page.get_by_role("button", name="play / pause").click()
    # play_time reaches play_end only by playing (it starts at 0, and typing targets does not move it)
    st = fig9_viewer.wait_for(lambda s: not s["playing"] and s["play_time"] == s["play_end"], timeout=60)
    np.testing.assert_allclose(st["q"], q[-1], atol=1e-12)
