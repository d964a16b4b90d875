"""A person teaches through the MuJoCo viewer: the demo's `--teacher keyboard --viewer` graph
on a virtual screen (Xvfb), keys typed into the viewer window with xdotool.

Skipped on a developer's machine without Xvfb or xdotool; never in CI (`CI=true`, where
`.ci/run` installs both from Debian's packages), where their absence fails the test.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import time
from collections.abc import Iterator
from pathlib import Path

import pytest

from taspl_msgs.msg import Correction
from tests.rosgraph import RosGraph

pytestmark = [
    pytest.mark.graph,
    pytest.mark.skipif(
        not (shutil.which("Xvfb") and shutil.which("xdotool")) and not os.environ.get("CI"),
        reason="a virtual screen needs Xvfb and xdotool: apt-get install xvfb xdotool",
    ),
]

TAPS = 12
"""Taps of the "more x" key (right arrow), one per 0.25 s: longer than the keyboard
teacher's release time, so each is one press, and slower than the car's 5 Hz ticks."""


@pytest.fixture
def display() -> Iterator[str]:
    """A private X display on Xvfb."""
    number = next(n for n in range(140, 200) if not Path(f"/tmp/.X{n}-lock").exists())
    server = subprocess.Popen(
        ["Xvfb", f":{number}", "-screen", "0", "1280x800x24", "-nolisten", "tcp"],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )
    try:
        deadline = time.monotonic() + 20
        while not Path(f"/tmp/.X11-unix/X{number}").exists():
            assert server.poll() is None and time.monotonic() < deadline, "Xvfb did not start"
            time.sleep(0.1)
        yield f":{number}"
    finally:
        server.terminate()
        server.wait(10)


def xdotool(display: str, *args: str) -> str:
    env = {**os.environ, "DISPLAY": display}
    done = subprocess.run(["xdotool", *args], env=env, capture_output=True, text=True, timeout=20)
    return done.stdout


def viewer_window(display: str, timeout: float = 90.0) -> str:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        found = xdotool(display, "search", "--name", "MuJoCo").split()
        if found:
            return found[0]
        time.sleep(0.5)
    raise AssertionError(f"no MuJoCo viewer window on {display} within {timeout} s")


def test_keys_typed_in_the_viewer_teach_the_learner(
    graph: RosGraph, display: str, tmp_path: Path
) -> None:
    with graph.subscription(Correction, "/taspl/correction_applied") as applied:
        bringup = graph.spawn(
            [
                "bringup",
                *("--task", "car_balance", "--teacher", "keyboard", "--viewer", "true"),
                *("--lockstep", "false", "--explore-steps", "0", "--mode", "teach"),
                *("--checkpoint-dir", str(tmp_path / "models")),
            ],
            name="bringup",
            DISPLAY=display,
            LIBGL_ALWAYS_SOFTWARE="1",
        )
        window = viewer_window(display)
        bringup.wait_for_log("learner ready", timeout=60)
        xdotool(display, "windowfocus", "--sync", window)
        for _ in range(TAPS):
            xdotool(display, "key", "Right")
            time.sleep(0.25)
        time.sleep(1.0)
        assert bringup.alive(), bringup.log()[-4000:]
        assert bringup.stop(timeout=30) == 0, bringup.log()[-4000:]
    assert applied, f"no correction applied:\n{bringup.log()[-4000:]}"
    assert {c.source for c in applied} == {"keyboard"}
    # Right is "more x": every applied correction raises x and leaves xdot alone.
    assert all(list(c.h) == [1, 0] for c in applied), [list(c.h) for c in applied]
    assert len(applied) <= TAPS
    assert (tmp_path / "models" / "policy.pt").exists()  # Ctrl-C saved the models
