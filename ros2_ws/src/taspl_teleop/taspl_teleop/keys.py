"""Keys -> task-space corrections, with no ROS and no terminal in sight.

Three small pieces, each unit-tested on its own:

- `KeyDecoder` turns the bytes a terminal sends (UTF-8 text, VT100 escape
  sequences for the arrows) into key names such as ``"a"``, ``"up"``;
  `glfw_key_name` does the same for the key codes of a MuJoCo viewer window.
- `KeyMap` says which key means "more" or "less" on which observed dim.
- `HeldKeys` decides, at each control tick, which dims a key is acting on.

How held keys become corrections: a terminal reports no key releases, only
bytes - one when the key goes down and, if it stays down, autorepeat bytes
after a delay (250-660 ms) at 20-40 Hz. So every byte is a *tap*: it corrects
its dim on exactly one tick, the next one. Bytes of the same key closer than
`repeat_interval_s` apart can only be autorepeat, so they mark the key *held*:
its dim is corrected on every tick until no byte has come for `release_s`.
A person therefore gets one correction per tap (double taps give two) and a
continuous stream while holding a key, whatever the control and autorepeat
rates. A tap that no tick consumes within `tap_timeout_s` is dropped, so a
key pressed while the state stream was down never acts on a later state.
"""

from __future__ import annotations

import codecs
from collections.abc import Sequence
from dataclasses import dataclass

ESC = "\x1b"
_CSI_FINAL = {"A": "up", "B": "down", "C": "right", "D": "left", "H": "home", "F": "end"}
_TILDE_KEYS = {
    "1": "home",
    "2": "insert",
    "3": "delete",
    "4": "end",
    "5": "pageup",
    "6": "pagedown",
}
_CONTROL = {"\r": "enter", "\n": "enter", "\t": "tab", "\x7f": "backspace", " ": "space"}

# GLFW key codes (what mujoco.viewer's key_callback receives) -> the names above.
_GLFW = {
    32: "space",
    256: "escape",
    257: "enter",
    258: "tab",
    259: "backspace",
    260: "insert",
    261: "delete",
    262: "right",
    263: "left",
    264: "down",
    265: "up",
    266: "pageup",
    267: "pagedown",
    268: "home",
    269: "end",
}


def normalize_key(name: str) -> str:
    """One spelling per key: letters are case-insensitive ("D" is "d")."""
    return name.lower() if len(name) == 1 else name


def glfw_key_name(code: int) -> str:
    """The key name of a GLFW key code; unmapped codes become ``"glfw-<code>"``."""
    if code in _GLFW:
        return _GLFW[code]
    if 33 <= code <= 126:
        return normalize_key(chr(code))
    return f"glfw-{code}"


class KeyDecoder:
    """Incremental decoder for what a terminal in non-canonical mode sends.

    An escape sequence split across two reads is completed by the next
    `feed`; a lone ESC with nothing after it is reported by `flush` (the
    caller flushes when a read brought nothing new).
    """

    def __init__(self) -> None:
        self._utf8 = codecs.getincrementaldecoder("utf-8")(errors="replace")
        self._pending = ""

    def feed(self, data: bytes) -> list[str]:
        text = self._pending + self._utf8.decode(data)
        self._pending = ""
        keys: list[str] = []
        i = 0
        while i < len(text):
            ch = text[i]
            if ch != ESC:
                keys.append(_char_name(ch))
                i += 1
                continue
            consumed, name = _escape(text, i)
            if name is None:  # incomplete: wait for the rest of the sequence
                self._pending = text[i:]
                break
            keys.append(name)
            i += consumed
        return keys

    def flush(self) -> list[str]:
        """Report a pending lone ESC (or a truncated sequence) as the escape key."""
        if not self._pending:
            return []
        self._pending = ""
        return ["escape"]


def _char_name(ch: str) -> str:
    if ch in _CONTROL:
        return _CONTROL[ch]
    if ord(ch) < 32:
        return f"ctrl-{chr(ord(ch) + 96)}"
    return normalize_key(ch)


def _escape(text: str, i: int) -> tuple[int, str | None]:
    """Decode the escape sequence at text[i]; (chars consumed, name) or (0, None) if cut off."""
    if i + 1 >= len(text):
        return 0, None
    intro = text[i + 1]
    if intro not in "[O":
        return 2, "escape" if intro == ESC else f"alt-{_char_name(intro)}"
    j = i + 2
    while j < len(text) and not 0x40 <= ord(text[j]) <= 0x7E:
        j += 1
    if j >= len(text):
        return 0, None
    params, final = text[i + 2 : j], text[j]
    if final == "~":
        name = _TILDE_KEYS.get(params.split(";")[0], f"esc-{params}~")
    else:
        name = _CSI_FINAL.get(final, f"esc-{params}{final}")
    return j - i + 1, name


@dataclass(frozen=True)
class KeyAction:
    """What a mapped key does: +1 or -1 on one observed dim."""

    dim: int
    sign: int


class KeyMap:
    """Per observed dim i, the keys that mean "more" (h_i = +1) and "less" (h_i = -1).

    Each entry of `more` / `less` lists the keys of one dim separated by
    commas, e.g. ``["right,d", "up,w"]``.
    """

    def __init__(self, more: Sequence[str], less: Sequence[str]) -> None:
        if len(more) != len(less):
            raise ValueError(f"{len(more)} 'more' key sets but {len(less)} 'less' key sets")
        self.more = [_split_keys(k) for k in more]
        self.less = [_split_keys(k) for k in less]
        self._actions: dict[str, KeyAction] = {}
        for dim, (plus, minus) in enumerate(zip(self.more, self.less, strict=True)):
            for key, sign in [(k, 1) for k in plus] + [(k, -1) for k in minus]:
                if key in self._actions:
                    raise ValueError(f"key {key!r} is mapped twice")
                self._actions[key] = KeyAction(dim, sign)

    @property
    def dims(self) -> int:
        return len(self.more)

    def action(self, key: str) -> KeyAction | None:
        return self._actions.get(normalize_key(key))

    def help_lines(self, dim_names: Sequence[str] = ()) -> list[str]:
        """One line per observed dim of the task once its names are known (keys for dims the
        task does not have are left out), every key pair before that."""
        pairs = list(zip(self.more, self.less, strict=True))
        if dim_names:
            pairs = pairs[: len(dim_names)]
        lines = []
        for dim, (plus, minus) in enumerate(pairs):
            label = dim_names[dim] if dim < len(dim_names) else f"dim {dim}"
            lines.append(f"  {label:>10}:  more {'/'.join(plus):<12} less {'/'.join(minus)}")
        lines += [
            f"  {name:>10}:  no keys (add a pair to more_keys and less_keys)"
            for name in dim_names[len(pairs) :]
        ]
        return lines


def _split_keys(spec: str) -> list[str]:
    keys = [normalize_key(k.strip()) for k in spec.split(",") if k.strip()]
    if not keys:
        raise ValueError(f"empty key set {spec!r}")
    return keys


class HeldKeys:
    """Taps and held keys -> h at each tick (the rules are in the module docstring)."""

    def __init__(self, repeat_interval_s: float, release_s: float, tap_timeout_s: float) -> None:
        self.repeat_interval_s = repeat_interval_s
        self.release_s = release_s
        self.tap_timeout_s = tap_timeout_s
        self._taps: dict[int, tuple[int, float]] = {}
        self._last: dict[int, tuple[int, float]] = {}
        self._held: dict[int, bool] = {}

    def press(self, action: KeyAction, t: float) -> None:
        previous = self._last.get(action.dim)
        self._held[action.dim] = (
            previous is not None
            and previous[0] == action.sign
            and t - previous[1] <= self.repeat_interval_s
        )
        self._last[action.dim] = (action.sign, t)
        self._taps[action.dim] = (action.sign, t)

    def tick(self, dims: int, t: float) -> list[int]:
        """h for a tick at time t over `dims` observed dims; consumes the pending taps."""
        h = [0] * dims
        for dim in range(dims):
            tap = self._taps.pop(dim, None)
            last = self._last.get(dim)
            if tap is not None and t - tap[1] <= self.tap_timeout_s:
                h[dim] = tap[0]
            elif self._held.get(dim) and last is not None and t - last[1] <= self.release_s:
                h[dim] = last[0]
            else:
                self._held[dim] = False
        for dim in [d for d in self._taps if d >= dims]:
            del self._taps[dim]
        return h
