"""Screenshot a recording as a person sees it: the rerun web viewer in headless Chromium.

    python -m tether_gym.screenshot episode.rrd --out docs/figures/replay.png

Serves ``FILE.rrd`` with the rerun web viewer (``rerun --serve-web``, which ships in the
rerun-sdk wheel), opens it in headless Chromium with software WebGL (SwiftShader) at
1600 x 1000 through Playwright, waits for the viewer to load and lays the cursor at the end of
the episode (the recording's blueprint chooses the timeline), then saves a PNG.
Needs Chromium (Debian: ``apt-get install chromium``) and ``pip install playwright`` (its own
browser download is not needed: ``--chromium`` names the executable).  Used to check the
replay layout after each change; the README shows one such screenshot.
"""

from __future__ import annotations

import argparse
import os
import shutil
import signal
import socket
import subprocess
import sys
import time
from collections.abc import Sequence
from pathlib import Path

#: the Chromium flags that render WebGL without a GPU, and keep it off the closed network
CHROMIUM_ARGS = ["--no-sandbox", "--use-gl=angle", "--use-angle=swiftshader",
                 "--enable-unsafe-swiftshader", "--ignore-gpu-blocklist",
                 "--disable-background-networking", "--disable-component-update",
                 "--disable-sync", "--no-first-run"]


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _wait_for_port(port: int, timeout: float) -> None:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        with socket.socket() as s:
            if s.connect_ex(("127.0.0.1", port)) == 0:
                return
        time.sleep(0.2)
    raise TimeoutError(f"the rerun web viewer did not listen on port {port} within {timeout} s")


def screenshot(rrd: str | os.PathLike, out: str | os.PathLike, *, width: int = 1600,
               height: int = 1000, wait_s: float = 25.0, chromium: str | None = None,
               end_of_episode: bool = True) -> Path:
    """Serve ``rrd``, screenshot the web viewer after ``wait_s`` seconds, write ``out``."""
    from playwright.sync_api import sync_playwright

    rrd, out = Path(rrd).resolve(), Path(out)
    if not rrd.is_file():
        raise FileNotFoundError(f"no recording at {rrd}")
    chromium = chromium or shutil.which("chromium") or shutil.which("chromium-browser")
    if chromium is None:
        raise FileNotFoundError("no chromium on PATH (apt-get install chromium, or --chromium)")
    rerun = shutil.which("rerun")
    if rerun is None:
        raise FileNotFoundError("no `rerun` command on PATH (pip install rerun-sdk)")
    web, grpc = _free_port(), _free_port()
    server = subprocess.Popen([rerun, "--serve-web", "--web-viewer-port", str(web), "--port",
                               str(grpc), str(rrd)], stdout=subprocess.DEVNULL,
                              stderr=subprocess.DEVNULL, start_new_session=True)
    try:
        _wait_for_port(web, 60.0)
        _wait_for_port(grpc, 60.0)
        url = (f"http://127.0.0.1:{web}?url=rerun%2Bhttp%3A%2F%2F127.0.0.1%3A{grpc}"
               "%2Fproxy&renderer=webgl")
        with sync_playwright() as p:
            browser = p.chromium.launch(executable_path=chromium, headless=True,
                                        args=CHROMIUM_ARGS)
            page = browser.new_page(viewport={"width": width, "height": height})
            page.goto(url)
            page.wait_for_timeout(wait_s * 1000.0)
            if end_of_episode:  # the viewer's End key: the time cursor to the last sample
                page.mouse.click(width * 0.7, height * 0.5)
                page.keyboard.press("End")
                page.wait_for_timeout(3000)
            out.parent.mkdir(parents=True, exist_ok=True)
            tmp = out.with_name(f".{out.name}.tmp.png")
            page.screenshot(path=str(tmp))
            os.replace(tmp, out)
            browser.close()
    finally:
        os.killpg(server.pid, signal.SIGTERM)  # the wrapper and the viewer binary it started
        server.wait(timeout=30)
    return out


def main(argv: Sequence[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m tether_gym.screenshot",
                                description=__doc__.split("\n\n")[0])
    p.add_argument("rrd", help="the recording (.rrd)")
    p.add_argument("--out", default="replay.png", help="the PNG to write (default replay.png)")
    p.add_argument("--width", type=int, default=1600)
    p.add_argument("--height", type=int, default=1000)
    p.add_argument("--wait", type=float, default=25.0,
                   help="seconds for the viewer to load before the screenshot (default 25)")
    p.add_argument("--chromium", default=None, help="the Chromium executable (default: PATH)")
    p.add_argument("--at-start", action="store_true",
                   help="leave the time cursor where the viewer puts it")
    args = p.parse_args(argv)
    try:
        path = screenshot(args.rrd, args.out, width=args.width, height=args.height,
                          wait_s=args.wait, chromium=args.chromium,
                          end_of_episode=not args.at_start)
    except (FileNotFoundError, TimeoutError, ImportError) as exc:
        print(f"screenshot: error: {exc}", file=sys.stderr)
        return 2
    print(path)
    return 0


if __name__ == "__main__":
    sys.exit(main())
