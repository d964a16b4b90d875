"""A working car agent's models in seconds, for tests that need one executing: pi_o fitted to
the expert's state demonstrations (offline TaSPL) and f from the learner's own N_e random
steps (the car's explore phase). Teaching with the oracle, as bench does, takes minutes."""

from __future__ import annotations

import numpy as np
import torch

from taspl_core.algorithms import offline_taspl
from taspl_core.algorithms.demonstrations import collect_state_demos
from taspl_core.bench.dynamics_change import Stream
from taspl_core.envs.gym_tasks import TaskEnv, env_defaults
from taspl_core.method.agent import PilotingAgent, torch_seeded

CAR = "taspl/CarBalance-v0"


def quick_car_agent(seed: int) -> PilotingAgent:
    """The learner's car agent, made as the node makes it, explored, executing: one torch
    thread, as bench's workers use, and seeded weights, so nothing that ran before in the
    process changes the models."""
    torch.set_num_threads(1)
    env, cfg = TaskEnv(CAR), env_defaults(CAR)
    agent = PilotingAgent.create(
        env.spec, env.task.state_scale, env.task.delta_scale, cfg, seed, mode="execute"
    )
    demos = collect_state_demos(env, cfg.demo_steps, np.random.default_rng(seed), 500 + seed)
    with torch_seeded(seed):  # pi_o's first weights from the seed, not from earlier tests
        policy = offline_taspl.fit_policy(env, demos, cfg, np.random.default_rng(seed))
    agent.adopt(policy=policy)
    stream = Stream(env, agent, seed)
    stream.run_for(cfg.explore_steps * stream.dt)
    assert agent.mode == "execute", agent.mode
    return agent
