"""The evdev reader: joydev order, scaling like the joy node, resync, unplug and replug.

Fed by a fake device (no /dev/uinput here); where uinput exists, a virtual
gamepad goes through the real evdev path as well.
"""

from __future__ import annotations

import os
import time
from dataclasses import dataclass, field

import pytest
from evdev import AbsInfo, ecodes

from taspl_teleop.evdev_joystick import EvdevJoystick, JoystickState, is_joystick, joydev_buttons

E = ecodes
STICK = AbsInfo(value=0, min=-32768, max=32767, fuzz=16, flat=128, resolution=0)
TRIGGER = AbsInfo(value=0, min=0, max=255, fuzz=0, flat=0, resolution=0)
HAT = AbsInfo(value=0, min=-1, max=1, fuzz=0, flat=0, resolution=0)


def approx(values):
    """Axis values as the reader scales them (a -32768..32767 stick rests at -1.5e-5)."""
    return pytest.approx(values, abs=1e-4)


PAD_CAPS = {
    E.EV_ABS: [
        (E.ABS_HAT0X, HAT),
        (E.ABS_Y, STICK),
        (E.ABS_X, STICK),
        (E.ABS_Z, TRIGGER),
    ],
    E.EV_KEY: [E.BTN_TR, E.BTN_SOUTH, E.BTN_TL, E.BTN_EAST, E.BTN_TRIGGER_HAPPY1, E.BTN_0],
}


def test_joydev_order_and_what_counts_as_a_joystick() -> None:
    assert joydev_buttons([E.BTN_0, E.BTN_TL, E.BTN_SOUTH]) == [E.BTN_SOUTH, E.BTN_TL, E.BTN_0]
    assert is_joystick(PAD_CAPS)
    assert not is_joystick({E.EV_ABS: [(E.ABS_X, STICK)], E.EV_KEY: [E.BTN_LEFT]})  # a mouse
    assert not is_joystick({E.EV_KEY: [E.BTN_SOUTH]})


def test_state_scales_and_flips_axes_like_the_joy_node() -> None:
    s = JoystickState(PAD_CAPS)
    # axes by code: X, Y, Z, HAT0X; buttons: SOUTH, EAST, TL, TR, TRIGGER_HAPPY1, BTN_0
    assert s.snapshot() == (approx([0.0, 0.0, 1.0, 0.0]), [0, 0, 0, 0, 0, 0])
    s.apply(E.EV_ABS, E.ABS_X, 32767)  # stick fully right -> -1 in ROS joy
    s.apply(E.EV_ABS, E.ABS_Y, -32768)  # stick fully up -> +1
    s.apply(E.EV_ABS, E.ABS_Z, 255)  # trigger pressed
    s.apply(E.EV_ABS, E.ABS_HAT0X, -1)  # d-pad left -> +1
    s.apply(E.EV_KEY, E.BTN_TL, 1)
    s.apply(E.EV_KEY, E.BTN_0, 1)
    s.apply(E.EV_KEY, E.KEY_A, 1)  # not a key of this device: ignored
    axes, buttons = s.snapshot()
    assert axes == approx([-1.0, 1.0, -1.0, 1.0])
    assert buttons == [0, 0, 1, 0, 0, 1]


@dataclass
class Event:
    type: int
    code: int
    value: int


@dataclass
class FakeDevice:
    """An evdev.InputDevice stand-in: queued events, then unplugged on demand."""

    path: str = "/dev/input/event7"
    name: str = "Fake Pad"
    queue: list[Event] = field(default_factory=list)
    pressed: list[int] = field(default_factory=list)
    abs_values: dict[int, int] = field(default_factory=dict)
    unplugged: bool = False
    closed: bool = False

    def capabilities(self, verbose: bool = False, absinfo: bool = True) -> dict[int, list]:
        return {
            E.EV_ABS: [
                (c, i._replace(value=self.abs_values.get(c, i.value)))
                for c, i in PAD_CAPS[E.EV_ABS]
            ],
            E.EV_KEY: PAD_CAPS[E.EV_KEY],
        }

    def active_keys(self) -> list[int]:
        return list(self.pressed)

    def absinfo(self, code: int) -> AbsInfo:
        return dict(self.capabilities()[E.EV_ABS])[code]

    def read(self):
        if self.unplugged:
            raise OSError(19, "No such device")
        if not self.queue:
            raise BlockingIOError
        events, self.queue = self.queue, []
        yield from events

    def close(self) -> None:
        self.closed = True


class Plug:
    """The machine's device list: which fake device (if any) is plugged in."""

    def __init__(self) -> None:
        self.device: FakeDevice | None = None
        self.opens = 0

    def open(self) -> FakeDevice:
        self.opens += 1
        if self.device is None:
            raise FileNotFoundError(2, "no joystick")
        return self.device


def test_reader_waits_for_the_device_then_follows_its_events() -> None:
    plug, logs = Plug(), []
    js = EvdevJoystick("", "", reconnect_period_s=1.0, log=logs.append, open_device=plug.open)
    assert js.poll(0.0) is None and js.poll(0.5) is None
    assert plug.opens == 1  # no retry before reconnect_period_s
    plug.device = FakeDevice(pressed=[E.BTN_TL], abs_values={E.ABS_X: 32767})
    assert js.poll(1.0) == (approx([-1.0, 0.0, 1.0, 0.0]), [0, 0, 1, 0, 0, 0])
    plug.device.queue = [Event(E.EV_KEY, E.BTN_TL, 0), Event(E.EV_ABS, E.ABS_X, 0)]
    assert js.poll(1.1) == (approx([0.0, 0.0, 1.0, 0.0]), [0] * 6)
    assert js.connected and js.connects == 1
    assert len(logs) == 2 and "Fake Pad" in logs[1]


def test_unplug_releases_everything_and_replug_is_picked_up() -> None:
    plug, logs = Plug(), []
    plug.device = FakeDevice(pressed=[E.BTN_TL])
    js = EvdevJoystick("", "", reconnect_period_s=1.0, log=logs.append, open_device=plug.open)
    assert js.poll(0.0)[1][2] == 1
    old = plug.device
    old.unplugged, plug.device = True, None
    assert js.poll(0.1) is None
    assert not js.connected and js.disconnects == 1 and old.closed
    assert js.poll(0.5) is None  # too early to look again
    plug.device = FakeDevice(pressed=[])
    assert js.poll(1.2) == (approx([0.0, 0.0, 1.0, 0.0]), [0] * 6)
    assert js.connects == 2
    assert any("lost 'Fake Pad'" in line for line in logs)


def test_syn_dropped_rereads_the_device_state() -> None:
    plug = Plug()
    plug.device = FakeDevice()
    js = EvdevJoystick("", "", reconnect_period_s=1.0, log=lambda _: None, open_device=plug.open)
    js.poll(0.0)
    plug.device.pressed = [E.BTN_SOUTH]
    plug.device.abs_values = {E.ABS_Y: -32768}
    plug.device.queue = [Event(E.EV_SYN, E.SYN_DROPPED, 0)]
    axes, buttons = js.poll(0.1)
    assert axes[1] == approx(1.0) and buttons[0] == 1


@pytest.mark.skipif(not os.access("/dev/uinput", os.W_OK), reason="needs a writable /dev/uinput")
def test_a_virtual_gamepad_through_real_evdev() -> None:
    from evdev import UInput

    caps = {E.EV_ABS: [(E.ABS_X, STICK), (E.ABS_Y, STICK)], E.EV_KEY: [E.BTN_SOUTH, E.BTN_TL]}
    with UInput(caps, name="taspl-test-pad") as ui:
        js = EvdevJoystick("", "taspl-test-pad", 0.1, log=lambda _: None)
        deadline = time.monotonic() + 5.0
        while js.poll(time.monotonic()) is None and time.monotonic() < deadline:
            time.sleep(0.05)
        ui.write(E.EV_ABS, E.ABS_X, 32767)
        ui.write(E.EV_KEY, E.BTN_TL, 1)
        ui.syn()
        snapshot = None
        while time.monotonic() < deadline:
            snapshot = js.poll(time.monotonic())
            if snapshot and snapshot[1][1]:
                break
            time.sleep(0.02)
        js.close()
    assert snapshot is not None and snapshot[0][0] < -0.99 and snapshot[1] == [0, 1]
