"""Offline TaSPL, BCO, ILPO and modified TIPS / Alg. 8 through the bench runner (fixed
seeds)."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from taspl_core.algorithms import ilpo
from taspl_core.algorithms.demonstrations import collect_state_demos
from taspl_core.bench.runner import RunSpec, Variant, run
from taspl_core.envs.gym_tasks import TaskEnv, env_defaults
from taspl_core.method.models import float_tensor


def _rows(algorithm: str, fdm: str, **overrides: int) -> dict[str, dict]:
    spec = RunSpec(algorithm, "CartPole-v1", fdm, 0, (Variant("fn"),), overrides).validate()
    return {r["variant"]: r for r in run(spec).rows}


@pytest.mark.learning
def test_offline_taspl_learns_from_state_only_demos_and_reuses_pi_o():
    rows = _rows("offline-taspl", "online", teach_steps=300, reuse_steps=300, eval_episodes=2)
    assert rows["original"]["final_return"] >= 475
    assert rows["fn"]["final_return"] >= 475
    assert rows["fn"]["reuse_corrections"] == 0 and rows["original"]["teach_corrections"] == 0


@pytest.mark.learning
def test_bco_clones_the_relabelled_demonstrations():
    rows = _rows("bco", "offline", teach_steps=100, reuse_steps=100, eval_episodes=2)
    assert rows["original"]["fdm"] == "idm"
    assert rows["original"]["final_return"] >= 475


@pytest.mark.learning
def test_alg8_retrains_the_state_action_policy_without_a_teacher():
    rows = _rows("modified-tips", "offline", teach_steps=800, reuse_steps=200, eval_episodes=2)
    assert rows["original"]["final_return"] >= 475
    assert int(rows["original"]["teach_corrections"]) > 0
    assert rows["fn"]["reuse_corrections"] == 0
    assert rows["fn"]["final_return"] >= 475


def _ilpo_fitted(seed: int = 0) -> tuple[ilpo.Agent, np.random.Generator]:
    env = TaskEnv("CartPole-v1")
    cfg = env_defaults("CartPole-v1")
    rng = np.random.default_rng(seed)
    torch.manual_seed(seed)
    return ilpo.fit(env, collect_state_demos(env, cfg.demo_steps, rng, 500), cfg, rng), rng


@pytest.mark.learning
def test_ilpo_imitates_from_state_only_demos_and_remaps_its_actions_in_fn():
    rows = _rows("ilpo", "offline", teach_steps=300, reuse_steps=300, eval_episodes=2)
    assert rows["original"]["fdm"] == "latent"
    assert rows["original"]["final_return"] >= 475
    assert rows["fn"]["final_return"] >= 475


@pytest.mark.learning
def test_ilpo_latent_policy_imitates_the_expert_in_latent_space():
    """Phase 1 alone, no action ever seen: on held-out demonstrations, the latent action
    p(z|s) picks is the one whose prediction lies nearest the expert's real next state
    (an untrained model agrees half the time, by chance)."""
    agent, rng = _ilpo_fitted()
    states, nexts = collect_state_demos(TaskEnv("CartPole-v1"), 300, rng, 7)
    agree = [
        agent.model.latent_action(s) == agent.model.nearest_latent(s, s2)
        for s, s2 in zip(states, nexts, strict=True)
    ]
    assert np.mean(agree) >= 0.9


@pytest.mark.learning
def test_ilpo_relearns_only_its_remapping_and_it_flips_under_negative_force():
    """In fn the same latent action (the same effect on the state) takes the other push: the
    remapping learned there names the opposite real action; G and p are left as taught."""
    cfg = env_defaults("CartPole-v1", eval_episodes=1)
    agent, rng = _ilpo_fitted()
    ilpo.run(TaskEnv("CartPole-v1"), TaskEnv("CartPole-v1"), agent, 300, cfg, 0)
    changed = ilpo.relearn(agent, TaskEnv("CartPole-v1", "fn"), cfg)
    taught = {k: v.clone() for k, v in changed.model.state_dict().items()}
    ilpo.run(TaskEnv("CartPole-v1", "fn"), TaskEnv("CartPole-v1", "fn"), changed, 300, cfg, 1)
    assert all(torch.equal(v, changed.model.state_dict()[k]) for k, v in taught.items())

    def real_action(remap: ilpo.ActionRemap, s: np.ndarray, z: int) -> int:
        with torch.no_grad():
            return int(remap(float_tensor(s)[None], torch.tensor([z]))[0].argmax())

    states = collect_state_demos(TaskEnv("CartPole-v1"), 300, rng, 7)[0]
    flipped = [
        real_action(agent.remap, s, z) != real_action(changed.remap, s, z)
        for s in states
        for z in (0, 1)
    ]
    assert np.mean(flipped) >= 0.9
