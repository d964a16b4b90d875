"""State-only demonstrations for the offline algorithms (thesis Alg. 5, §5-3).

The expert acts 80% of the time and a random action is taken otherwise (DART-
style noise, so the data shows how to recover); only the expert's own steps
(s_t, s_{t+1}) are recorded, never an action.
"""

from __future__ import annotations

import numpy as np

from taspl_core.algorithms.rollout import rollout
from taspl_core.algorithms.teachers import expert_of
from taspl_core.envs.gym_tasks import TaskEnv

RANDOM_FRAC = 0.2
"""Share of random actions in the expert's play (the 20 % of Alg. 5)."""


class NoisyExpert:
    """The expert with a share of its actions replaced by random ones; `by_expert` says
    whether the last action was the expert's own."""

    def __init__(self, env: TaskEnv, rng: np.random.Generator, random_frac: float = RANDOM_FRAC):
        self.expert = expert_of(env)
        self.num_actions = env.spec.num_actions
        self.rng = rng
        self.random_frac = random_frac
        self.by_expert = False

    def __call__(self, s: np.ndarray) -> int:
        self.by_expert = self.rng.random() >= self.random_frac
        return self.expert(s) if self.by_expert else int(self.rng.integers(self.num_actions))


def collect_state_demos(
    env: TaskEnv, steps: int, rng: np.random.Generator, seed: int, random_frac: float = RANDOM_FRAC
) -> tuple[np.ndarray, np.ndarray]:
    """(s_t, s_{t+1}) pairs of the noisy expert: arrays of shape (n, state_dim)."""
    act = NoisyExpert(env, rng, random_frac)
    states, nexts = [], []
    for s, _, s2, _ in rollout(env, act, steps, seed):
        if act.by_expert:
            states.append(s)
            nexts.append(s2)
    return np.array(states), np.array(nexts)
