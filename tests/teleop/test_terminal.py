"""RawTerminal: single keys without echo, and the terminal exactly as before afterwards."""

from __future__ import annotations

import os
import pty
import termios

import pytest

from taspl_teleop.terminal import RawTerminal


def test_raw_mode_reads_keys_and_restores_even_on_an_exception() -> None:
    master, slave = pty.openpty()
    try:
        before = termios.tcgetattr(slave)
        with pytest.raises(RuntimeError), RawTerminal(slave) as term:
            mode = termios.tcgetattr(slave)
            assert not mode[3] & (termios.ICANON | termios.ECHO)
            assert mode[3] & termios.ISIG  # Ctrl-C still raises SIGINT
            assert term.read_available() == b""
            os.write(master, b"a\x1b[A")
            data = b""
            for _ in range(100):
                data += term.read_available()
                if len(data) >= 4:
                    break
            assert data == b"a\x1b[A"
            raise RuntimeError("crash inside the block")
        assert termios.tcgetattr(slave) == before
        term.close()  # a second close is harmless
        assert termios.tcgetattr(slave) == before
    finally:
        os.close(master)
        os.close(slave)


def test_hang_up_is_end_of_file() -> None:
    master, slave = pty.openpty()
    term = RawTerminal(slave).__enter__()
    os.close(master)
    with pytest.raises(EOFError):
        term.read_available()
    term.close()
    os.close(slave)
