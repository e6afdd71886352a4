"""Screenshot an .rrd in the Rerun web viewer, in headless Chromium (used by tools/rerun-screenshot).

Serves the recording with ``rerun --serve-web`` (the rerun-sdk of the environment, so the viewer
matches the SDK that wrote the file) on 127.0.0.1, opens the viewer in headless Chromium, waits for
the WASM app to load and draw the recording, and saves PNGs through the DevTools protocol over
``--remote-debugging-pipe`` (no extra Python package). ``chromium --headless --screenshot`` alone
catches the "Loading" page.

    tools/rerun-screenshot RUN.rrd OUT.png [--width 1920] [--height 1200] [--wait-s 50] [--time-s T]

Exit status 2 with one line if Chromium or the rerun CLI is missing or an argument is wrong.
"""

from __future__ import annotations

import argparse
import functools
import http.server
import base64
import json
import os
import re
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import threading
import time
import urllib.parse
from pathlib import Path


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _wait_port(port: int, timeout_s: float) -> None:
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        with socket.socket() as s:
            if s.connect_ex(("127.0.0.1", port)) == 0:
                return
        time.sleep(0.2)
    raise TimeoutError(f"port {port} did not open in {timeout_s:.0f} s")


class DevTools:
    """A minimal Chrome DevTools protocol client over ``--remote-debugging-pipe`` (fds 3 and 4)."""

    def __init__(self, chromium: str, width: int, height: int, profile: str) -> None:
        to_chrome_r, self._to_chrome = os.pipe()
        self._from_chrome, from_chrome_w = os.pipe()
        # the child sees to_chrome_r as fd 3 and from_chrome_w as fd 4 (copied out of the way first, so
        # that neither overwrites the other; subprocess closes every fd but 3 and 4 after this hook)
        def _fds() -> None:
            r, w = os.dup(to_chrome_r), os.dup(from_chrome_w)
            os.dup2(r, 3)
            os.dup2(w, 4)

        args = [chromium, "--headless=new", "--remote-debugging-pipe", "--no-sandbox", "--disable-gpu-sandbox",
                "--use-angle=swiftshader", "--enable-unsafe-swiftshader", "--ignore-gpu-blocklist",
                f"--window-size={width},{height}", f"--user-data-dir={profile}", "--no-first-run",
                "--hide-scrollbars", "about:blank"]
        self.proc = subprocess.Popen(args, preexec_fn=_fds, pass_fds=(3, 4), start_new_session=True,
                                     stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        os.close(to_chrome_r)
        os.close(from_chrome_w)
        self._next = 0
        self.session: str | None = None
        self.console: list[str] = []
        self._replies: dict[int, dict] = {}
        self._closed = False
        self._cond = threading.Condition()
        threading.Thread(target=self._read, daemon=True).start()

    def _read(self) -> None:
        """Reader thread: drain the pipe (a full pipe would stall Chromium), keep replies and console lines."""
        buf = b""
        while True:
            try:
                chunk = os.read(self._from_chrome, 1 << 20)
            except OSError:
                chunk = b""
            if not chunk:
                with self._cond:
                    self._closed = True
                    self._cond.notify_all()
                return
            buf += chunk
            while b"\0" in buf:
                raw, buf = buf.split(b"\0", 1)
                msg = json.loads(raw)
                with self._cond:
                    if "id" in msg:
                        self._replies[msg["id"]] = msg
                    elif msg.get("method") in ("Runtime.consoleAPICalled", "Log.entryAdded"):
                        params = msg.get("params", {})
                        args = params.get("args") or [params.get("entry", {})]
                        self.console.append(str(args[0].get("value", args[0].get("text", "")))[:300])
                    self._cond.notify_all()

    def call(self, method: str, params: dict | None = None, *, session: bool = True, timeout_s: float = 60.0) -> dict:
        with self._cond:
            self._next += 1
            key = self._next
        msg = {"id": key, "method": method, "params": params or {}}
        if session and self.session:
            msg["sessionId"] = self.session
        os.write(self._to_chrome, json.dumps(msg).encode() + b"\0")
        deadline = time.monotonic() + timeout_s
        with self._cond:
            while key not in self._replies:
                left = deadline - time.monotonic()
                if self._closed:
                    raise RuntimeError("chromium closed the DevTools pipe")
                if left <= 0:
                    raise TimeoutError(f"{method}: no reply in {timeout_s:.0f} s")
                self._cond.wait(min(left, 1.0))
            reply = self._replies.pop(key)
        if "error" in reply:
            raise RuntimeError(f"{method}: {reply['error']}")
        return reply.get("result", {})

    def wait_console(self, text: str, timeout_s: float) -> bool:
        """Wait until a console line contains ``text``; False on timeout."""
        deadline = time.monotonic() + timeout_s
        with self._cond:
            while not any(text in line for line in self.console):
                left = deadline - time.monotonic()
                if left <= 0 or self._closed:
                    return False
                self._cond.wait(min(left, 1.0))
        return True

    def open(self, url: str, width: int, height: int) -> None:
        target = self.call("Target.createTarget", {"url": "about:blank"}, session=False)["targetId"]
        self.session = self.call("Target.attachToTarget", {"targetId": target, "flatten": True},
                                 session=False)["sessionId"]
        self.call("Emulation.setDeviceMetricsOverride", {"width": width, "height": height, "deviceScaleFactor": 1,
                                                         "mobile": False})
        self.call("Page.enable")
        self.call("Runtime.enable")
        self.call("Log.enable")
        self.call("Page.navigate", {"url": url})

    def screenshot(self) -> bytes:
        return base64.b64decode(self.call("Page.captureScreenshot", {"format": "png"}, timeout_s=300.0)["data"])

    def settled_screenshot(self, min_bytes: int, draw_s: float, timeout_s: float) -> bytes:
        """Screenshots every ``draw_s`` until three in a row are the same size (within 0.5 %) and at least
        ``min_bytes`` (the start and "Loading data source" pages compress to far less); the last one.
        A file still streaming in changes the plots (and the PNG's size) from one screenshot to the next."""
        sizes = [len(self.screenshot())]
        shot = b""
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            time.sleep(draw_s)
            shot = self.screenshot()
            sizes.append(len(shot))
            last3 = sizes[-3:]
            if len(last3) == 3 and min(last3) >= min_bytes and max(last3) - min(last3) <= 0.005 * max(last3):
                return shot
        return shot

    def close(self) -> None:
        try:
            self.call("Browser.close", session=False, timeout_s=10)
        except (RuntimeError, TimeoutError, OSError):
            pass
        try:
            self.proc.wait(timeout=10)
        except subprocess.TimeoutExpired:
            pass
        try:   # the browser's helper processes share its process group
            os.killpg(self.proc.pid, signal.SIGKILL)
        except ProcessLookupError:
            pass


class _CorsHandler(http.server.SimpleHTTPRequestHandler):
    def end_headers(self) -> None:
        self.send_header("Access-Control-Allow-Origin", "*")
        super().end_headers()

    def log_message(self, *args) -> None:  # quiet
        pass


def _serve_file(path: Path) -> tuple[http.server.ThreadingHTTPServer, str]:
    """Serve ``path``'s directory on 127.0.0.1 (with CORS, for the viewer's origin); return the file's URL."""
    handler = functools.partial(_CorsHandler, directory=str(path.parent))
    server = http.server.ThreadingHTTPServer(("127.0.0.1", 0), handler)
    threading.Thread(target=server.serve_forever, daemon=True).start()
    return server, f"http://127.0.0.1:{server.server_address[1]}/{urllib.parse.quote(path.name)}"


def _viewer_url(log, web_port: int, grpc_port: int) -> str:
    """The URL the server prints ("connect at http://...?url=..."), else the same built by hand."""
    log.seek(0)
    text = re.sub(r"\x1b\[[0-9;]*m", "", log.read().decode(errors="replace"))
    found = re.search(r"connect at (http://\S+)", text)
    if found:   # the server binds 127.0.0.1 only; "localhost" may resolve to ::1 first
        return found.group(1).replace("localhost", "127.0.0.1")
    proxy = f"rerun+http://127.0.0.1:{grpc_port}/proxy"
    return f"http://127.0.0.1:{web_port}?url={urllib.parse.quote(proxy, safe='')}"


def _fail(msg: str) -> None:
    print(f"rerun-screenshot: {msg}", file=sys.stderr)
    sys.exit(2)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("rrd", type=Path)
    ap.add_argument("png", type=Path)
    ap.add_argument("--width", type=int, default=1920)
    ap.add_argument("--height", type=int, default=1200)
    ap.add_argument("--wait-s", type=float, default=50.0, help="time for the WASM viewer to load and draw [s]")
    ap.add_argument("--draw-s", type=float, default=30.0,
                    help="interval of the screenshots taken until the view stops changing [s]")
    ap.add_argument("--via", choices=("http", "grpc"), default="http",
                    help="http: the viewer loads the file over HTTP; grpc: from rerun --serve-web FILE's proxy")
    ap.add_argument("--time-s", type=float, default=None,
                    help="put the time cursor at this sim time [s] (e.g. an impact; --via http only)")
    ap.add_argument("--chromium", default=os.environ.get("CHROMIUM", ""))
    ap.add_argument("--console", action="store_true", help="print the viewer URL and the browser console")
    args = ap.parse_args(argv)
    if not args.rrd.is_file():
        _fail(f"rrd={str(args.rrd)!r}: no such file")
    for name, v in (("--width", args.width), ("--height", args.height)):
        if not 200 <= v <= 8000:
            _fail(f"{name}={v}: must be in [200, 8000]")
    for name, v in (("--wait-s", args.wait_s), ("--draw-s", args.draw_s)):
        if not 1.0 <= v <= 600.0:
            _fail(f"{name}={v:g}: must be in [1, 600]")
    chromium = args.chromium or shutil.which("chromium") or shutil.which("chromium-browser") \
        or shutil.which("google-chrome")
    if not chromium:
        _fail("chromium not found (Debian/Ubuntu: apt-get install chromium; or set CHROMIUM=/path/to/chrome)")
    rerun = shutil.which("rerun", path=os.path.dirname(sys.executable)) or shutil.which("rerun")
    if not rerun:
        _fail("rerun CLI not found (pip install rerun-sdk==0.41.0)")
    web_port, grpc_port = _free_port(), _free_port()
    env = dict(os.environ, RERUN_ANALYTICS="0")
    log = tempfile.TemporaryFile()
    files = None
    cmd = [rerun, "--serve-web", "--bind", "127.0.0.1", "--web-viewer-port", str(web_port), "--port", str(grpc_port)]
    if args.via == "grpc":
        cmd.append(str(args.rrd))
    # own process group: the `rerun` entry point is a Python wrapper around the viewer binary
    server = subprocess.Popen(cmd, env=env, stdout=log, stderr=subprocess.STDOUT, start_new_session=True)
    browser = None
    try:
        _wait_port(web_port, 60.0)
        _wait_port(grpc_port, 60.0)
        if args.via == "grpc":
            url = _viewer_url(log, web_port, grpc_port)
        else:
            files, file_url = _serve_file(args.rrd.resolve())
            if args.time_s is not None:   # the viewer's URL fragment: time cursor on sim_time
                file_url += f"#when=sim_time@{args.time_s:g}s"
            url = f"http://127.0.0.1:{web_port}/?url={urllib.parse.quote(file_url, safe='')}"
        with tempfile.TemporaryDirectory(prefix="rerun-screenshot-", ignore_cleanup_errors=True) as profile:
            browser = DevTools(chromium, args.width, args.height, profile)
            browser.open(url, args.width, args.height)
            time.sleep(args.wait_s)
            # on a loaded machine the WASM app can take minutes: wait until it runs, then until the view
            # stops changing
            browser.wait_console("Streaming messages from gRPC" if args.via == "grpc" else "Wasm loaded", 600.0)
            # a drawn recording (plots, text) is a far bigger PNG than the start and loading pages (< 30 kB)
            min_bytes = int(90_000 * args.width * args.height / (1920 * 1200))
            png = browser.settled_screenshot(min_bytes, args.draw_s, 900.0)
            args.png.parent.mkdir(parents=True, exist_ok=True)
            args.png.write_bytes(png)
            if args.console:
                print(f"viewer url: {url}", file=sys.stderr)
                print("\n".join(browser.console), file=sys.stderr)
            browser.close()
            browser = None
    finally:
        if browser is not None:
            browser.close()
        if files is not None:
            files.shutdown()
        os.killpg(server.pid, signal.SIGTERM)
        try:
            server.wait(timeout=10)
        except subprocess.TimeoutExpired:
            os.killpg(server.pid, signal.SIGKILL)
    print(f"rerun-screenshot: {args.png} ({args.width}x{args.height}) from {args.rrd}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
