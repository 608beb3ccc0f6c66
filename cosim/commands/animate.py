"""`cosim animate NAME ...`: the animation page of each run (results/<name>/<name>.html,
written from the CSV when missing), its path printed and, where there is a screen, opened in
the browser (`--no-open`: printed only)."""
from __future__ import annotations

import os
import sys


def add_arguments(ap) -> None:
    ap.add_argument("names", nargs="+", help="scenario name (its results/<name>/) or a "
                                             "results folder")
    ap.add_argument("--out", default=None,
                    help="results folder (default: the workspace's results/)")
    ap.add_argument("--no-open", action="store_true", help="print the page's path only")


def _has_screen() -> bool:
    return sys.platform in ("darwin", "win32") or bool(
        os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY"))


def run(args) -> int:
    from ..animation import AnimationError, animate
    rc = 0
    for name in args.names:
        try:
            page = animate(name, args.out)
        except AnimationError as e:
            print(f"cosim animate: {e}", file=sys.stderr)
            rc = 2
            continue
        print(page)
        if not args.no_open and _has_screen():
            import webbrowser
            webbrowser.open(page.resolve().as_uri())
    return rc
