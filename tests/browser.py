"""A real headless browser for the tests: Debian's Chromium driven over its DevTools
protocol (websockets), to see what a person opening a page would see."""

from __future__ import annotations

import asyncio
import itertools
import json
import os
import re
import shutil
import signal
import subprocess
import tempfile
import threading
from pathlib import Path
from typing import Any

import pytest
import websockets

CHROMIUM = next(filter(None, map(shutil.which, ("chromium", "chromium-browser"))), None)
LISTENING = re.compile(r"DevTools listening on (ws://\S+)")
IMAGES = """Array.from(document.images).map(i => ({
    alt: i.alt, complete: i.complete, width: i.naturalWidth, height: i.naturalHeight,
    shown: i.getBoundingClientRect().width}))"""


def need_chromium() -> str:
    """Chromium, or a skip on a developer's machine without it; never in CI (`CI=true`,
    where `.ci/run` installs it from Debian's packages), where it fails."""
    if CHROMIUM is None:
        if os.environ.get("CI"):
            pytest.fail("CI needs Chromium for the page tests (.ci/run installs chromium)")
        pytest.skip("no Chromium (apt-get install chromium)")
    return CHROMIUM


class _DevTools:
    def __init__(self, ws: Any) -> None:
        self.ws, self._ids = ws, itertools.count(1)

    async def call(self, method: str, session: str | None = None, **params: Any) -> dict:
        call_id = next(self._ids)
        message = {"id": call_id, "method": method, "params": params}
        await self.ws.send(json.dumps(message | ({"sessionId": session} if session else {})))
        while True:
            reply = json.loads(await self.ws.recv())
            if reply.get("id") == call_id:
                if "error" in reply:
                    raise RuntimeError(f"{method}: {reply['error']}")
                return reply["result"]


async def _images(url: str, page: str, timeout: float) -> list[dict]:
    async with websockets.connect(url, max_size=None) as ws:
        tools = _DevTools(ws)
        target = await tools.call("Target.createTarget", url=page)
        attached = await tools.call(
            "Target.attachToTarget", targetId=target["targetId"], flatten=True
        )
        session = attached["sessionId"]
        loop = asyncio.get_running_loop()
        end = loop.time() + timeout
        loaded = f"location.href === {json.dumps(page)} && document.readyState === 'complete'"
        while True:  # the new target shows about:blank, complete, before it navigates
            state = await tools.call(
                "Runtime.evaluate", session, expression=loaded, returnByValue=True
            )
            if state["result"]["value"] is True:
                break
            if loop.time() > end:
                raise TimeoutError(f"Chromium did not load {page} within {timeout} s")
            await asyncio.sleep(0.1)
        found = await tools.call("Runtime.evaluate", session, expression=IMAGES, returnByValue=True)
        return found["result"]["value"]


def rendered_images(page: Path, timeout: float = 30.0) -> list[dict]:
    """Open `page` in headless Chromium; each <img> as loaded: alt, complete, natural
    width and height (0 when it did not decode), width shown on the page."""
    chromium = need_chromium()
    with tempfile.TemporaryDirectory(ignore_cleanup_errors=True) as profile:
        proc = subprocess.Popen(
            [
                chromium, "--headless=new", "--no-sandbox", "--disable-gpu",
                "--remote-debugging-port=0", f"--user-data-dir={profile}", "about:blank",
            ],
            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True, start_new_session=True,
        )  # fmt: skip
        try:
            for line in proc.stderr:
                if match := LISTENING.search(line):
                    break
            else:
                raise RuntimeError(f"Chromium exited ({proc.wait()}) without its DevTools")
            threading.Thread(target=proc.stderr.read, daemon=True).start()  # never blocks it
            return asyncio.run(_images(match.group(1), page.resolve().as_uri(), timeout))
        finally:  # Chromium and its renderer and GPU processes, all of its group
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait(10)
