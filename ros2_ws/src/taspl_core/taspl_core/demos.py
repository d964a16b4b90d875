"""State-only demonstrations for the offline algorithms (thesis Alg. 5, §5-3).

The expert acts 80% of the time and a random action is taken otherwise (DART-
style noise, so the data shows how to recover); only the expert's own steps
(s_t, s_{t+1}) are recorded, never an action.
"""

from __future__ import annotations

import numpy as np

from taspl_core.gym_tasks import TaskEnv
from taspl_core.teachers import expert_of

RANDOM_FRAC = 0.2
"""Share of random actions in the expert's play (the 20 % of Alg. 5)."""


def collect_state_demos(
    env: TaskEnv, steps: int, rng: np.random.Generator, seed: int, random_frac: float = RANDOM_FRAC
) -> tuple[np.ndarray, np.ndarray]:
    """(s_t, s_{t+1}) pairs of the noisy expert: arrays of shape (n, state_dim)."""
    expert = expert_of(env)
    states, nexts = [], []
    s = env.reset(seed=seed)
    for _ in range(steps):
        by_expert = rng.random() >= random_frac
        a = expert(s) if by_expert else int(rng.integers(env.spec.num_actions))
        s2, _, terminated, truncated = env.step(a)
        if by_expert:
            states.append(s)
            nexts.append(s2)
        s = env.reset() if terminated or truncated else s2
    return np.array(states), np.array(nexts)
