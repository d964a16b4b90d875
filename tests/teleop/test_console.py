"""The teacher's console and session bindings, with no ROS: what a person's screen gets."""

from __future__ import annotations

import contextlib
import fcntl
import io
import os
import pty
import select
import struct
import termios
import types
from collections.abc import Callable, Iterator
from typing import TextIO

import pytest

from taspl_core.method.readout import correction_text, status_text
from taspl_teleop.console import StatusConsole
from taspl_teleop.session_actions import ButtonEdges, KeyPresses, SessionBindings


def status(**fields) -> types.SimpleNamespace:
    base = dict(
        mode="teach", episode=2, episode_step=40, episode_return=-40.0, feedback_rate=0.25,
        episode_corrections=10, paused=False,
    )  # fmt: skip
    return types.SimpleNamespace(**(base | fields))


def test_the_status_text_says_episode_mode_step_return_rate_and_corrections() -> None:
    text = status_text(status())
    assert text == ("episode 2  teach  step 40  return -40.0  feedback 0.25  corrections 10")
    assert "teach (paused)" in status_text(status(paused=True))


def test_a_correction_reads_by_dim_name() -> None:
    assert correction_text([1, -1], ["x", "xdot"]) == "x: more, xdot: less"
    assert correction_text([0, 1], ["x_p"]) == "dim 1: more"
    assert correction_text([0, 0], ["x", "xdot"]) == "no change"


def drain(master: int) -> str:
    """All the pty has to give: read until nothing more comes for 0.2 s."""
    chunks = []
    while select.select([master], [], [], 0.2)[0]:
        chunks.append(os.read(master, 65536))
    return b"".join(chunks).decode()


@contextlib.contextmanager
def terminal(rows: int, cols: int) -> Iterator[tuple[TextIO, int, Callable[[int, int], None]]]:
    """A pseudo-terminal of rows x cols: (what the console writes to, the master side to read
    what reached the screen, resize(rows, cols))."""
    master, slave = pty.openpty()

    def resize(rows: int, cols: int) -> None:
        fcntl.ioctl(slave, termios.TIOCSWINSZ, struct.pack("HHHH", rows, cols, 0, 0))

    resize(rows, cols)
    try:
        with os.fdopen(slave, "w", closefd=True) as out:
            yield out, master, resize
    finally:
        os.close(master)


def test_in_a_terminal_the_status_line_is_drawn_on_the_bottom_row_outside_the_scroll() -> None:
    with terminal(30, 60) as (out, master, _):
        console = StatusConsole(out, terminal=True)
        console.show(status="episode 0  teach  step 1")
        console.show(event="x: more")
        console.print("a help line")
        console.close()
        written = drain(master)
    assert "\x1b[1;29r" in written  # rows 1..29 scroll, row 30 is the status line's
    drawn = [part for part in written.split("\x1b7") if part.startswith("\x1b[30;1H")]
    assert "episode 0  teach  step 1  | x: more" in drawn[-2]  # redrawn after the help line
    assert drawn[-1] == "\x1b[30;1H\x1b[2K\x1b8"  # and cleared on close
    assert "a help line" in written
    assert "\x1b[r" in written  # and the whole screen scrolls again


def test_a_long_status_line_is_cut_to_the_terminal_width() -> None:
    with terminal(10, 20) as (out, master, _):
        StatusConsole(out, terminal=True).show(status="x" * 50)
        written = drain(master)
    assert "x" * 19 in written and "x" * 20 not in written


def test_plain_output_gets_a_line_per_change_and_folds_repeated_corrections() -> None:
    out = io.StringIO()
    console = StatusConsole(out, terminal=False, repeat_s=60.0)
    console.show(status="episode 0  teach  step 1", key=(0, "teach", False))
    console.show(status="episode 0  teach  step 2", key=(0, "teach", False))  # same episode
    console.show(status="episode 1  teach  step 1", key=(1, "teach", False))
    for _ in range(5):
        console.show(event="x: more")
    console.show(event="x: less")
    lines = out.getvalue().splitlines()
    assert lines == [
        "episode 0  teach  step 1",
        "episode 1  teach  step 1",
        "x: more",
        "x: more (4 more times)",
        "x: less",
    ]
    console.show(event="x: less")
    console.show(event="x: more")
    assert out.getvalue().splitlines()[5:] == ["x: less (1 more times)", "x: more"]
    assert "\x1b" not in out.getvalue()  # no escape codes in a log


def test_session_bindings_refuse_clashes_and_unknown_actions() -> None:
    keys = SessionBindings({"pause": "p", "end_episode": "n", "save": "", "watch": "x"})
    assert keys.action("p") == "pause" and keys.action("m") is None
    assert [line.split(":")[0].strip() for line in keys.help_lines()] == ["p", "n", "x"]
    with pytest.raises(ValueError, match="both"):
        SessionBindings({"pause": "p", "save": "p"})
    with pytest.raises(ValueError, match="unknown"):
        SessionBindings({"dance": "d"})


def test_a_button_acts_once_on_its_press_however_long_it_is_held() -> None:
    edges = ButtonEdges(SessionBindings({"pause": 7, "save": 3, "watch": -1}))
    assert edges.pressed([0] * 8) == []
    assert edges.pressed([0, 0, 0, 1, 0, 0, 0, 1]) == ["save", "pause"]
    assert edges.pressed([0, 0, 0, 1, 0, 0, 0, 1]) == []  # still held
    assert edges.pressed([0] * 8) == []
    assert edges.pressed([0, 0, 0, 0, 0, 0, 0, 1]) == ["pause"]
    assert edges.pressed([]) == []  # the pad unplugged with the button down: no buttons
    assert edges.pressed([0, 0, 0, 0, 0, 0, 0, 1]) == ["pause"]  # back, still held: a press
    assert edges.pressed([0, 0, 0]) == []  # a pad with fewer buttons


def test_a_held_session_key_is_one_press() -> None:
    presses = KeyPresses(debounce_s=0.7)
    # A tap, then the key held: the terminal's autorepeat starts after 0.5 s, every 30 ms.
    times = [0.0, 0.5, *(0.5 + 0.03 * i for i in range(1, 30))]
    assert [presses.fresh("p", t) for t in times].count(True) == 1
    assert presses.fresh("p", times[-1] + 0.8)  # let go, pressed again: a second press
    assert presses.fresh("n", times[-1] + 0.81)  # another key is its own


def test_a_resized_terminal_gets_its_scroll_region_again_and_the_old_row_cleared() -> None:
    with terminal(30, 60) as (out, master, resize):
        console = StatusConsole(out, terminal=True)
        console.show(status="episode 0")
        drain(master)
        resize(40, 60)  # taller: row 30 is mid-screen
        console.show(status="episode 1")
        written = drain(master)
        resize(40, 100)  # wider only: again
        console.show(status="episode 2")
        wider = drain(master)
        console.close()
        console.close()  # twice is fine
    assert "\x1b[30;1H\x1b[2K" in written and "\x1b[1;39r" in written
    assert "\x1b[40;1H" in written and "episode 1" in written
    assert "\x1b[1;39r" in wider and "episode 2" in wider
