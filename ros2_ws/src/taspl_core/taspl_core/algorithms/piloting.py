"""Interactive TaSPL / PILOTING (thesis Alg. 6, appendix B Alg. 1), on a Gymnasium task.

The loop drives the one agent (`method.agent.PilotingAgent`) that the robot's
learner node drives, so this benchmark measures what the robot runs. Per step:
evaluate (every `eval_every` steps), act (pi_o proposes o_des, the teacher may
correct it, o_hat = o + h * e_o, and the IIDM picks the action with f), step
the environment, learn (f from (s, a, s') every T steps, pi_o at once on a
correction and every T steps on a batch of D). Without a teacher the same loop
is the reuse of Alg. 1 lines 3, 11, 13-15, 20: pi_o frozen, only f learns.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from taspl_core.algorithms.evaluation import Curve, eval_seeds, evaluate
from taspl_core.algorithms.rollout import rollout
from taspl_core.algorithms.teachers import StateSpaceTeacher
from taspl_core.envs.gym_tasks import TaskEnv
from taspl_core.envs.run_config import EnvDefaults
from taspl_core.method.agent import PilotingAgent, new_task_policy
from taspl_core.method.dynamics import Dynamics
from taspl_core.method.models import TaskPolicy


@dataclass
class Result:
    curve: Curve
    steps: int
    corrections: int
    explore_steps: int


def new_policy(env: TaskEnv, cfg: EnvDefaults) -> TaskPolicy:
    return new_task_policy(env.spec, env.task.state_scale, cfg)


def explore(agent: PilotingAgent, env: TaskEnv, seed: int) -> int:
    """The initial FDM phase of the offline strategies: the agent's own explore mode (random
    actions into E; after N_e, f fitted and the mode switched) stepped through `env`."""
    if agent.mode != "explore":
        return 0
    n = agent.cfg.explore_steps
    for _, _, s2, done in rollout(env, lambda s: agent.act(s).action, n, seed):
        agent.observe(s2)
        if done:
            agent.end_episode()
    return n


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
    mode = "teach" if teacher is not None else "relearn_dynamics"
    agent = PilotingAgent(env.spec, policy, dynamics, cfg, np.random.default_rng(seed), mode)
    explore_steps = explore(agent, env, seed)
    seeds = eval_seeds(seed, cfg.eval_episodes)

    curve = Curve()
    curve.add(0, evaluate(eval_env, agent.decide, cfg.eval_episodes, seeds), 0.0, 0)
    window = 0
    s = env.reset(seed=seed)
    for t in range(1, steps + 1):
        h = proposal = None
        if teacher is not None:
            proposal = agent.propose(s)
            h = teacher(s, proposal.action)
        decision = agent.act(s, h, proposal)
        window += decision.corrected
        s2, _, terminated, truncated = env.step(decision.action)
        agent.observe(s2)
        agent.learn()
        if terminated or truncated:
            agent.end_episode()
            s = env.reset()
        else:
            s = s2
        if t % cfg.eval_every == 0:
            ret = evaluate(eval_env, agent.decide, cfg.eval_episodes, seeds)
            curve.add(t, ret, window / cfg.eval_every, agent.corrections)
            window = 0
    if agent.mode == "teach":  # the teacher leaves, as in the learner: f as it executes
        agent.set_mode("execute")
    return Result(curve, steps, agent.corrections, explore_steps)
