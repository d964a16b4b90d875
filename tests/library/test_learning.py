"""Fixed-seed learning on CartPole: PILOTING learns, its pi_o is reused in CartPoleEnv_fn
with no corrections, while the TIPS policy reused there fails without them."""

from __future__ import annotations

import copy

import numpy as np
import pytest
import torch

from taspl_core.algorithms import piloting, tips
from taspl_core.algorithms.rollout import dynamics_for
from taspl_core.algorithms.teachers import make_teacher
from taspl_core.envs.gym_tasks import TaskEnv, env_defaults

ENV = "CartPole-v1"
SEED = 0
TEACH_STEPS = 800


def _teach(algo, seed: int = SEED):
    torch.manual_seed(seed)
    cfg = env_defaults(ENV, teach_steps=TEACH_STEPS, eval_episodes=2)
    env, rng = TaskEnv(ENV), np.random.default_rng(seed)
    dyn = dynamics_for(env, "offline", cfg, rng)
    teacher = make_teacher(env, TaskEnv(ENV), cfg.teacher, np.random.default_rng(seed + 1))
    policy = algo.new_policy(env, cfg)
    result = algo.run(env, TaskEnv(ENV), policy, dyn, teacher, cfg.teach_steps, cfg, seed)
    return cfg, policy, dyn, result, rng


def _reuse(algo, cfg, policy, dyn, rng, steps: int):
    changed = TaskEnv(ENV, "fn")
    new_dyn = dynamics_for(changed, "offline", cfg, rng, init_from=dyn.fdm)
    return algo.run(
        changed, TaskEnv(ENV, "fn"), copy.deepcopy(policy), new_dyn, None, steps, cfg, SEED + 1000
    )


@pytest.mark.learning
def test_piloting_learns_cartpole_and_reuses_it_with_the_force_negated():
    cfg, policy, dyn, teach, rng = _teach(piloting)
    assert teach.curve.steps_to(475) is not None, teach.curve.returns
    assert teach.curve.final() >= 475
    reuse = _reuse(piloting, cfg, policy, dyn, rng, steps=100)
    assert reuse.corrections == 0
    assert reuse.curve.steps_to(475) is not None, reuse.curve.returns


@pytest.mark.learning
def test_tips_policy_reused_with_the_force_negated_fails_without_corrections():
    cfg, policy, dyn, teach, rng = _teach(tips)
    assert teach.curve.final() >= 475, teach.curve.returns
    reuse = _reuse(tips, cfg, policy, dyn, rng, steps=100)
    assert reuse.corrections == 0
    assert max(reuse.curve.returns) < 100, reuse.curve.returns
