"""TIPS (thesis Alg. 3, Jauhri et al. 2020): the interactive state-action baseline.

The teacher corrects the state, s_hat = s + h * e; the IIDM translates that into
an action with the FDM; the state-action policy pi_s is trained on (s, a) by
cross-entropy, at once on each correction and every T steps on a batch of D.
In a changed environment pi_s is what is reused, so it needs the teacher again.
"""

from __future__ import annotations

import numpy as np

from taspl_core.algorithms.evaluation import Curve, eval_seeds, evaluate
from taspl_core.algorithms.piloting import Result
from taspl_core.algorithms.rollout import explore
from taspl_core.algorithms.teachers import StateSpaceTeacher
from taspl_core.envs.gym_tasks import TaskEnv
from taspl_core.envs.run_config import EnvDefaults
from taspl_core.method.agent import iidm_for
from taspl_core.method.buffers import action_buffer
from taspl_core.method.dynamics import Dynamics
from taspl_core.method.models import StateActionPolicy, Trainer, action_loss


def new_policy(env: TaskEnv, cfg: EnvDefaults) -> StateActionPolicy:
    return StateActionPolicy(
        env.spec.state_dim, env.spec.num_actions, cfg.policy.layers, env.task.state_scale
    )


def run(
    env: TaskEnv,
    eval_env: TaskEnv,
    policy: StateActionPolicy,
    dynamics: Dynamics,
    teacher: StateSpaceTeacher | None,
    steps: int,
    cfg: EnvDefaults,
    seed: int,
) -> Result:
    """Teach pi_s with `teacher` for `steps` steps (without one, just execute it)."""
    rng = np.random.default_rng(seed)
    spec = env.spec
    observed = np.asarray(spec.observed)
    e_o = np.asarray(spec.e_o)
    explore_steps = explore(env, dynamics, seed)
    iidm = iidm_for(spec, dynamics.model, cfg)
    demos = action_buffer(spec.state_dim, cfg.buffer_demo)
    trainer = Trainer(policy, cfg.policy.lr)
    seeds = eval_seeds(seed, cfg.eval_episodes)

    curve = Curve()
    curve.add(0, evaluate(eval_env, policy.act, cfg.eval_episodes, seeds), 0.0, 0)
    corrections = window = 0
    s = env.reset(seed=seed)
    for t in range(1, steps + 1):
        a = policy.act(s)
        if teacher is not None:
            h = teacher(s, a)
            if h.any():
                a = iidm(s, s[observed] + h * e_o)
                demos.add(s, a)
                s_b, a_b = demos.sample(cfg.policy.batch - 1, rng)
                trainer.step(action_loss(policy, np.vstack([s, s_b]), np.append(a, a_b)))
                corrections += 1
                window += 1
        s2, _, terminated, truncated = env.step(a)
        dynamics.observe(s, a, s2)
        if teacher is not None and t % cfg.t_update == 0 and len(demos):
            for _ in range(cfg.policy_batch_updates):
                trainer.step(action_loss(policy, *demos.sample(cfg.policy.batch, rng)))
        s = env.reset() if terminated or truncated else s2
        if t % cfg.eval_every == 0:
            ret = evaluate(eval_env, policy.act, cfg.eval_episodes, seeds)
            curve.add(t, ret, window / cfg.eval_every, corrections)
            window = 0
    return Result(curve, steps, corrections, explore_steps)
