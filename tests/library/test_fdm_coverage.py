"""fdm_coverage: f fitted on random play against f fitted on the expert's play."""

from __future__ import annotations

import numpy as np
import pytest

from taspl_core.algorithms.rollout import dynamics_for
from taspl_core.bench.fdm_coverage import dim_errors, fit, main, phases, score, transitions
from taspl_core.envs.gym_tasks import TaskEnv, env_defaults


def test_transitions_record_every_step_and_where_episodes_end() -> None:
    env = TaskEnv("CartPole-v1")
    states, actions, nexts, ends = transitions(env, "random", 50, seed=3)
    assert states.shape == nexts.shape == (50, 4)
    assert set(actions) == {0, 1}
    assert ends.any() and not ends.all()  # random play drops the pole within 50 steps
    assert (transitions(env, "random", 50, seed=3)[1] == actions).all()
    expert_ends = transitions(env, "expert", 200, seed=3)[3]
    assert not expert_ends.any()  # the noisy expert keeps it up


def test_the_true_model_scores_no_error_and_names_every_action() -> None:
    env = TaskEnv("CartPole-v1")
    true_f = dynamics_for(env, "true", env_defaults("CartPole-v1"), np.random.default_rng(0))
    accuracy, error = score(env, true_f, transitions(env, "random", 200, seed=5))
    assert accuracy == 1.0
    assert error < 1e-6


@pytest.mark.learning
def test_f_from_random_play_errs_where_the_lunarlander_expert_goes() -> None:
    """Random play crashes within seconds; the expert hovers, lands and rests. f fitted on
    the first predicts the second far worse than f fitted on as many of the expert's steps
    (5 seeds of `fdm_coverage`: 2.9-11.8 against 0.5-1.0 delta_scale units)."""
    env = TaskEnv("LunarLander-v3")
    held_out = transitions(env, "expert", 1000, seed=10_000)
    _, from_random = score(env, fit(env, "random", 0), held_out)
    _, from_expert = score(env, fit(env, "expert", 0), held_out)
    assert from_random > 3 * from_expert


def test_an_unknown_env_is_refused_with_the_valid_ones(capsys) -> None:
    with pytest.raises(SystemExit) as err:
        main(["--env", "Nope-v0"])
    assert err.value.code == 2
    assert "CartPole-v1" in capsys.readouterr().err


def test_phases_split_each_episode_in_thirds_and_the_true_model_errs_on_no_dim() -> None:
    ends = np.array([0, 0, 0, 0, 0, 1, 0, 0, 1, 0, 0, 0], dtype=bool)
    np.testing.assert_array_equal(phases(ends), [0, 0, 1, 1, 2, 2, 0, 1, 2, 0, 1, 2])
    env = TaskEnv("CartPole-v1")
    true_f = dynamics_for(env, "true", env_defaults("CartPole-v1"), np.random.default_rng(0))
    errors = dim_errors(env, true_f, transitions(env, "random", 30, seed=5))
    assert errors.shape == (30, 4) and errors.max() < 1e-6


def test_the_robot_tasks_are_measured_too(capsys) -> None:
    """`--env` takes every bench task, the puck included (its table per dim and phase)."""
    args = ["--env", "taspl/CarBalance-v0", "--seeds", "1", "--steps", "60"]
    assert main([*args, "--explore-steps", "100"]) == 0
    out = capsys.readouterr().out
    assert "| random | first third |" in out and "| x | xdot |" in out


def test_explore_steps_fits_f_on_fewer_steps_with_as_many_passes() -> None:
    """`--explore-steps N`: f fitted on N random steps, with the env's passes over them."""
    dynamics = fit(TaskEnv("CartPole-v1"), "random", 0, explore_steps=50)
    assert len(dynamics.buffer) == 50
    cfg = env_defaults("CartPole-v1")
    assert dynamics.cfg.explore_fit_updates == cfg.explore_fit_updates * 50 // cfg.explore_steps
