"""Stepping a TaskEnv with a behaviour: the one loop that random exploration, the
demonstrations and the FDM diagnostics share."""

from __future__ import annotations

from collections.abc import Callable, Iterator

import numpy as np

from taspl_core.gym_tasks import TaskEnv

Step = tuple[np.ndarray, int, np.ndarray, bool]
"""(s, a, s', whether s' ended its episode); s' as the env returns it."""


def rollout(
    env: TaskEnv, act: Callable[[np.ndarray], int], steps: int, seed: int
) -> Iterator[Step]:
    """`steps` steps of `act` from `env.reset(seed=seed)`, resetting wherever an episode ends."""
    s = env.reset(seed=seed)
    for _ in range(steps):
        a = act(s)
        s2, _, terminated, truncated = env.step(a)
        done = terminated or truncated
        yield s, a, s2, done
        s = env.reset() if done else s2
