"""A terminal that hands over single key presses, restored whatever happens.

Only termios is used, so it works on a console, over SSH and in a pseudo-
terminal, with no X server. Canonical mode and echo are switched off; signal
keys (Ctrl-C -> SIGINT) and output processing stay on, so Ctrl-C still stops
the node cleanly and log lines printed meanwhile stay readable. The saved
attributes are put back on `close`, on leaving the `with` block (also by an
exception) and at interpreter exit.
"""

from __future__ import annotations

import atexit
import contextlib
import os
import select
import termios
from types import TracebackType


class RawTerminal:
    """Non-canonical, no-echo mode on `fd` for as long as the object is open."""

    def __init__(self, fd: int) -> None:
        self.fd = fd
        self._saved: list | None = None

    def __enter__(self) -> RawTerminal:
        self._saved = termios.tcgetattr(self.fd)
        mode = termios.tcgetattr(self.fd)
        mode[3] &= ~(termios.ICANON | termios.ECHO)
        mode[6][termios.VMIN] = 1
        mode[6][termios.VTIME] = 0
        atexit.register(self.close)
        termios.tcsetattr(self.fd, termios.TCSANOW, mode)
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        self.close()

    def close(self) -> None:
        """Put the terminal back as it was; safe to call more than once."""
        if self._saved is None:
            return
        saved, self._saved = self._saved, None
        atexit.unregister(self.close)
        with contextlib.suppress(termios.error):  # a hung-up terminal has nothing to restore
            termios.tcsetattr(self.fd, termios.TCSANOW, saved)

    def read_available(self, max_bytes: int = 1024) -> bytes:
        """The bytes typed so far, without blocking; b"" if none. Raises EOFError on hang-up."""
        ready, _, _ = select.select([self.fd], [], [], 0.0)
        if not ready:
            return b""
        try:
            data = os.read(self.fd, max_bytes)
        except OSError as exc:  # EIO once the other end of a pty is closed
            raise EOFError("terminal closed") from exc
        if not data:
            raise EOFError("terminal closed")
        return data
