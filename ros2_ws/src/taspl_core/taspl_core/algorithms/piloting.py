"""Interactive TaSPL / PILOTING (thesis Alg. 6, appendix B Alg. 1).

The teacher corrects the observation, o_hat = o + h * e_o; pi_o is updated at
once on that pair and every T steps on a batch of D; the IIDM turns the desired
next observation into an action with the current FDM. Without a teacher the
same loop is the reuse of Alg. 1 lines 3, 11, 13-15, 20: pi_o frozen, only f
keeps learning.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from taspl_core.buffers import demo_buffer
from taspl_core.config import EnvDefaults
from taspl_core.dynamics import Dynamics
from taspl_core.evaluation import Curve, eval_seeds, evaluate
from taspl_core.gym_tasks import TaskEnv
from taspl_core.iidm import IIDM
from taspl_core.models import TaskPolicy, Trainer, policy_loss
from taspl_core.teachers import StateSpaceTeacher


@dataclass
class Result:
    curve: Curve
    steps: int
    corrections: int
    explore_steps: int


def new_policy(env: TaskEnv, cfg: EnvDefaults) -> TaskPolicy:
    spec = env.spec
    obs_scale = [env.task.state_scale[i] for i in spec.observed]
    return TaskPolicy(spec.obs_dim, cfg.policy.layers, obs_scale, spec.e_o)


def run(
    env: TaskEnv,
    eval_env: TaskEnv,
    policy: TaskPolicy,
    dynamics: Dynamics,
    teacher: StateSpaceTeacher | None,
    steps: int,
    cfg: EnvDefaults,
    seed: int,
) -> Result:
    """Teach (with `teacher`) or reuse (without) pi_o for `steps` environment steps."""
    rng = np.random.default_rng(seed)
    spec = env.spec
    observed = np.asarray(spec.observed)
    e_o = np.asarray(spec.e_o)
    explore_steps = dynamics.explore(seed)
    iidm = IIDM(spec, dynamics.model)
    demos = demo_buffer(spec.obs_dim, cfg.buffer_demo)
    trainer = Trainer(policy, cfg.policy.lr)
    seeds = eval_seeds(seed, cfg.eval_episodes)

    def act(s: np.ndarray) -> int:
        return iidm(s, policy.predict(s[observed]))

    curve = Curve()
    curve.add(0, evaluate(eval_env, act, cfg.eval_episodes, seeds), 0.0, 0)
    corrections = window = 0
    s = env.reset(seed=seed)
    for t in range(1, steps + 1):
        o = s[observed]
        o_des = policy.predict(o)
        if teacher is not None:
            h = teacher(s, iidm(s, o_des))
            if h.any():
                o_des = o + h * e_o
                demos.add(o, o_des)
                o_b, t_b = demos.sample(cfg.policy.batch - 1, rng)
                trainer.step(policy_loss(policy, np.vstack([o, o_b]), np.vstack([o_des, t_b])))
                corrections += 1
                window += 1
        a = iidm(s, o_des)
        s2, _, terminated, truncated = env.step(a)
        dynamics.observe(s, a, s2)
        if teacher is not None and t % cfg.t_update == 0 and len(demos):
            for _ in range(cfg.policy_batch_updates):
                trainer.step(policy_loss(policy, *demos.sample(cfg.policy.batch, rng)))
        s = env.reset() if terminated or truncated else s2
        if t % cfg.eval_every == 0:
            ret = evaluate(eval_env, act, cfg.eval_episodes, seeds)
            curve.add(t, ret, window / cfg.eval_every, corrections)
            window = 0
    return Result(curve, steps, corrections, explore_steps)
