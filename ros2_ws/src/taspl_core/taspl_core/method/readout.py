"""What a person reads of a running session: the learner's status line and a correction in
words. One formatter for the teachers' terminals and the viewer's overlay; numpy- and
torch-free, so the sim imports it without loading the agent."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

WORDS = {1: "more", -1: "less"}
"""h_i = +1 asks for more of dim i, -1 for less (the keys' names for them)."""


def status_text(status: Any) -> str:
    """The one line from a LearnerStatus, or anything with its fields."""
    mode = f"{status.mode} (paused)" if status.paused else status.mode
    return (
        f"episode {status.episode}  {mode}  step {status.episode_step}  "
        f"return {status.episode_return:.1f}  feedback {status.feedback_rate:.2f}  "
        f"corrections {status.episode_corrections}"
    )


def correction_text(h: Sequence[int], names: Sequence[str]) -> str:
    """ "x: more, xdot: less": what a correction asked, by observed dim."""
    parts = [
        f"{names[i] if i < len(names) else f'dim {i}'}: {WORDS[int(v)]}"
        for i, v in enumerate(h)
        if int(v) in WORDS
    ]
    return ", ".join(parts) or "no change"
