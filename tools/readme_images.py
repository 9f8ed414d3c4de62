"""Regenerates the README's pictures from the main job's output folder.

    python tools/readme_images.py OUT_DIR DOCS_DIR      (or: make readme-images)

Copies OUT_DIR/figure.png to DOCS_DIR/figure.png and screenshots OUT_DIR/replay.html
in Debian's headless Chromium (Playwright with the system executable, no browser
download) at the middle of the animation into DOCS_DIR/replay.png.
"""

import shutil
import sys
from pathlib import Path

CHROMIUM = "/usr/bin/chromium"
ARGS = [
    "--no-sandbox",
    "--disable-gpu",
    "--enable-unsafe-swiftshader",
    "--use-angle=swiftshader",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--no-first-run",
]


def main(out_dir: str, docs_dir: str) -> None:
    from playwright.sync_api import sync_playwright

    out, docs = Path(out_dir), Path(docs_dir)
    docs.mkdir(parents=True, exist_ok=True)
    shutil.copy(out / "figure.png", docs / "figure.png")
    with sync_playwright() as p:
        browser = p.chromium.launch(executable_path=CHROMIUM, headless=True, args=ARGS)
        page = browser.new_page(viewport={"width": 1000, "height": 700})
        page.goto((out / "replay.html").resolve().as_uri())
        page.wait_for_function(
            "() => typeof viewer !== 'undefined' && "
            "viewer.animator && viewer.animator.actions.length > 0",
            timeout=60_000,
        )
        page.evaluate(
            "() => { viewer.animator.pause(); viewer.animator.seek(0.15); viewer.render(); }"
        )
        page.screenshot(path=str(docs / "replay.png"))
        browser.close()
    print(f"wrote {docs / 'figure.png'} and {docs / 'replay.png'}")


if __name__ == "__main__":
    main(*sys.argv[1:3])
