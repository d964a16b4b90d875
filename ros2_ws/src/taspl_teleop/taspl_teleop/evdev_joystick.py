"""Read a Linux joystick straight from its evdev node; survive unplugging it.

No `joy` node, X server or SDL needed: /dev/input/event* is read with
python-evdev. Axes and buttons are numbered in joydev order (what `jstest`
shows: absolute axes by code, then buttons from BTN_JOYSTICK up, then the
BTN_MISC block), which is also the order the `joy` node's SDL backend gives
ordinary gamepads, so one mapping YAML serves both inputs. Axes are scaled to
[-1, 1] and sign-flipped as the joy node does (stick left / up positive).

`JoystickState` holds the logic and is fed events in tests; `EvdevJoystick`
finds the device, reads it without blocking and, when reading fails (the
device was unplugged), forgets its state - so an unplugged joystick is a
released one - and looks for it again every `reconnect_period_s`.
"""

from __future__ import annotations

import errno
from collections.abc import Callable, Iterable, Sequence
from typing import Any, Protocol

from evdev import InputDevice, ecodes, list_devices

EV_SYN, EV_KEY, EV_ABS = ecodes.EV_SYN, ecodes.EV_KEY, ecodes.EV_ABS
SYN_DROPPED = ecodes.SYN_DROPPED
BTN_MISC, BTN_JOYSTICK, BTN_DIGI = ecodes.BTN_MISC, ecodes.BTN_JOYSTICK, ecodes.BTN_DIGI
KEY_MAX, ABS_MISC = ecodes.KEY_MAX, ecodes.ABS_MISC


class Device(Protocol):
    """The part of evdev.InputDevice this module uses (a fake one in the tests)."""

    path: str
    name: str

    def capabilities(self, verbose: bool = False, absinfo: bool = True) -> dict[int, list]: ...
    def active_keys(self) -> list[int]: ...
    def absinfo(self, axis_num: int) -> Any: ...
    def read(self) -> Iterable[Any]: ...
    def close(self) -> None: ...


def joydev_buttons(key_codes: Iterable[int]) -> list[int]:
    """Button codes in joydev order: BTN_JOYSTICK..KEY_MAX, then BTN_MISC..BTN_JOYSTICK-1."""
    codes = sorted(set(key_codes))
    return [c for c in codes if BTN_JOYSTICK <= c <= KEY_MAX] + [
        c for c in codes if BTN_MISC <= c < BTN_JOYSTICK
    ]


def is_joystick(capabilities: dict[int, list]) -> bool:
    """A device with absolute axes and joystick or gamepad buttons (not a touchpad or a mouse)."""
    keys = capabilities.get(EV_KEY, [])
    return bool(capabilities.get(EV_ABS)) and any(BTN_JOYSTICK <= k < BTN_DIGI for k in keys)


class JoystickState:
    """The (axes, buttons) snapshot of one device, kept up to date event by event."""

    def __init__(self, capabilities: dict[int, list]) -> None:
        abs_caps = sorted(
            (code, info) for code, info in capabilities.get(EV_ABS, []) if code <= ABS_MISC
        )
        self._axis_index = {code: i for i, (code, _) in enumerate(abs_caps)}
        self._range = {code: (info.min, info.max) for code, info in abs_caps}
        self._button_index = {
            code: i for i, code in enumerate(joydev_buttons(capabilities.get(EV_KEY, [])))
        }
        self.axes = [0.0] * len(abs_caps)
        self.buttons = [0] * len(self._button_index)
        for code, info in abs_caps:
            self._set_axis(code, info.value)

    @property
    def axis_codes(self) -> list[int]:
        return list(self._axis_index)

    def apply(self, ev_type: int, code: int, value: int) -> None:
        if ev_type == EV_ABS and code in self._axis_index:
            self._set_axis(code, value)
        elif ev_type == EV_KEY and code in self._button_index:
            self.buttons[self._button_index[code]] = 1 if value else 0

    def set_pressed(self, codes: Iterable[int]) -> None:
        """Reset every button from the list of the device's pressed keys (after a resync)."""
        pressed = set(codes)
        for code, i in self._button_index.items():
            self.buttons[i] = 1 if code in pressed else 0

    def set_axis_raw(self, code: int, value: int) -> None:
        if code in self._axis_index:
            self._set_axis(code, value)

    def snapshot(self) -> tuple[list[float], list[int]]:
        return list(self.axes), list(self.buttons)

    def _set_axis(self, code: int, value: int) -> None:
        lo, hi = self._range[code]
        half = (hi - lo) / 2.0
        scaled = 0.0 if half <= 0 else (value - (lo + hi) / 2.0) / half
        self.axes[self._axis_index[code]] = -max(-1.0, min(1.0, scaled))


def _open_matching(path: str, name: str, paths: Callable[[], Sequence[str]]) -> Device:
    """The device at `path`, or the first joystick whose name contains `name`."""
    if path:
        return InputDevice(path)
    denied = []
    for candidate in paths():
        try:
            dev = InputDevice(candidate)
        except PermissionError:
            denied.append(candidate)
            continue
        except OSError:
            continue
        if is_joystick(dev.capabilities(absinfo=True)) and name.lower() in dev.name.lower():
            return dev
        dev.close()
    hint = f" ({len(denied)} not readable: add the user to the 'input' group)" if denied else ""
    raise FileNotFoundError(errno.ENOENT, f"no joystick{f' named *{name}*' if name else ''}{hint}")


class EvdevJoystick:
    """One joystick read without blocking, re-found after it is unplugged and replugged."""

    def __init__(
        self,
        path: str,
        name: str,
        reconnect_period_s: float,
        log: Callable[[str], None],
        open_device: Callable[[], Device] | None = None,
    ) -> None:
        self.reconnect_period_s = reconnect_period_s
        self._log = log
        self._open = open_device or (lambda: _open_matching(path, name, list_devices))
        self._device: Device | None = None
        self._state: JoystickState | None = None
        self._next_try = float("-inf")
        self._reported_missing = False
        self.connects = 0
        self.disconnects = 0

    @property
    def connected(self) -> bool:
        return self._device is not None

    def poll(self, now: float) -> tuple[list[float], list[int]] | None:
        """Read every pending event; the current snapshot, or None while no device is there."""
        if self._device is None and now >= self._next_try:
            self._connect(now)
        if self._device is None or self._state is None:
            return None
        try:
            for event in self._device.read():
                if event.type == EV_SYN and event.code == SYN_DROPPED:
                    _resync(self._device, self._state)
                else:
                    self._state.apply(event.type, event.code, event.value)
        except BlockingIOError:
            pass
        except OSError as exc:
            self._lose(now, exc)
            return None
        return self._state.snapshot()

    def close(self) -> None:
        if self._device is not None:
            self._device.close()
        self._device = None
        self._state = None

    def _connect(self, now: float) -> None:
        try:
            device = self._open()
            state = JoystickState(device.capabilities(absinfo=True))
            state.set_pressed(device.active_keys())
        except OSError as exc:
            self._next_try = now + self.reconnect_period_s
            if not self._reported_missing:
                self._log(
                    f"no joystick device yet ({exc}); retrying every {self.reconnect_period_s:g} s"
                )
                self._reported_missing = True
            return
        self._device, self._state = device, state
        self._reported_missing = False
        self.connects += 1
        self._log(
            f"joystick '{device.name}' at {device.path}: {len(state.axes)} axes, "
            f"{len(state.buttons)} buttons"
        )

    def _lose(self, now: float, exc: OSError) -> None:
        name = self._device.name if self._device is not None else "joystick"
        try:
            self.close()
        except OSError:
            self._device, self._state = None, None
        self.disconnects += 1
        self._next_try = now + self.reconnect_period_s
        self._log(
            f"lost '{name}' ({exc.strerror or exc}); treating it as released and "
            "waiting for it to come back"
        )


def _resync(device: Device, state: JoystickState) -> None:
    """After SYN_DROPPED the kernel's event queue overflowed: reread the whole state."""
    state.set_pressed(device.active_keys())
    for code in state.axis_codes:
        state.set_axis_raw(code, device.absinfo(code).value)
