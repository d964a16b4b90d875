"""Offline TaSPL (thesis Alg. 5): pi_o from state-only demonstrations, then f learned online.

Phase 1 fits pi_o on the recorded (o_t, o_{t+1}) pairs, offline. Phase 2 is the
reuse loop of PILOTING with no teacher: the IIDM follows pi_o with the current
FDM, which learns from what happens. In a changed environment only phase 2 runs.
"""

from __future__ import annotations

import numpy as np

from taspl_core.algorithms import piloting
from taspl_core.envs.gym_tasks import TaskEnv
from taspl_core.envs.run_config import EnvDefaults
from taspl_core.method.models import TaskPolicy, Trainer, policy_loss


def fit_policy(
    env: TaskEnv,
    demos: tuple[np.ndarray, np.ndarray],
    cfg: EnvDefaults,
    rng: np.random.Generator,
) -> TaskPolicy:
    """Supervised pi_o: o_t -> o_{t+1} over the demonstration buffer D."""
    observed = np.asarray(env.spec.observed)
    o, o_next = demos[0][:, observed], demos[1][:, observed]
    policy = piloting.new_policy(env, cfg)
    trainer = Trainer(policy, cfg.policy.lr)
    for _ in range(cfg.offline_updates):
        idx = rng.integers(0, len(o), size=cfg.policy.batch)
        trainer.step(policy_loss(policy, o[idx], o_next[idx]))
    return policy


run = piloting.run
"""Phase 2 (and reuse): execute pi_o through the IIDM, learning f; call with teacher=None."""
