"""Key decoding, key maps and how taps and held keys become corrections."""

from __future__ import annotations

import pytest

from taspl_teleop.keys import HeldKeys, KeyAction, KeyDecoder, KeyMap, glfw_key_name


def test_decoder_names_letters_arrows_and_control_keys() -> None:
    d = KeyDecoder()
    assert d.feed(b"aD\x1b[A\x1b[B\x1bOC\x1b[D \r\x04\x7f") == [
        "a",
        "d",
        "up",
        "down",
        "right",
        "left",
        "space",
        "enter",
        "ctrl-d",
        "backspace",
    ]


def test_decoder_completes_a_sequence_split_across_reads() -> None:
    d = KeyDecoder()
    assert d.feed(b"x\x1b[") == ["x"]
    assert d.feed(b"1;5C") == ["right"]  # ctrl+right is still "right"
    assert d.feed(b"\x1b[5~\x1b[6~\xc3") == ["pageup", "pagedown"]
    assert d.feed(b"\xa9") == ["\u00e9"]  # a UTF-8 character split in two reads


def test_lone_escape_is_reported_on_flush_and_unknown_sequences_are_named() -> None:
    d = KeyDecoder()
    assert d.feed(b"\x1b") == []
    assert d.flush() == ["escape"]
    assert d.flush() == []
    assert d.feed(b"\x1b[Z\x1bx") == ["esc-Z", "alt-x"]


def test_glfw_codes() -> None:
    assert [glfw_key_name(c) for c in (262, 263, 264, 265, 65, 68, 32, 999)] == [
        "right",
        "left",
        "down",
        "up",
        "a",
        "d",
        "space",
        "glfw-999",
    ]


def test_keymap_per_dim_with_aliases_and_help() -> None:
    km = KeyMap(["right,d", "up"], ["left,a", "down"])
    assert km.dims == 2
    assert km.action("D") == KeyAction(0, 1)
    assert km.action("left") == KeyAction(0, -1)
    assert km.action("down") == KeyAction(1, -1)
    assert km.action("z") is None
    help_text = "\n".join(km.help_lines(["x", "xdot"]))
    assert "xdot" in help_text and "right/d" in help_text


def test_the_help_lists_only_the_tasks_observed_dims() -> None:
    km = KeyMap(["right,d", "up,w", "pageup,e"], ["left,a", "down,s", "pagedown,q"])
    assert len(km.help_lines()) == 3  # names not known yet: every pair
    car = km.help_lines(["x", "xdot"])
    assert len(car) == 2 and not any("pageup" in line or "dim 2" in line for line in car)
    short = KeyMap(["right"], ["left"]).help_lines(["x_p", "y_p"])
    assert "y_p:  no keys" in short[1]


@pytest.mark.parametrize(
    ("more", "less"), [(["a"], ["b", "c"]), (["a,b"], ["b"]), ([" , "], ["x"])]
)
def test_keymap_rejects_bad_maps(more: list[str], less: list[str]) -> None:
    with pytest.raises(ValueError):
        KeyMap(more, less)


PLUS0, MINUS0, PLUS1 = KeyAction(0, 1), KeyAction(0, -1), KeyAction(1, 1)


def held() -> HeldKeys:
    return HeldKeys(repeat_interval_s=0.1, release_s=0.12, tap_timeout_s=0.5)


def test_a_tap_corrects_exactly_one_tick() -> None:
    k = held()
    k.press(PLUS0, 0.00)
    assert [k.tick(2, t) for t in (0.05, 0.10, 0.15)] == [[1, 0], [0, 0], [0, 0]]


def test_two_taps_are_two_corrections_and_taps_on_two_dims_combine() -> None:
    k = held()
    k.press(PLUS0, 0.00)
    assert k.tick(2, 0.05) == [1, 0]
    k.press(PLUS0, 0.25)  # a quick double tap, still far slower than autorepeat
    k.press(PLUS1, 0.26)
    assert [k.tick(2, t) for t in (0.30, 0.35)] == [[1, 1], [0, 0]]


def test_a_held_key_corrects_every_tick_until_released() -> None:
    k = held()
    # Key down at 0; autorepeat from 0.51 s (the terminal's delay), every 40 ms to 1.31 s.
    presses = [0.0] + [0.51 + 0.04 * i for i in range(21)]
    ticks = [0.05 * i for i in range(1, 36)]  # a 20 Hz control loop up to 1.75 s
    out = []
    events = sorted([(t, "press") for t in presses] + [(t, "tick") for t in ticks])
    for t, kind in events:
        if kind == "press":
            k.press(PLUS0, t)
        else:
            out.append((round(t, 2), k.tick(1, t)[0]))
    corrected = [t for t, h in out if h]
    # One tap-correction at 0.05, nothing during the autorepeat delay, then every tick
    # from the first repeat until release_s after the last byte (1.31 + 0.12).
    assert corrected[0] == 0.05
    assert not [t for t in corrected if 0.05 < t < 0.5]
    assert corrected[1:] == [round(0.55 + 0.05 * i, 2) for i in range(18)]
    assert corrected[-1] == 1.40


def test_latest_direction_wins_and_a_flip_is_not_a_hold() -> None:
    k = held()
    k.press(PLUS0, 0.00)
    k.press(MINUS0, 0.02)
    assert k.tick(1, 0.05) == [-1]
    assert k.tick(1, 0.10) == [0]


def test_stale_taps_and_taps_beyond_the_state_dims_are_dropped() -> None:
    k = held()
    k.press(PLUS0, 0.0)
    assert k.tick(1, 0.8) == [0]  # nobody consumed it within tap_timeout_s
    k.press(PLUS1, 1.0)
    assert k.tick(1, 1.05) == [0]
    assert k.tick(2, 1.10) == [0, 0]
