"""What a teacher's terminal shows: one status line at the bottom, redrawn in place.

In a terminal the bottom row is kept out of the scrolling region (DECSTBM, as
apt draws its progress bar), so the help and every other process's log lines
scroll above it and the status line (episode, mode, step, return, feedback
rate, the last correction that landed, the answer to the last session key)
never moves and never scrolls the screen. When the output is not a terminal
(a log file, a pipe) the same news comes as plain lines: the status when the
episode, the mode or the pause changes, and each correction that landed
(repeats of one correction within `repeat_s` are folded into one line).
"""

from __future__ import annotations

import contextlib
import os
import time
from typing import TextIO

ESC = "\x1b"
SAVE, RESTORE = f"{ESC}7", f"{ESC}8"


class StatusConsole:
    """The bottom status line of a terminal (`terminal`), or plain lines otherwise."""

    def __init__(self, out: TextIO, terminal: bool, repeat_s: float = 1.0) -> None:
        self.out = out
        self.terminal = terminal
        self.repeat_s = repeat_s
        self.status = ""
        self.event = ""
        self._size_set: tuple[int, int] | None = None
        self._plain_key: tuple | None = None
        self._last_event: tuple[str, float, int] = ("", float("-inf"), 0)

    def _size(self) -> tuple[int, int]:
        try:
            size = os.get_terminal_size(self.out.fileno())
        except (OSError, ValueError):
            return 24, 80
        return size.lines or 24, size.columns or 80  # a pty nobody sized reads 0 x 0

    def _region(self, size: tuple[int, int]) -> None:
        """Scroll only rows 1..rows-1, the cursor kept where it was (inside the region). Sent
        again on every resize: terminals reset the region when their size changes, and the
        old status row (now mid-screen if the terminal grew) is cleared."""
        if self._size_set is not None and self._size_set[0] != size[0]:
            self.out.write(f"{SAVE}{ESC}[{self._size_set[0]};1H{ESC}[2K{RESTORE}")
        if size[0] >= 3:
            self.out.write(f"\n{SAVE}{ESC}[1;{size[0] - 1}r{RESTORE}{ESC}[1A")
        self._size_set = size

    def show(self, status: str | None = None, event: str | None = None, key: tuple = ()) -> None:
        """Update the status text and/or the last event and redraw.

        `key` says what makes a plain-mode status line worth a new line (episode, mode,
        pause); in a terminal every update is drawn."""
        if status is not None:
            self.status = status
        if event is not None:
            self.event = event
        if not self.terminal:
            self._plain(status, event, key)
            return
        rows, cols = self._size()
        if (rows, cols) != self._size_set:
            self._region((rows, cols))
        text = self.status + (f"  | {self.event}" if self.event else "")
        line = f"{ESC}[{rows};1H{ESC}[7m{text[: max(cols - 1, 1)]}{ESC}[0m{ESC}[K"
        self.out.write(SAVE + line + RESTORE)
        self.out.flush()

    def _plain(self, status: str | None, event: str | None, key: tuple) -> None:
        if status is not None and key != self._plain_key:
            self._plain_key = key
            print(status, file=self.out, flush=True)
        if event is None:
            return
        previous, since, folded = self._last_event
        now = time.monotonic()
        if event == previous and now - since < self.repeat_s:
            self._last_event = (event, since, folded + 1)
            return
        if folded:
            print(f"{previous} ({folded} more times)", file=self.out, flush=True)
        print(event, file=self.out, flush=True)
        self._last_event = (event, now, 0)

    def print(self, text: str) -> None:
        """Lines above the status line (the help): they scroll, the status line stays."""
        print(text, file=self.out, flush=True)
        if self.terminal and self.status:
            self.show()

    def close(self) -> None:
        """Give the whole screen back to scrolling and clear the status row (safe to call
        more than once, and on a terminal that has hung up)."""
        if self.terminal and self._size_set is not None:
            rows = self._size()[0]
            reset = f"{SAVE}{ESC}[r{RESTORE}"  # DECSTBM homes the cursor: keep it where it is
            with contextlib.suppress(OSError, ValueError):
                self.out.write(f"{reset}{SAVE}{ESC}[{rows};1H{ESC}[2K{RESTORE}")
                self.out.flush()
        self._size_set = None
