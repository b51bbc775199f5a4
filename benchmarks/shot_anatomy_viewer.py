"""Screenshot of the viewer on abdomen_demo (organs from a label map and an STL) for docs/anatomy.md.

Run from the repository root (needs the viewer extra, Playwright and Debian's chromium)::

    python benchmarks/shot_anatomy_viewer.py        # writes docs/img/anatomy_viewer.png

The viewer serves 127.0.0.1 on a free port; Chromium renders it headless with SwiftShader WebGL.
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np

from snakeik.viewer.app import ViewerApp
from snakeik.viewer.results import load_input
from snakeik.viewer.session import ViewerSession

OUT = Path(__file__).resolve().parents[1] / "docs" / "img" / "anatomy_viewer.png"
CHROMIUM = os.environ.get("SNAKEIK_CHROMIUM", "/usr/bin/chromium")
ARGS = ["--use-gl=angle", "--use-angle=swiftshader", "--enable-unsafe-swiftshader", "--no-sandbox"]


def main() -> None:
    from playwright.sync_api import sync_playwright

    session = ViewerSession.from_input(load_input("abdomen_demo"))
    with ViewerApp(session, port=0) as app:
        app.submit("q", (np.array([0.4, -0.6, 0.9, 0.5]), None))
        assert app.wait_idle()
        with sync_playwright() as p:
            browser = p.chromium.launch(executable_path=CHROMIUM, args=ARGS)
            page = browser.new_page(viewport={"width": 1280, "height": 800})
            page.goto(app.url)
            page.locator("canvas").first.wait_for(timeout=60000)
            page.wait_for_timeout(4000)  # the meshes and the first frames
            OUT.parent.mkdir(parents=True, exist_ok=True)
            page.screenshot(path=str(OUT))
            browser.close()
    print(OUT)


if __name__ == "__main__":
    main()
