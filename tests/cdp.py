"""A small Chrome DevTools Protocol client for tests: headless Chromium driven over websocket.

Only what the browser test needs: start Debian's ``chromium`` headless on a free DevTools port,
open one page, send commands, and collect the events that mean something went wrong in the page
(uncaught exceptions, console errors, log entries of level error).
"""

from __future__ import annotations

import json
import os
import shutil
import signal
import subprocess
import time
import urllib.request
from pathlib import Path
from types import TracebackType
from typing import Any

import websocket

MISSING_CHROMIUM = (
    "chromium is not on PATH: run the tests with scripts/test.sh, which installs Debian's "
    "chromium package when it is missing"
)


class CDPError(RuntimeError):
    """A DevTools command answered with an error, or the browser did not answer in time."""


class Browser:
    """Headless Chromium with one page, driven over the DevTools Protocol.

    Parameters
    ----------
    user_data_dir : Path
        An empty folder for the browser profile (a pytest ``tmp_path`` subfolder).
    timeout_s : float
        Longest wait for the browser to start and for any one command or event.

    Attributes
    ----------
    events : list of dict
        Every event received so far (``{"method": ..., "params": ...}``), in order.
    """

    def __init__(self, user_data_dir: Path, timeout_s: float = 60.0) -> None:
        exe = shutil.which("chromium")
        if exe is None:
            raise RuntimeError(MISSING_CHROMIUM)
        self.timeout_s = timeout_s
        self.events: list[dict[str, Any]] = []
        self._next_id = 0
        user_data_dir.mkdir(parents=True, exist_ok=True)
        self._stderr_path = user_data_dir.parent / f"{user_data_dir.name}-stderr.txt"
        self._stderr = self._stderr_path.open("wb")
        self._proc = subprocess.Popen(
            [
                exe,
                "--headless=new",
                "--remote-debugging-port=0",
                f"--user-data-dir={user_data_dir}",
                "--no-sandbox",
                "--disable-gpu",
                "--no-first-run",
                "--no-default-browser-check",
                "--disable-extensions",
                "--disable-background-networking",
                "--disable-component-update",
                "--disable-sync",
                "--window-size=1280,1024",
                "about:blank",
            ],
            stdin=subprocess.DEVNULL,
            stdout=subprocess.DEVNULL,
            stderr=self._stderr,
            start_new_session=True,  # its own process group: close() ends zygote and renderers too
        )
        try:
            port = self._wait_port(user_data_dir / "DevToolsActivePort")
            self._ws = websocket.create_connection(
                self._page_ws_url(port), timeout=timeout_s, suppress_origin=True
            )
        except BaseException:
            self.close()
            raise

    def _wait_port(self, active_port_file: Path) -> int:
        """Read the DevTools port Chromium writes to ``DevToolsActivePort`` once it listens."""
        deadline = time.monotonic() + self.timeout_s
        while time.monotonic() < deadline:
            if self._proc.poll() is not None:
                raise CDPError(
                    f"chromium exited with status {self._proc.returncode}:\n{self.stderr()}"
                )
            if active_port_file.is_file():
                first = active_port_file.read_text().splitlines()[:1]
                if first and first[0].strip().isdigit():
                    return int(first[0])
            time.sleep(0.05)
        raise CDPError(f"chromium did not open a DevTools port in {self.timeout_s} s")

    def _page_ws_url(self, port: int) -> str:
        """The websocket URL of the first page target."""
        deadline = time.monotonic() + self.timeout_s
        while True:
            with urllib.request.urlopen(f"http://127.0.0.1:{port}/json/list", timeout=5) as r:
                targets = json.load(r)
            pages = [t for t in targets if t.get("type") == "page"]
            if pages:
                return str(pages[0]["webSocketDebuggerUrl"])
            if time.monotonic() > deadline:
                raise CDPError("chromium has no page target")
            time.sleep(0.05)

    def stderr(self) -> str:
        """What Chromium wrote to stderr so far (for failure messages)."""
        self._stderr.flush()
        return self._stderr_path.read_text(errors="replace")

    def _receive(self) -> dict[str, Any]:
        """One message from the page; events are also appended to :attr:`events`."""
        msg: dict[str, Any] = json.loads(self._ws.recv())
        if "method" in msg:
            self.events.append(msg)
        return msg

    def send(self, method: str, **params: Any) -> dict[str, Any]:
        """Send one command and wait for its result.

        Parameters
        ----------
        method : str
            The DevTools method, e.g. ``"Page.navigate"``.
        **params
            Its parameters.

        Returns
        -------
        dict
            The command's ``result``.

        Raises
        ------
        CDPError
            When the browser answers with an error.
        """
        self._next_id += 1
        cid = self._next_id
        self._ws.send(json.dumps({"id": cid, "method": method, "params": params}))
        while True:
            msg = self._receive()
            if msg.get("id") == cid:
                if "error" in msg:
                    raise CDPError(f"{method}: {msg['error']}")
                result: dict[str, Any] = msg.get("result", {})
                return result

    def wait_event(self, method: str) -> dict[str, Any]:
        """Wait for the next event ``method`` (or return one already received and not yet used).

        Parameters
        ----------
        method : str
            The event name, e.g. ``"Page.loadEventFired"``.

        Returns
        -------
        dict
            The event's ``params``.
        """
        deadline = time.monotonic() + self.timeout_s
        seen = len(self.events)
        for ev in self.events:
            if ev["method"] == method and not ev.get("_used"):
                ev["_used"] = True
                return dict(ev.get("params", {}))
        while time.monotonic() < deadline:
            msg = self._receive()
            if msg.get("method") == method:
                self.events[-1]["_used"] = True
                return dict(msg.get("params", {}))
        raise CDPError(f"no {method} within {self.timeout_s} s ({len(self.events) - seen} events)")

    def evaluate(self, expression: str) -> Any:
        """Evaluate a JavaScript expression in the page and return its value (JSON-serialisable).

        Parameters
        ----------
        expression : str
            The expression; a promise is awaited.

        Returns
        -------
        Any
            Its value.
        """
        res = self.send(
            "Runtime.evaluate", expression=expression, returnByValue=True, awaitPromise=True
        )
        if "exceptionDetails" in res:
            raise CDPError(f"{expression!r} threw: {res['exceptionDetails']}")
        return res["result"].get("value")

    def errors(self) -> list[str]:
        """Everything the page reported as an error so far: exceptions, console and log errors.

        Returns
        -------
        list of str
            One line per error, empty when there was none.
        """
        out: list[str] = []
        for ev in self.events:
            p = ev.get("params", {})
            if ev["method"] == "Runtime.exceptionThrown":
                d = p.get("exceptionDetails", {})
                desc = d.get("exception", {}).get("description") or d.get("text", "")
                out.append(f"exception: {desc} ({d.get('url', '')}:{d.get('lineNumber', '')})")
            elif ev["method"] == "Runtime.consoleAPICalled" and p.get("type") in (
                "error",
                "assert",
            ):
                args = " ".join(
                    str(a.get("value", a.get("description", ""))) for a in p.get("args", [])
                )
                out.append(f"console.{p['type']}: {args}")
            elif ev["method"] == "Log.entryAdded" and p.get("entry", {}).get("level") == "error":
                e = p["entry"]
                out.append(f"log ({e.get('source')}): {e.get('text')} {e.get('url', '')}")
        return out

    def close(self) -> None:
        """Close the connection and end the browser process (only the one this object started)."""
        ws = getattr(self, "_ws", None)
        if ws is not None:
            try:
                ws.close()
            except Exception:
                pass
        for sig in (signal.SIGTERM, signal.SIGKILL):
            try:
                os.killpg(self._proc.pid, sig)  # the group this object started, by its id
            except ProcessLookupError:
                break
            try:
                self._proc.wait(timeout=10)
                break
            except subprocess.TimeoutExpired:
                continue
        self._stderr.close()

    def __enter__(self) -> Browser:
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        self.close()
