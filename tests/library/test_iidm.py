"""The IIDM picks the right action on hand-made cases, with the true model and a learned one."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
import torch

from taspl_core.envs.gym_tasks import TaskEnv
from taspl_core.method.agent import iidm_for
from taspl_core.method.iidm import IIDM, fixed_prior, keep_unobserved, true_model
from taspl_core.method.models import ForwardModel
from taspl_core.method.settings import AgentConfig
from taspl_core.method.task_spec import TaskSpec

# A 2-D toy task: o = position, u = "effort"; next state = s + EFFECT[a].
EFFECT = np.array([[1.0, 0.0], [1.0, 5.0], [0.0, 0.0], [-1.0, 0.0]])
TOY = TaskSpec(
    name="toy",
    state_names=("o", "u"),
    observed=(0,),
    num_actions=4,
    e_o=(1.0,),
    weights=(1.0, 1.0),
)


def toy_model(s: np.ndarray) -> np.ndarray:
    return s + EFFECT


def test_null_prior_keep_u_prefers_the_action_that_leaves_u_alone():
    iidm = IIDM(TOY, toy_model, null_prior=keep_unobserved(TOY))
    assert iidm(np.array([0.0, 0.0]), np.array([1.0])) == 0


def test_fixed_prior_u0_picks_the_action_that_reaches_it():
    iidm = IIDM(TOY, toy_model, null_prior=fixed_prior(np.array([5.0])))
    assert iidm(np.array([0.0, 0.0]), np.array([1.0])) == 1


def test_mask_in_w_ignores_the_unobserved_dim():
    # With u masked out, actions 0 and 1 tie on o; argmin keeps the first.
    iidm = IIDM(TOY, toy_model, weights=np.array([1.0, 0.0]), null_prior=fixed_prior([5.0]))
    costs = iidm.costs(np.array([0.0, 0.0]), np.array([1.0]))
    assert costs[0] == costs[1] == 0.0
    assert iidm(np.array([0.0, 0.0]), np.array([-1.0])) == 3


def test_infeasible_target_gives_the_closest_reachable_state():
    iidm = IIDM(TOY, toy_model, null_prior=keep_unobserved(TOY))
    assert iidm(np.array([0.0, 0.0]), np.array([100.0])) == 0
    assert iidm(np.array([0.0, 0.0]), np.array([-100.0])) == 3


def test_weights_of_wrong_dimension_are_refused_with_the_state_names():
    with pytest.raises(ValueError, match=r"expected \(2,\).*'o', 'u'"):
        IIDM(TOY, toy_model, weights=np.ones(3), null_prior=keep_unobserved(TOY))


def test_null_prior_of_wrong_dimension_is_refused():
    iidm = IIDM(TOY, toy_model, null_prior=fixed_prior(np.zeros(2)))
    with pytest.raises(ValueError, match=r"n\(s\) returned shape \(2,\), expected \(1,\)"):
        iidm(np.zeros(2), np.zeros(1))


def test_missing_null_prior_is_refused():
    with pytest.raises(ValueError, match="need a null-space prior"):
        IIDM(TOY, toy_model)


def test_true_cartpole_model_pushes_towards_the_desired_velocity():
    env = TaskEnv("CartPole-v1")
    iidm = IIDM(env.spec, true_model(env.true_dynamics(), 2))
    s = np.array([0.0, 0.0, 0.02, 0.0])
    assert iidm(s, s + np.array([0.0, 0.3, 0.0, -0.5])) == 1  # faster right, pole back
    assert iidm(s, s + np.array([0.0, -0.3, 0.0, 0.5])) == 0


def test_true_model_in_negated_force_variant_flips_the_action():
    env = TaskEnv("CartPole-v1", "fn")
    iidm = IIDM(env.spec, true_model(env.true_dynamics(), 2))
    s = np.array([0.0, 0.0, 0.02, 0.0])
    assert iidm(s, s + np.array([0.0, 0.3, 0.0, -0.5])) == 0


def test_numpy_forward_matches_torch_and_scores_all_actions_at_once():
    torch.manual_seed(0)
    fdm = ForwardModel(4, 3, (16, 16), (1.0, 1.0, 0.1, 1.0), (0.02, 0.2, 0.02, 0.3))
    s = np.array([0.1, -0.2, 0.03, 0.4])
    with torch.no_grad():
        ref = fdm(torch.tensor(np.repeat(s[None], 3, 0), dtype=torch.float32), torch.arange(3))
    np.testing.assert_allclose(fdm.predict_all(s), ref.numpy(), rtol=1e-5, atol=1e-6)


def test_the_argmin_is_over_the_actions_the_task_says_the_robot_can_take():
    """iidm_feasible: from s, action 3 (the closest to o_des) is one the robot cannot take
    (as the puck's tool step into the workspace's edge); the IIDM takes the next best."""
    spec = dataclasses.replace(
        TOY,
        null_prior=keep_unobserved(TOY),
        feasible=lambda s: np.array([True, True, True, s[0] < 0.5]),
    )
    s, o_des = np.array([1.0, 0.0]), np.array([-100.0])
    assert IIDM(spec, toy_model)(s, o_des) == 3  # off: every action
    assert IIDM(spec, toy_model, feasible=True)(s, o_des) == 2
    assert IIDM(spec, toy_model, feasible=True)(-s, o_des) == 3  # where it can
    assert iidm_for(spec, toy_model, AgentConfig(iidm_feasible=True))(s, o_des) == 2
    assert iidm_for(spec, toy_model, AgentConfig())(s, o_des) == 3
    with pytest.raises(ValueError, match="toy does not say which actions are feasible"):
        IIDM(TOY, toy_model, null_prior=keep_unobserved(TOY), feasible=True)
