"""Headless Chromium over the DevTools protocol: open a page, run JavaScript in it, collect its console errors,
take a screenshot. What the HDR viewer's check (``viewer-check``, tests/experiments/test_viewer.py) drives.

Chromium is Debian's package (``scripts/setup.sh`` installs it); it is started with a private profile and
``--remote-debugging-port=0``, and the port it chose is read from the profile's ``DevToolsActivePort``.
"""

from __future__ import annotations

import base64
import json
import os
import shutil
import signal
import subprocess
import tempfile
import time
import urllib.request
from pathlib import Path

BINARIES = ("chromium", "chromium-browser", "google-chrome")


class BrowserError(RuntimeError):
    """Chromium is missing, did not start, or a page failed (the message says which)."""


def find_chromium() -> str:
    """The path of a Chromium binary; :class:`BrowserError` naming the package when there is none."""
    for b in BINARIES:
        path = shutil.which(b)
        if path:
            return path
    raise BrowserError("no Chromium found (install Debian's chromium package: scripts/setup.sh does)")


class Page:
    """One headless Chromium with one page, driven over the DevTools protocol (a context manager)."""

    def __init__(self, url: str, width: int = 1200, height: int = 900, timeout: float = 30.0):
        try:
            import websocket
        except ImportError:
            raise BrowserError("the DevTools client needs websocket-client (pip install '.[test]')") from None
        self.timeout = timeout
        self._profile = tempfile.TemporaryDirectory(prefix="testbed-chromium-")
        self._proc = subprocess.Popen(
            [find_chromium(), "--headless=new", "--no-sandbox", "--disable-gpu", "--no-first-run",
             "--disable-extensions", f"--user-data-dir={self._profile.name}", "--remote-debugging-port=0",
             f"--window-size={width},{height}", "about:blank"],
            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, start_new_session=True)
        self._id = 0
        self.errors: list[str] = []
        self._ws = None
        try:  # a failed start leaves no browser and no profile behind
            page = self._page_target(self._port())
            self._ws = websocket.create_connection(page["webSocketDebuggerUrl"], timeout=timeout,
                                                   suppress_origin=True)
            for domain in ("Page", "Runtime", "Log"):
                self.call(f"{domain}.enable")
            self.call("Page.navigate", url=url)
            self._wait_loaded()
        except BaseException:
            self.close()
            raise

    def _page_target(self, port: int) -> dict:
        """The page's DevTools target, asked for until the browser answers with one."""
        end = time.monotonic() + self.timeout
        while True:
            try:
                targets = json.loads(urllib.request.urlopen(f"http://127.0.0.1:{port}/json/list",
                                                            timeout=self.timeout).read())
                pages = [t for t in targets if t.get("type") == "page"]
                if pages:
                    return pages[0]
            except OSError:
                pass
            if time.monotonic() > end:
                raise BrowserError(f"chromium's DevTools port {port} gave no page")
            time.sleep(0.05)

    def _port(self) -> int:
        """The DevTools port from the profile's ``DevToolsActivePort`` (its port line, then its path line: the
        file is complete once both are there)."""
        f = Path(self._profile.name) / "DevToolsActivePort"
        end = time.monotonic() + self.timeout
        while time.monotonic() < end:
            lines = f.read_text().splitlines() if f.is_file() else []
            if len(lines) >= 2 and lines[0].strip().isdigit() and lines[1].strip():
                return int(lines[0])
            if self._proc.poll() is not None:
                raise BrowserError(f"chromium exited with status {self._proc.returncode} before it listened")
            time.sleep(0.05)
        raise BrowserError("chromium did not open its DevTools port")

    def _event(self, msg: dict) -> None:
        m, p = msg.get("method"), msg.get("params", {})
        if m == "Runtime.exceptionThrown":
            d = p["exceptionDetails"]
            self.errors.append((d.get("exception") or {}).get("description") or d.get("text", "exception"))
        elif m == "Runtime.consoleAPICalled" and p.get("type") in ("error", "assert"):
            self.errors.append(" ".join(str(a.get("value", a.get("description", ""))) for a in p.get("args", [])))
        elif m == "Log.entryAdded" and p["entry"].get("level") == "error":
            self.errors.append(p["entry"].get("text", "log error"))
        elif m == "Page.loadEventFired":
            self._loaded = True

    def call(self, method: str, **params) -> dict:
        """Send one DevTools command and return its result (events that arrive meanwhile are recorded)."""
        self._id += 1
        self._ws.send(json.dumps({"id": self._id, "method": method, "params": params}))
        while True:
            msg = json.loads(self._ws.recv())
            if msg.get("id") == self._id:
                if "error" in msg:
                    raise BrowserError(f"{method}: {msg['error'].get('message')}")
                return msg.get("result", {})
            self._event(msg)

    def _wait_loaded(self) -> None:
        self._loaded = False
        end = time.monotonic() + self.timeout
        while not self._loaded and time.monotonic() < end:
            self.evaluate("1")  # pumps the events
            if self.evaluate("document.readyState") == "complete":
                return
            time.sleep(0.05)
        if not self._loaded:
            raise BrowserError("the page did not finish loading")

    def evaluate(self, expression: str):
        """The value of a JavaScript expression in the page (a thrown exception raises :class:`BrowserError`)."""
        r = self.call("Runtime.evaluate", expression=expression, returnByValue=True, awaitPromise=True)
        if "exceptionDetails" in r:
            d = r["exceptionDetails"]
            raise BrowserError(f"{expression}: {(d.get('exception') or {}).get('description') or d.get('text')}")
        return r["result"].get("value")

    def screenshot(self, path: Path) -> Path:
        """A PNG of the page as it is now."""
        from scene.atomic import write_via
        data = base64.b64decode(self.call("Page.captureScreenshot", format="png")["data"])
        return write_via(path, lambda p: p.write_bytes(data))

    def close(self) -> None:
        try:
            if self._ws is not None:
                self._ws.close()
        finally:
            self._stop()
            self._remove_profile()

    def _stop(self) -> None:
        """Chromium and its helpers (renderer, crash handler): its own process group, so that none outlives it and
        writes into the profile after the browser has exited."""
        def signal_group(sig):
            try:
                os.killpg(self._proc.pid, sig)
            except ProcessLookupError:
                pass
        signal_group(signal.SIGTERM)
        try:
            self._proc.wait(timeout=10)
        except subprocess.TimeoutExpired:
            signal_group(signal.SIGKILL)
            self._proc.wait()
        signal_group(signal.SIGKILL)  # helpers still exiting

    def _remove_profile(self, tries: int = 50) -> None:
        """The private profile, retried while an exiting helper still writes into it."""
        for _ in range(tries - 1):
            try:
                return self._profile.cleanup()
            except OSError:
                time.sleep(0.1)
        self._profile.cleanup()

    def __enter__(self) -> "Page":
        return self

    def __exit__(self, *exc) -> None:
        self.close()
