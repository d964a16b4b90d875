"""The session actions a teacher can ask of the learner from its keys or buttons.

Each is one call of a learner service (`nodes/learner_link.py`): pause and
resume (~/pause), end the episode now (~/end_episode), save the models
(~/save_models), and watch the policy alone (~/set_mode execute) and back to
the mode before. Here only which input means which action, with no ROS.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

ACTIONS = {
    "pause": "pause / resume the learner",
    "end_episode": "end the episode (at the next state)",
    "save": "save the models",
    "watch": "watch the policy alone (execute) / back",
}
"""Action -> what the help says it does."""


class SessionBindings:
    """Which input (a key name or a button index) means which action; -1 or '' unbound."""

    def __init__(self, bindings: Mapping[str, str | int]) -> None:
        unknown = set(bindings) - set(ACTIONS)
        if unknown:
            raise ValueError(f"unknown session actions {sorted(unknown)}; known: {list(ACTIONS)}")
        self.inputs = {a: b for a, b in bindings.items() if b not in ("", -1)}
        seen: dict[str | int, str] = {}
        for action, binding in self.inputs.items():
            if binding in seen:
                raise ValueError(f"{binding!r} is bound to both {seen[binding]} and {action}")
            seen[binding] = action
        self._action = seen

    def action(self, binding: str | int) -> str | None:
        return self._action.get(binding)

    def help_lines(self, what: str = "") -> list[str]:
        """ "           p:  pause / resume the learner", one per bound action, aligned with
        the keys' help (`what` names the input: "button 7")."""
        return [f"  {f'{what} {b}'.strip():>10}:  {ACTIONS[a]}" for a, b in self.inputs.items()]


class ButtonEdges:
    """The session actions whose buttons went down since the last snapshot (a held button
    acts once, on its press)."""

    def __init__(self, bindings: SessionBindings) -> None:
        self.bindings = bindings
        self._down: set[int] = set()

    def pressed(self, buttons: Sequence[int]) -> list[str]:
        down = {b for b in self.bindings.inputs.values() if b < len(buttons) and buttons[b]}
        actions = [self.bindings.action(b) for b in sorted(down - self._down)]
        self._down = down
        return actions


class KeyPresses:
    """A terminal key's bytes -> presses: bytes of one key closer than `debounce_s` are the
    autorepeat of a held key, one press (a terminal reports no key releases)."""

    def __init__(self, debounce_s: float) -> None:
        self.debounce_s = debounce_s
        self._last: dict[str, float] = {}

    def fresh(self, key: str, t: float) -> bool:
        last, self._last[key] = self._last.get(key, float("-inf")), t
        return t - last > self.debounce_s
