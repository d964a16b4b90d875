"""The closed-form experts solve their tasks; the simulated teacher corrects as documented."""

from __future__ import annotations

import numpy as np
import pytest

from taspl_core.algorithms.teachers import EXPERTS, make_teacher
from taspl_core.envs.gym_tasks import TaskEnv
from taspl_core.envs.run_config import TeacherConfig


@pytest.mark.parametrize(
    "env, floor",
    [("CartPole-v1", 500), ("MountainCar-v0", -130), ("Acrobot-v1", -120), ("LunarLander-v3", 200)],
)
def test_expert_solves_the_original_task(env, floor):
    e = TaskEnv(env)
    s, total, done = e.reset(seed=0), 0.0, False
    while not done:
        s, r, terminated, truncated = e.step(EXPERTS[env](s))
        total += r
        done = terminated or truncated
    assert total >= floor


def _cartpole_teacher(variant="original", **cfg):
    env, original = TaskEnv("CartPole-v1", variant), TaskEnv("CartPole-v1")
    return make_teacher(env, original, TeacherConfig(**cfg), np.random.default_rng(0))


def test_teacher_is_silent_when_the_agent_does_what_the_expert_does():
    teacher = _cartpole_teacher(p0=1.0, beta=0.0)
    s = np.array([0.0, 0.0, 0.05, 0.0])  # pole leans right: the expert pushes right (1)
    assert not teacher(s, 1).any()
    assert teacher.corrections == 0


def test_teacher_asks_for_the_expert_motion_per_dimension():
    teacher = _cartpole_teacher(p0=1.0, beta=0.0)
    s = np.array([0.0, 0.0, 0.05, 0.0])
    h = teacher(s, 0)  # agent pushes left
    assert h.tolist() == [0, 1, 0, -1]  # faster to the right, pole rotating back
    assert teacher.corrections == 1


def test_teacher_in_a_changed_env_still_asks_for_the_original_motion():
    teacher = _cartpole_teacher("fn", p0=1.0, beta=0.0)
    s = np.array([0.0, 0.0, 0.05, 0.0])
    assert teacher(s, 1).tolist() == [0, 1, 0, -1]  # "right" pushes left there
    assert not teacher(s, 0).any()


def test_teacher_in_a_stronger_env_accepts_the_best_the_agent_can_do():
    # Doubled force: pushing right overshoots the original motion, but no action is closer.
    teacher = _cartpole_teacher("fd", p0=1.0, beta=0.0)
    s = np.array([0.0, 0.0, 0.05, 0.0])
    assert not teacher(s, 1).any()
    assert teacher(s, 0).tolist() == [0, 1, 0, -1]


def test_feedback_probability_decays_and_silences_the_teacher():
    teacher = _cartpole_teacher(p0=0.8, beta=0.01)
    assert teacher.probability() == pytest.approx(0.8)
    s = np.array([0.0, 0.0, 0.05, 0.0])
    given = [teacher(s, 0).any() for _ in range(1000)]
    assert 0.3 < np.mean(given[:50]) < 0.95
    assert not any(given[700:])
    assert teacher.probability() == pytest.approx(0.8 * np.exp(-10.0))


def test_dead_band_hides_small_differences():
    teacher = _cartpole_teacher(p0=1.0, beta=0.0, dead_band=100.0)
    assert not teacher(np.array([0.0, 0.0, 0.05, 0.0]), 0).any()
