"""ILPO (Edwards et al. 2019), a second offline baseline: imitating latent policies.

Phase 1, offline, from the state-only demonstrations: a latent forward model
G(s, z) predicts the state change under each of k latent actions (k = the
env's number of actions) and a latent policy p(z|s) weighs them. G learns from
the error of its best latent action (the min over z), p from the error of the
expectation sum_z p(z|s) G(s, z) with G held fixed. Which latent action is which
real one is unknown until the agent acts.

Phase 2, online: the agent acts (80 % greedy, 20 % random, as ILPO's reference
code), labels each transition with the latent action whose prediction lies
nearest to what happened, and learns an action remapping (s, z) -> a by
cross-entropy. Acting greedily: z = argmax p(z|s), a = argmax remap(s, z).

In a changed environment G and p are kept and only the remapping is learned
anew there: ILPO's counterpart of TaSPL relearning f under a frozen pi_o.
"""

from __future__ import annotations

import copy
from dataclasses import dataclass

import numpy as np
import torch
from torch import nn

from taspl_core.algorithms.evaluation import Curve, eval_seeds, evaluate
from taspl_core.algorithms.piloting import Result
from taspl_core.envs.gym_tasks import TaskEnv
from taspl_core.envs.run_config import EnvDefaults
from taspl_core.method.buffers import RingBuffer
from taspl_core.method.models import Trainer, float_tensor, mlp

RANDOM_ACTION_FRAC = 0.2
"""Share of random actions while the remapping learns (ILPO's reference code: 0.2)."""


class LatentModel(nn.Module):
    """G(s, z) for every latent z at once, and the latent policy p(z|s)."""

    def __init__(self, env: TaskEnv, cfg: EnvDefaults):
        super().__init__()
        dim, k = env.spec.state_dim, env.spec.num_actions
        self.generator = mlp(dim + k, cfg.fdm.layers, dim)
        self.policy = mlp(dim, cfg.policy.layers, k)
        self.register_buffer("scale", float_tensor(env.task.state_scale))
        self.register_buffer("delta", float_tensor(env.task.delta_scale))
        self.register_buffer("eye", torch.eye(k))

    def changes(self, s: torch.Tensor) -> torch.Tensor:
        """(batch, k, dim): the predicted s' - s under each latent action, in delta units."""
        x = (s / self.scale)[:, None, :].expand(-1, len(self.eye), -1)
        z = self.eye.expand(len(s), -1, -1)
        return self.generator(torch.cat([x, z], dim=-1))

    def loss(self, s: torch.Tensor, s2: torch.Tensor) -> torch.Tensor:
        """ILPO's min loss (trains G) plus its expectation loss (trains p, G held fixed)."""
        target = (s2 - s) / self.delta
        pred = self.changes(s)
        min_loss = ((pred - target[:, None, :]) ** 2).sum(-1).min(dim=1).values
        probs = torch.softmax(self.policy(s / self.scale), dim=-1)
        expected = (probs[..., None] * pred.detach()).sum(dim=1)
        return min_loss.mean() + ((expected - target) ** 2).sum(-1).mean()

    @torch.no_grad()
    def nearest_latent(self, s: np.ndarray, s2: np.ndarray) -> int:
        """The latent action whose predicted next state is closest to the observed s2."""
        s_t = float_tensor(s)[None]
        err = ((self.changes(s_t)[0] - (float_tensor(s2) - s_t[0]) / self.delta) ** 2).sum(-1)
        return int(err.argmin())

    @torch.no_grad()
    def latent_action(self, s: np.ndarray) -> int:
        """The latent action the demonstrator most likely took in s."""
        return int(self.policy(float_tensor(s)[None] / self.scale)[0].argmax())


class ActionRemap(nn.Module):
    """(s, z) -> logits of the real action that produces latent action z in s."""

    def __init__(self, env: TaskEnv, cfg: EnvDefaults):
        super().__init__()
        dim, k = env.spec.state_dim, env.spec.num_actions
        self.net = mlp(dim + k, cfg.policy.layers, env.spec.num_actions)  # real actions
        self.register_buffer("scale", float_tensor(env.task.state_scale))
        self.register_buffer("eye", torch.eye(k))

    def forward(self, s: torch.Tensor, z: torch.Tensor) -> torch.Tensor:
        return self.net(torch.cat([s / self.scale, self.eye[z.long()]], dim=-1))


@dataclass
class Agent:
    """What ILPO carries from one environment to the next: G and p; a remap per env."""

    model: LatentModel
    remap: ActionRemap

    @torch.no_grad()
    def act(self, s: np.ndarray) -> int:
        """Greedy: the real action that the remapping says produces p's latent action."""
        z = torch.tensor([self.model.latent_action(s)])
        return int(self.remap(float_tensor(s)[None], z)[0].argmax())


def fit(
    env: TaskEnv, demos: tuple[np.ndarray, np.ndarray], cfg: EnvDefaults, rng: np.random.Generator
) -> Agent:
    """Phase 1: G and p from the (s, s') demonstrations; the remapping still untrained."""
    model = LatentModel(env, cfg)
    trainer = Trainer(model, cfg.fdm.lr)
    s, s2 = float_tensor(demos[0]), float_tensor(demos[1])
    for _ in range(cfg.offline_updates):
        idx = torch.as_tensor(rng.integers(0, len(s), size=cfg.policy.batch))
        trainer.step(model.loss(s[idx], s2[idx]))
    return Agent(model, ActionRemap(env, cfg))


def relearn(agent: Agent, env: TaskEnv, cfg: EnvDefaults) -> Agent:
    """A copy of `agent` for a changed environment: G and p kept, a fresh remapping."""
    return Agent(copy.deepcopy(agent.model), ActionRemap(env, cfg))


def run(
    env: TaskEnv, eval_env: TaskEnv, agent: Agent, steps: int, cfg: EnvDefaults, seed: int
) -> Result:
    """Phase 2: act, label each transition with its nearest latent action, learn the remap."""
    rng = np.random.default_rng(seed)
    spec = env.spec
    trainer = Trainer(agent.remap, cfg.policy.lr)
    labelled = RingBuffer(
        cfg.buffer_experience, [(spec.state_dim,), (), ()], [np.float64, np.int64, np.int64]
    )
    seeds = eval_seeds(seed, cfg.eval_episodes)
    curve = Curve()
    curve.add(0, evaluate(eval_env, agent.act, cfg.eval_episodes, seeds), 0.0, 0)
    s = env.reset(seed=seed)
    for t in range(1, steps + 1):
        if rng.random() < RANDOM_ACTION_FRAC:
            a = int(rng.integers(spec.num_actions))
        else:
            a = agent.act(s)
        s2, _, terminated, truncated = env.step(a)
        labelled.add(s, a, agent.model.nearest_latent(s, s2))
        s = env.reset() if terminated or truncated else s2
        if t % cfg.t_update == 0:
            for _ in range(cfg.t_update):
                states, actions, latents = labelled.sample(cfg.policy.batch, rng)
                logits = agent.remap(float_tensor(states), torch.as_tensor(latents))
                trainer.step(nn.functional.cross_entropy(logits, torch.as_tensor(actions)))
        if t % cfg.eval_every == 0:
            curve.add(t, evaluate(eval_env, agent.act, cfg.eval_episodes, seeds), 0.0, 0)
    return Result(curve, steps, 0, 0)
