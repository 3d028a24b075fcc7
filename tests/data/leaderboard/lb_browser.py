"""A tiny headless-Chromium driver over the DevTools protocol (no Selenium, no new deps).

Used by ``tests/test_leaderboard_browser.py``: start Chromium with
``--remote-debugging-port=0``, read the port it picked from
``DevToolsActivePort``, attach to its page over a websocket (``websockets``),
then navigate, evaluate JavaScript and capture screenshots.
"""

from __future__ import annotations

import base64
import json
import shutil
import subprocess
import time
import urllib.request
from pathlib import Path
from typing import Any

from websockets.sync.client import connect

CHROMIUM = "/usr/bin/chromium"

FLAGS = [
    "--headless",
    "--no-sandbox",
    "--disable-gpu",
    "--disable-quic",
    "--no-first-run",
    "--no-default-browser-check",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--disable-extensions",
    "--disable-dev-shm-usage",
    "--hide-scrollbars",
    "--mute-audio",
]


def available() -> bool:
    """Whether the Debian ``chromium`` binary is installed."""
    return Path(CHROMIUM).is_file() and shutil.which(CHROMIUM) is not None


def dump_dom(url: str, profile: Path, timeout: float = 60.0) -> str:
    """The DOM after load (scripts run) via ``--dump-dom``."""
    out = subprocess.run(
        [CHROMIUM, *FLAGS, f"--user-data-dir={profile}", "--dump-dom", url],
        capture_output=True,
        text=True,
        timeout=timeout,
        check=True,
    )
    return out.stdout


class Browser:
    """One headless Chromium with one page, driven over DevTools.

    Args:
        profile: An empty directory for the user profile.
        width: Viewport width in CSS pixels.
        height: Viewport height in CSS pixels.
    """

    def __init__(self, profile: Path, width: int = 1280, height: int = 900) -> None:
        self.profile = profile
        self.proc = subprocess.Popen(
            [
                CHROMIUM,
                *FLAGS,
                f"--user-data-dir={profile}",
                "--remote-debugging-port=0",
                f"--window-size={width},{height}",
                "about:blank",
            ],
            stdout=subprocess.DEVNULL,
            stderr=subprocess.DEVNULL,
        )
        self._id = 0
        try:
            port = self._wait_port(timeout=60.0)
            with urllib.request.urlopen(f"http://127.0.0.1:{port}/json/list", timeout=10) as r:
                targets = json.load(r)
            page = next(t for t in targets if t.get("type") == "page")
            # Entered as a context manager (websockets >= 17.1 warns otherwise);
            # close() below ends it.
            self.ws = connect(
                page["webSocketDebuggerUrl"], max_size=64 * 2**20, open_timeout=30
            ).__enter__()
        except BaseException:
            self.close()
            raise

    def _wait_port(self, timeout: float) -> int:
        marker = self.profile / "DevToolsActivePort"
        end = time.monotonic() + timeout
        while time.monotonic() < end:
            if self.proc.poll() is not None:
                raise RuntimeError(f"chromium exited with code {self.proc.returncode}")
            if marker.is_file():
                text = marker.read_text().split()
                if text:
                    return int(text[0])
            time.sleep(0.05)
        raise TimeoutError("chromium did not open its DevTools port")

    def send(self, method: str, timeout: float = 30.0, **params: Any) -> dict[str, Any]:
        """Call a DevTools method and return its ``result`` (events are skipped)."""
        self._id += 1
        call_id = self._id
        self.ws.send(json.dumps({"id": call_id, "method": method, "params": params}))
        end = time.monotonic() + timeout
        while True:
            message = json.loads(self.ws.recv(timeout=max(0.1, end - time.monotonic())))
            if message.get("id") == call_id:
                if "error" in message:
                    raise RuntimeError(f"{method}: {message['error']}")
                return message.get("result", {})

    def open(self, url: str, timeout: float = 30.0) -> None:
        """Navigate and wait until the page's script has run (``html[data-ready]``)."""
        self.send("Page.enable")
        self.send("Page.navigate", url=url)
        end = time.monotonic() + timeout
        while time.monotonic() < end:
            probe = (
                "location.href !== 'about:blank' && document.readyState === 'complete' && "
                "!!document.documentElement && "
                "document.documentElement.getAttribute('data-ready') === '1'"
            )
            if self.eval(probe):
                return
            time.sleep(0.05)
        raise TimeoutError(f"{url} did not finish loading")

    def eval(self, expression: str) -> Any:
        """Evaluate JavaScript in the page and return its JSON value."""
        result = self.send("Runtime.evaluate", expression=expression, returnByValue=True)
        if "exceptionDetails" in result:
            raise RuntimeError(f"JS error: {result['exceptionDetails']}")
        return result["result"].get("value")

    def screenshot(self, path: Path) -> Path:
        """Save a full-page PNG screenshot."""
        data = self.send("Page.captureScreenshot", format="png", captureBeyondViewport=True)
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_bytes(base64.b64decode(data["data"]))
        return path

    def close(self) -> None:
        """Close the socket and end the Chromium process this object started."""
        ws = getattr(self, "ws", None)
        if ws is not None:
            ws.close()
        if self.proc.poll() is None:
            self.proc.terminate()
            try:
                self.proc.wait(timeout=10)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait(timeout=10)

    def __enter__(self) -> Browser:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
