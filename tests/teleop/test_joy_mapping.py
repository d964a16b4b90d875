"""Axes -> h with a dead zone, only while the enable button is held."""

from __future__ import annotations

import math

import pytest

from taspl_teleop.joy_mapping import BadJoyInput, JoyMapping, combine

MAP = JoyMapping(axes=(0, 1), signs=(-1.0, 1.0), dead_zone=0.5, enable_button=4)
HELD = [0, 0, 0, 0, 1]
RELEASED = [0, 0, 0, 0, 0]


def test_nothing_unless_the_enable_button_is_held() -> None:
    assert MAP.correction([1.0, 1.0], RELEASED, dims=2) is None
    assert MAP.correction([1.0, 1.0], HELD, dims=2) == [-1, 1]


@pytest.mark.parametrize(
    ("axes", "h"),
    [
        ([0.5, -0.5], [0, 0]),  # on the dead zone's edge: still inside
        ([0.49, 0.3], [0, 0]),
        ([0.51, -0.51], [-1, -1]),
        ([-0.9, 0.0], [1, 0]),
    ],
)
def test_dead_zone_and_signs(axes: list[float], h: list[int]) -> None:
    assert MAP.correction(axes, HELD, dims=2) == h


def test_unmapped_and_extra_dims() -> None:
    m = JoyMapping(axes=(-1, 2), signs=(1.0, 1.0), dead_zone=0.2, enable_button=0)
    assert m.correction([0.9, 0.9, -0.9], [1], dims=3) == [0, -1, 0]
    assert m.correction([0.9], [1], dims=1) == [0]  # axis 2 is not needed for one dim


@pytest.mark.parametrize(
    ("axes", "buttons"),
    [([0.0], HELD), ([0.0, 0.0], [1, 1]), ([0.0, math.nan], HELD), ([math.inf, 0.0], HELD)],
)
def test_bad_input_is_refused(axes: list[float], buttons: list[int]) -> None:
    with pytest.raises(BadJoyInput):
        MAP.correction(axes, buttons, dims=2)


@pytest.mark.parametrize(
    "kwargs",
    [
        {"axes": (0,), "signs": (1.0, 1.0), "dead_zone": 0.1, "enable_button": 0},
        {"axes": (0,), "signs": (0.5,), "dead_zone": 0.1, "enable_button": 0},
        {"axes": (0,), "signs": (1.0,), "dead_zone": 1.0, "enable_button": 0},
        {"axes": (0,), "signs": (1.0,), "dead_zone": 0.1, "enable_button": -1},
    ],
)
def test_bad_mappings_are_refused(kwargs: dict) -> None:
    with pytest.raises(ValueError):
        JoyMapping(**kwargs)


def test_combining_two_inputs() -> None:
    assert combine(None, None) is None
    assert combine(None, [0, 0]) == [0, 0]
    assert combine([1, 0], [0, -1]) == [1, -1]
    assert combine([1, 1], [-1, 1]) == [0, 1]  # disagreement on dim 0
    assert combine([1], [0, 1]) == [1, 1]


def test_a_nan_axis_is_refused_even_with_the_button_released() -> None:
    with pytest.raises(BadJoyInput):
        MAP.correction([math.nan, 0.0], RELEASED, dims=2)
    unmapped_nan = [0.9, 0.0, math.nan]  # axis 2 is not mapped: irrelevant
    assert MAP.correction(unmapped_nan, HELD, dims=2) == [-1, 0]
