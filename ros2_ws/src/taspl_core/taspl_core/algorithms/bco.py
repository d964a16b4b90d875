"""BCO(alpha) (Torabi et al. 2018), the offline baseline of §5-3.

An inverse dynamics model (s, s') -> a, learned from random exploration,
labels the state-only demonstrations with actions; a state-action policy is
behaviour-cloned on them. While the policy acts, its transitions keep training
the IDM, the demonstrations are relabelled and the policy re-cloned, every T
steps. In a changed environment the IDM is learned anew there and the original
demonstrations are relabelled with it, so the reused policy must be re-cloned.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import torch
from torch import nn

from taspl_core.algorithms.evaluation import Curve, eval_seeds, evaluate
from taspl_core.algorithms.piloting import Result
from taspl_core.envs.gym_tasks import TaskEnv
from taspl_core.envs.run_config import EnvDefaults
from taspl_core.method.buffers import experience_buffer
from taspl_core.method.models import StateActionPolicy, Trainer, action_loss, mlp


class InverseDynamics(nn.Module):
    """IDM: logits of the action that took s to s'."""

    def __init__(self, env: TaskEnv, cfg: EnvDefaults):
        super().__init__()
        dim = env.spec.state_dim
        self.net = mlp(2 * dim, cfg.fdm.layers, env.spec.num_actions)
        self.register_buffer("scale", torch.tensor(env.task.state_scale, dtype=torch.float32))
        self.register_buffer("delta", torch.tensor(env.task.delta_scale, dtype=torch.float32))

    def forward(self, s: torch.Tensor, s2: torch.Tensor) -> torch.Tensor:
        return self.net(torch.cat([s / self.scale, (s2 - s) / self.delta], dim=-1))

    def label(self, s: np.ndarray, s2: np.ndarray) -> np.ndarray:
        with torch.no_grad():
            logits = self(
                torch.as_tensor(s, dtype=torch.float32), torch.as_tensor(s2, dtype=torch.float32)
            )
        return logits.argmax(-1).numpy()


@dataclass
class Agent:
    policy: StateActionPolicy
    demos: tuple[np.ndarray, np.ndarray]


def new_policy(env: TaskEnv, cfg: EnvDefaults) -> StateActionPolicy:
    return StateActionPolicy(
        env.spec.state_dim, env.spec.num_actions, cfg.policy.layers, env.task.state_scale
    )


def run(
    env: TaskEnv,
    eval_env: TaskEnv,
    agent: Agent,
    steps: int,
    cfg: EnvDefaults,
    seed: int,
) -> Result:
    """Random exploration for the IDM, clone the relabelled demos, then BCO(alpha) online."""
    rng = np.random.default_rng(seed)
    spec = env.spec
    idm = InverseDynamics(env, cfg)
    idm_trainer = Trainer(idm, cfg.fdm.lr)
    bc_trainer = Trainer(agent.policy, cfg.policy.lr)
    buffer = experience_buffer(spec.state_dim, cfg.buffer_experience)
    demo_s, demo_s2 = agent.demos

    def improve(idm_updates: int, bc_updates: int) -> None:
        for _ in range(idm_updates):
            s, a, s2 = buffer.sample(cfg.fdm.batch, rng)
            idm_trainer.step(
                nn.functional.cross_entropy(
                    idm(
                        torch.as_tensor(s, dtype=torch.float32),
                        torch.as_tensor(s2, dtype=torch.float32),
                    ),
                    torch.as_tensor(a),
                )
            )
        labels = idm.label(demo_s, demo_s2)
        for _ in range(bc_updates):
            idx = rng.integers(0, len(demo_s), size=cfg.policy.batch)
            bc_trainer.step(action_loss(agent.policy, demo_s[idx], labels[idx]))

    s = env.reset(seed=seed)
    for _ in range(cfg.explore_steps):
        a = int(rng.integers(spec.num_actions))
        s2, _, terminated, truncated = env.step(a)
        buffer.add(s, a, s2)
        s = env.reset() if terminated or truncated else s2
    improve(cfg.explore_fit_updates, cfg.offline_updates)
    seeds = eval_seeds(seed, cfg.eval_episodes)
    curve = Curve()
    curve.add(0, evaluate(eval_env, agent.policy.act, cfg.eval_episodes, seeds), 0.0, 0)
    s = env.reset(seed=seed)
    for t in range(1, steps + 1):
        a = agent.policy.act(s)
        s2, _, terminated, truncated = env.step(a)
        buffer.add(s, a, s2)
        s = env.reset() if terminated or truncated else s2
        if t % cfg.t_update == 0:
            improve(cfg.t_update, cfg.policy_batch_updates)
        if t % cfg.eval_every == 0:
            curve.add(t, evaluate(eval_env, agent.policy.act, cfg.eval_episodes, seeds), 0.0, 0)
    return Result(curve, steps, 0, cfg.explore_steps)
