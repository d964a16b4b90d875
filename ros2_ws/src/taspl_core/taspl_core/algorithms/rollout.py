"""Stepping a TaskEnv: the one loop that exploration, the demonstrations and the FDM
diagnostics share, and the agent's f for a strategy of §5-1 in a given env."""

from __future__ import annotations

import copy
from collections.abc import Callable, Iterator

import numpy as np

from taspl_core.envs.gym_tasks import TaskEnv
from taspl_core.method.dynamics import Dynamics, new_fdm
from taspl_core.method.iidm import Action, true_model
from taspl_core.method.models import FDM
from taspl_core.method.settings import AgentConfig

Step = tuple[np.ndarray, Action, np.ndarray, bool]
"""(s, a, s', whether s' ended its episode); s' as the env returns it."""


def rollout(
    env: TaskEnv, act: Callable[[np.ndarray], Action], steps: int, seed: int
) -> Iterator[Step]:
    """`steps` steps of `act` from `env.reset(seed=seed)`, resetting wherever an episode ends."""
    s = env.reset(seed=seed)
    for _ in range(steps):
        a = act(s)
        s2, _, terminated, truncated = env.step(a)
        done = terminated or truncated
        yield s, a, s2, done
        s = env.reset() if done else s2


def dynamics_for(
    env: TaskEnv,
    strategy: str,
    cfg: AgentConfig,
    rng: np.random.Generator,
    init_from: FDM | None = None,
) -> Dynamics:
    """f by `strategy` in `env`: its true physics, a copy of `init_from` (the -init
    strategies, when given) or a fresh network (weights from torch's generator)."""
    if strategy == "true":
        model = true_model(env.true_dynamics(), env.spec.num_actions)
        return Dynamics(env.spec, strategy, cfg, rng, true_model=model)
    if strategy.endswith("-init") and init_from is not None:
        fdm = copy.deepcopy(init_from)
    else:
        fdm = new_fdm(env.spec, env.task.state_scale, env.task.delta_scale, cfg)
    return Dynamics(env.spec, strategy, cfg, rng, fdm)


def explore(
    env: TaskEnv,
    dynamics: Dynamics,
    seed: int,
    behaviour: Callable[[np.ndarray], int] | None = None,
) -> int:
    """The initial phase of the offline strategies for the state-action learners (TIPS):
    N_e steps of pi_rand (or `behaviour`) into E, then f fitted; the steps taken.
    (PILOTING explores in its agent's own explore mode, as on the robot.)"""
    if not dynamics.needs_explore:
        return 0
    n = dynamics.cfg.explore_steps
    for s, a, s2, _ in rollout(env, behaviour or dynamics.random_action, n, seed):
        dynamics.add(s, a, s2)
    dynamics.finish_explore()
    return n
