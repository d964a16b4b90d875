"""Modified TIPS (thesis Alg. 7) and retraining its state-action policy in a new
environment from the task-space policy (Alg. 8).

Alg. 7 teaches TIPS's state-action policy pi_phi and, from the same
corrections, a task-space policy pi_o. Alg. 8 then retrains pi_phi in a changed
environment with no teacher: pi_o says where to go, the IIDM with the new FDM
says which action gets there, and that (s, a) pair is the label; the agent
executes pi_phi itself, so the retrained policy needs no FDM at run time.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from taspl_core.algorithms import piloting, tips
from taspl_core.algorithms.evaluation import Curve, eval_seeds, evaluate
from taspl_core.algorithms.piloting import Result
from taspl_core.algorithms.rollout import explore
from taspl_core.algorithms.teachers import StateSpaceTeacher
from taspl_core.envs.gym_tasks import TaskEnv
from taspl_core.envs.run_config import EnvDefaults
from taspl_core.method.agent import iidm_for
from taspl_core.method.buffers import action_buffer, demo_buffer
from taspl_core.method.dynamics import Dynamics
from taspl_core.method.models import (
    StateActionPolicy,
    TaskPolicy,
    Trainer,
    action_loss,
    policy_loss,
)


@dataclass
class Agent:
    pi_phi: StateActionPolicy
    pi_o: TaskPolicy


def new_policy(env: TaskEnv, cfg: EnvDefaults) -> Agent:
    """Both policies of the agent: pi_phi (acts) and pi_o (what pi_phi is retrained from)."""
    return Agent(tips.new_policy(env, cfg), piloting.new_policy(env, cfg))


def run(
    env: TaskEnv,
    eval_env: TaskEnv,
    agent: Agent,
    dynamics: Dynamics,
    teacher: StateSpaceTeacher | None,
    steps: int,
    cfg: EnvDefaults,
    seed: int,
) -> Result:
    """With a teacher: Alg. 7 (teach pi_phi and pi_o). Without: Alg. 8 (retrain pi_phi
    from pi_o through the IIDM). The curve evaluates pi_phi."""
    rng = np.random.default_rng(seed)
    spec = env.spec
    observed = np.asarray(spec.observed)
    e_o = np.asarray(spec.e_o)
    explore_steps = explore(env, dynamics, seed)
    iidm = iidm_for(spec, dynamics.model, cfg)
    d_actions = action_buffer(spec.state_dim, cfg.buffer_demo)
    d_obs = demo_buffer(spec.obs_dim, cfg.buffer_demo)
    phi_trainer = Trainer(agent.pi_phi, cfg.policy.lr)
    o_trainer = Trainer(agent.pi_o, cfg.policy.lr)
    seeds = eval_seeds(seed, cfg.eval_episodes)

    def update_phi(s: np.ndarray, a: int) -> None:
        d_actions.add(s, a)
        s_b, a_b = d_actions.sample(cfg.policy.batch - 1, rng)
        phi_trainer.step(action_loss(agent.pi_phi, np.vstack([s, s_b]), np.append(a, a_b)))

    curve = Curve()
    curve.add(0, evaluate(eval_env, agent.pi_phi.act, cfg.eval_episodes, seeds), 0.0, 0)
    corrections = window = 0
    s = env.reset(seed=seed)
    for t in range(1, steps + 1):
        o = s[observed]
        a = agent.pi_phi.act(s)
        if teacher is None:  # Alg. 8: label with pi_o through the IIDM, execute pi_phi
            update_phi(s, iidm(s, agent.pi_o.predict(o)))
            a = agent.pi_phi.act(s)
        else:  # Alg. 7
            h = teacher(s, a)
            if h.any():
                o_hat = o + h * e_o
                a = iidm(s, o_hat)
                update_phi(s, a)
                d_obs.add(o, o_hat)
                o_b, t_b = d_obs.sample(cfg.policy.batch - 1, rng)
                o_trainer.step(
                    policy_loss(agent.pi_o, np.vstack([o, o_b]), np.vstack([o_hat, t_b]))
                )
                corrections += 1
                window += 1
        s2, _, terminated, truncated = env.step(a)
        dynamics.observe(s, a, s2)
        if t % cfg.t_update == 0 and len(d_actions):
            for _ in range(cfg.policy_batch_updates):
                phi_trainer.step(
                    action_loss(agent.pi_phi, *d_actions.sample(cfg.policy.batch, rng))
                )
                if len(d_obs):
                    o_trainer.step(policy_loss(agent.pi_o, *d_obs.sample(cfg.policy.batch, rng)))
        s = env.reset() if terminated or truncated else s2
        if t % cfg.eval_every == 0:
            ret = evaluate(eval_env, agent.pi_phi.act, cfg.eval_episodes, seeds)
            curve.add(t, ret, window / cfg.eval_every, corrections)
            window = 0
    return Result(curve, steps, corrections, explore_steps)
