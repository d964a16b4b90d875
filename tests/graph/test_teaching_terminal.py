"""A person teaches from a terminal: `bringup --teacher keyboard --lockstep false` in tmux.

tmux is the terminal: keys go in with `send-keys`, and `capture-pane` reads the screen as a
person sees it (not the byte stream), so the status line's place, the echo and the help are
checked where they are drawn. Skipped without tmux on a developer's machine; never in CI
(`CI=true`, where `.ci/run` installs it from Debian's packages).
"""

from __future__ import annotations

import os
import shutil
import subprocess
import time
from pathlib import Path

import pytest

from taspl_msgs.msg import LearnerStatus
from tests.rosgraph import RosGraph

pytestmark = [
    pytest.mark.graph,
    pytest.mark.skipif(
        not shutil.which("tmux") and not os.environ.get("CI"),
        reason="the terminal test needs tmux: apt-get install tmux",
    ),
]

ROWS, COLS = 40, 140
SESSION_KEY_DEBOUNCE_S = 0.8
"""Longer than the keyboard's session_key_debounce_s (0.7): two presses of one key."""
CAR_PERIOD_S = 0.2
"""The car's control period (5 Hz): a key lands on the next state, at most this far away."""


class Tmux:
    """One tmux server on a private socket, one pane running `command` with `env`."""

    def __init__(self, workdir: Path, env: dict[str, str], command: str) -> None:
        self.socket = str(workdir / "tmux.sock")
        self.env = env
        self.run("new-session", "-d", "-s", "teach", "-x", str(COLS), "-y", str(ROWS), command)
        self.run("set-option", "-t", "teach", "remain-on-exit", "on")

    def run(self, *args: str) -> str:
        done = subprocess.run(
            ["tmux", "-S", self.socket, *args],
            env=self.env,
            capture_output=True,
            text=True,
            timeout=20,
            check=True,
        )
        return done.stdout

    def screen(self) -> list[str]:
        """The pane's rows as a person sees them now."""
        return self.run("capture-pane", "-p", "-t", "teach").split("\n")[:ROWS]

    def bottom(self) -> str:
        return self.screen()[-1]

    def keys(self, *keys: str) -> None:
        self.run("send-keys", "-t", "teach", *keys)

    def scroll_region(self) -> tuple[int, int]:
        out = self.run(
            "display", "-p", "-t", "teach", "#{scroll_region_upper} #{scroll_region_lower}"
        )
        upper, lower = out.split()
        return int(upper), int(lower)

    def wait_bottom(self, text: str, timeout: float = 30.0) -> float:
        """Seconds until the bottom row shows `text`."""
        start = time.monotonic()
        while time.monotonic() - start < timeout:
            if text in self.bottom():
                return time.monotonic() - start
            time.sleep(0.005)
        raise AssertionError(
            f"no {text!r} on the status line within {timeout} s:\n" + "\n".join(self.screen())
        )

    def close(self) -> None:
        subprocess.run(["tmux", "-S", self.socket, "kill-server"], env=self.env, timeout=20)


def newest(statuses: list[LearnerStatus], since: int) -> LearnerStatus | None:
    return statuses[-1] if len(statuses) > since else None


def test_a_person_sees_each_correction_land_and_steers_the_session(
    graph: RosGraph, tmp_path: Path
) -> None:
    models = tmp_path / "models"
    command = (
        "bringup --task car_balance --teacher keyboard --lockstep false --explore-steps 0 "
        f"--mode teach --checkpoint-dir {models}"
    )
    with graph.subscription(LearnerStatus, "/taspl/status") as statuses:
        tmux = Tmux(tmp_path, {**graph.env, "TERM": "xterm-256color"}, command)
        try:
            tmux.wait_bottom("episode 0  teach  step", timeout=90)
            deadline = time.monotonic() + 20  # the help with the task's dims, at its first state
            while not any("x [m]:" in row for row in tmux.screen()):
                assert time.monotonic() < deadline, "\n".join(tmux.screen())
                time.sleep(0.1)
            screen = tmux.screen()
            # The help, once the state named the dims: the car's two observed dims, with units.
            help_at = max(i for i, row in enumerate(screen) if "TaSPL keyboard teacher" in row)
            shown = "\n".join(screen[help_at:])
            assert "x [m]:  more right/d" in shown and "xdot [m/s]:  more up/w" in shown
            assert "dim 2" not in "\n".join(screen) and "pageup" not in "\n".join(screen)
            assert "p:  pause / resume the learner" in shown
            # The status line lives on the bottom row, outside the scrolling region.
            assert tmux.scroll_region() == (0, ROWS - 2)
            step = int(tmux.bottom().split("step ")[1].split()[0])
            time.sleep(3 * CAR_PERIOD_S)
            assert int(tmux.bottom().split("step ")[1].split()[0]) > step  # redrawn in place

            # A tap of the right arrow: echoed on the status line as it goes out with the next
            # state, then ticked once the learner applied it (real time: the state after).
            tmux.keys("Right")
            start = time.monotonic()
            sent = tmux.wait_bottom("| x: more", timeout=5)
            tmux.wait_bottom("| x: more ✓", timeout=5)
            applied = time.monotonic() - start
            print(f"key -> echo {sent * 1000:.0f} ms, -> applied {applied * 1000:.0f} ms")
            assert sent <= CAR_PERIOD_S + 0.15, sent  # slack: the screen is polled, not pushed
            assert applied <= 2 * CAR_PERIOD_S + 0.2, applied
            tmux.keys("Up")
            tmux.wait_bottom("| xdot: more", timeout=5)
            assert not any("x: more" in row for row in tmux.screen())  # replaced, never scrolled

            # Session keys, each confirmed on the status line and seen in LearnerStatus.
            tmux.keys("p")
            tmux.wait_bottom("| pause: paused")
            assert "(paused)" in tmux.bottom()
            graph.wait_until(
                lambda: bool(statuses) and statuses[-1].paused, 10, "LearnerStatus.paused"
            )
            held = statuses[-1].step
            time.sleep(4 * CAR_PERIOD_S)
            assert statuses[-1].step == held  # the learner acts on nothing while paused
            tmux.keys("p")
            tmux.wait_bottom("| pause: resumed")
            graph.wait_until(lambda: statuses[-1].step > held, 10, "steps after resuming")

            tmux.keys("x")
            tmux.wait_bottom("| watch: mode execute")
            graph.wait_until(lambda: statuses[-1].mode == "execute", 10, "mode execute")
            time.sleep(SESSION_KEY_DEBOUNCE_S)  # a second byte sooner is the same press
            tmux.keys("x")
            tmux.wait_bottom("| watch: mode teach")
            graph.wait_until(lambda: statuses[-1].mode == "teach", 10, "mode teach again")

            tmux.keys("m")
            tmux.wait_bottom("| save: saved")
            assert (models / "policy.pt").exists() and (models / "dynamics.pt").exists()

            episode = statuses[-1].episode
            tmux.keys("n")
            tmux.wait_bottom(f"| end_episode: episode {episode} ends at the next state")
            graph.wait_until(lambda: statuses[-1].episode == episode + 1, 10, "the next episode")
            tmux.wait_bottom(f"episode {episode + 1}  teach  step")
            if folder := os.environ.get("TASPL_SCREENSHOTS"):
                tmux.keys("Right")
                tmux.wait_bottom("| x: more", timeout=5)
                Path(folder, "terminal_car.txt").write_text(
                    "\n".join(tmux.screen()).rstrip() + "\n"
                )

            # Ctrl-C: models saved, no traceback, the whole screen scrolls again.
            tmux.keys("C-c")
            deadline = time.monotonic() + 40
            while tmux.run("display", "-p", "-t", "teach", "#{pane_dead}").strip() != "1":
                assert time.monotonic() < deadline, "\n".join(tmux.screen())
                time.sleep(0.2)
            after = "\n".join(tmux.screen())
            assert "Traceback" not in after, after
            assert tmux.scroll_region() == (0, ROWS - 1)
        finally:
            tmux.close()
