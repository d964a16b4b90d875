"""Joystick axes and buttons -> a correction h, as teleop_twist_joy maps them to a Twist.

An axis per observed dim (with a sign, so "stick right" can mean "more x"),
a dead zone around the rest position, and an enable (deadman) button: no
correction at all unless it is held. The input is a plain (axes, buttons)
snapshot, the shape of `sensor_msgs/Joy`, so the `joy` node's messages and
the evdev reader's state go through the same mapping.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass


class BadJoyInput(ValueError):
    """A snapshot the mapping cannot read: too few axes or buttons, or a non-finite axis."""


@dataclass(frozen=True)
class JoyMapping:
    """`axes[i]` is the axis index for observed dim i (-1: none); `signs[i]` flips it."""

    axes: tuple[int, ...]
    signs: tuple[float, ...]
    dead_zone: float
    enable_button: int

    def __post_init__(self) -> None:
        if len(self.axes) != len(self.signs):
            raise ValueError(f"{len(self.axes)} axes but {len(self.signs)} axis signs")
        if not 0.0 <= self.dead_zone < 1.0:
            raise ValueError(f"dead_zone {self.dead_zone} must be in [0, 1)")
        if self.enable_button < 0:
            raise ValueError("enable_button must be a button index (>= 0)")
        if any(s not in (-1.0, 1.0) for s in self.signs):
            raise ValueError(f"axis signs {self.signs} must each be +1 or -1")

    def correction(
        self, axes: Sequence[float], buttons: Sequence[int], dims: int
    ) -> list[int] | None:
        """h over `dims` observed dims, or None while the enable button is released.

        Dims without a mapped axis get 0. Raises BadJoyInput for a snapshot
        that lacks a mapped axis or the enable button, or has a NaN/inf axis.
        """
        needed_axis = max((a for a in self.axes[:dims] if a >= 0), default=-1)
        if len(axes) <= needed_axis or len(buttons) <= self.enable_button:
            raise BadJoyInput(
                f"joystick input has {len(axes)} axes and {len(buttons)} buttons; the mapping "
                f"needs axis {needed_axis} and enable button {self.enable_button}"
            )
        mapped = [(dim, self.axes[dim]) for dim in range(min(dims, len(self.axes)))]
        values = {index: float(axes[index]) for _, index in mapped if index >= 0}
        bad = {i: v for i, v in values.items() if not math.isfinite(v)}
        if bad:
            raise BadJoyInput(f"axes {sorted(bad)} read {list(bad.values())}")
        if not buttons[self.enable_button]:
            return None
        h = [0] * dims
        for dim, index in mapped:
            if index < 0:
                continue
            value = values[index] * self.signs[dim]
            if abs(value) > self.dead_zone:
                h[dim] = 1 if value > 0.0 else -1
        return h


def combine(*corrections: list[int] | None) -> list[int] | None:
    """Merge the corrections of several inputs; a dim where they disagree gets 0.

    None (no input enabled) only if every input is None.
    """
    active = [h for h in corrections if h is not None]
    if not active:
        return None
    merged = []
    for dim in range(max(len(h) for h in active)):
        values = {h[dim] for h in active if dim < len(h) and h[dim] != 0}
        merged.append(values.pop() if len(values) == 1 else 0)
    return merged
