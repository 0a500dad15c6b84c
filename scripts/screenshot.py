"""A PNG of a replay page as headless Chromium shows it (the README's screenshots).

    .venv/bin/python scripts/screenshot.py replay/replay.html shot.png [--plots] [--worst | --time S]

``--plots`` opens the plots beside the view, ``--worst`` goes to the first motion's worst instant
(the mark on the time bar), ``--time S`` to S seconds of motion time. Needs Chromium on PATH and
the test extras (playwright).
"""

from __future__ import annotations

import argparse
import shutil
import sys
from pathlib import Path


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="screenshot.py", description=__doc__.split("\n\n")[0])
    parser.add_argument("page", type=Path)
    parser.add_argument("png", type=Path)
    parser.add_argument("--plots", action="store_true", help="open the plots beside the view")
    where = parser.add_mutually_exclusive_group()
    where.add_argument("--worst", action="store_true", help="go to the worst instant")
    where.add_argument("--time", type=float, metavar="S", help="go to S seconds of motion time")
    parser.add_argument("--size", type=int, nargs=2, default=(960, 600), metavar=("W", "H"))
    args = parser.parse_args(argv)
    browser_path = shutil.which("chromium") or shutil.which("chromium-browser")
    if browser_path is None or not args.page.is_file():
        print(f"screenshot.py: {'Chromium is not on PATH' if browser_path is None else f'no page {args.page}'}",
              file=sys.stderr)
        return 2
    from playwright.sync_api import sync_playwright

    with sync_playwright() as playwright:
        browser = playwright.chromium.launch(executable_path=browser_path, args=["--no-sandbox", "--disable-gpu"])
        page = browser.new_page(viewport={"width": args.size[0], "height": args.size[1]})
        page.goto(args.page.resolve().as_uri())
        page.wait_for_function("() => window.viewer && viewer.animator && viewer.animator.actions.length > 0")
        if args.plots:
            if not page.locator("#replay-plots-button").is_visible():
                print(f"screenshot.py: {args.page} has no plots (its motions came without torques)", file=sys.stderr)
                browser.close()
                return 2
            page.click("#replay-plots-button")
        page.click("#replay-play")  # paused: a still picture
        if args.worst:
            page.locator(".replay-worst").first.click()
        elif args.time is not None:
            page.fill("#replay-slider", str(args.time))
        page.wait_for_timeout(500)
        page.screenshot(path=str(args.png))
        browser.close()
    print(f"wrote {args.png}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
