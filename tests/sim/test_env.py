"""The Gymnasium environments: API, determinism, the true-FDM hook and the tracker's measurement."""

from __future__ import annotations

import gymnasium as gym
import mujoco
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import taspl_sim.tasks  # noqa: F401 - registers the ids
from taspl_core.bench.runner import RunSpec
from taspl_core.envs.gym_tasks import TaskEnv
from taspl_sim.tasks import ENV_IDS, VARIANTS

CASES = [(task, v) for task, variants in VARIANTS.items() for v in variants]


@pytest.mark.filterwarnings("ignore:.*Box observation space m")
@pytest.mark.parametrize("task,variant", CASES)
def test_env_passes_gymnasium_checks(task: str, variant: str) -> None:
    env = gym.make(ENV_IDS[task], variant=variant, episode_seconds=2.0)
    check_env(env.unwrapped, skip_render_check=True)
    s, info = env.reset(seed=0)
    spec = env.unwrapped.task_spec
    assert s.shape == (spec.state_dim,) and info["o"].tolist() == s[list(spec.observed)].tolist()
    assert spec.num_actions == env.action_space.n == len(spec.action_values)
    steps, done = 0, False
    while not done:
        s, _, term, trunc, info = env.step(env.action_space.sample())
        steps += 1
        done = term or trunc
    assert steps <= 40 and "episode_metric" in info


@pytest.mark.parametrize("task", sorted(VARIANTS))
def test_same_seed_same_episode(task: str) -> None:
    def episode(seed: int) -> np.ndarray:
        env = gym.make(ENV_IDS[task])
        s, _ = env.reset(seed=seed)
        out = [s]
        for a in np.random.default_rng(seed).integers(env.action_space.n, size=30):
            out.append(env.step(int(a))[0])
        return np.array(out)

    np.testing.assert_array_equal(episode(4), episode(4))
    assert not np.array_equal(episode(4)[0], episode(5)[0])


@pytest.mark.parametrize("task", sorted(VARIANTS))
def test_true_dynamics_is_the_env_step(task: str) -> None:
    env = gym.make(ENV_IDS[task]).unwrapped
    s, _ = env.reset(seed=1)
    rng = np.random.default_rng(1)
    for _ in range(10):
        a = int(rng.integers(env.action_space.n))
        predicted = env.true_dynamics(np.stack([s, s]), np.array([a, 0]))
        nxt = env.step(a)[0]
        np.testing.assert_allclose(predicted[0], nxt, atol=1e-9)
        s = nxt


@pytest.mark.filterwarnings("ignore:.*Box observation space m")
@pytest.mark.parametrize("task", sorted(VARIANTS))
def test_continuous_steps_move_the_tool_by_their_own_step(task: str) -> None:
    """`continuous=True`: a Box of the task's steps, a step no discrete action has moves the
    tool by it, the true dynamics take box actions, and the discrete steps as box actions
    give the discrete env's episode (to rounding: a step through its box action)."""
    env = gym.make(ENV_IDS[task], continuous=True, episode_seconds=2.0).unwrapped
    check_env(env, skip_render_check=True)
    steps, spec = env.task.steps, env.task_spec
    assert spec.continuous and env.action_space.shape == (steps.dim,) == (spec.action_dim,)
    s, _ = env.reset(seed=3)
    a = np.full(steps.dim, 0.37)
    predicted = env.true_dynamics(s[None], a[None])[0]
    before = env.world.stepper.target.copy()
    nxt = env.step(a)[0]
    np.testing.assert_allclose(predicted, nxt, atol=1e-9)
    moved = env.world.stepper.target - before  # the tool's target: the servos follow it
    assert not any(np.allclose(moved, d, atol=1e-4) for d in env.task.actions)
    np.testing.assert_allclose(moved, steps.delta(a), atol=1e-9)
    with pytest.raises(ValueError, match="not in"):
        env.step(np.full(steps.dim, 1.5))

    discrete = gym.make(ENV_IDS[task]).unwrapped
    boxed = gym.make(ENV_IDS[task], continuous=True).unwrapped
    indices = np.random.default_rng(0).integers(len(env.task.actions), size=20)
    as_box = steps.action(env.task.actions[indices])
    for e in (discrete, boxed):
        e.reset(seed=2)
    for i, b in zip(indices, as_box, strict=True):
        np.testing.assert_allclose(discrete.step(int(i))[0], boxed.step(b)[0], atol=1e-9)

    bench_env = TaskEnv(ENV_IDS[task], continuous=True)  # what `bench --iidm cem` steps
    assert bench_env.spec.action_dim == steps.dim and bench_env.unwrapped.world.continuous
    RunSpec("piloting", ENV_IDS[task], "offline", 0, overrides={"iidm": "cem"}).validate()


@pytest.mark.parametrize("task,variant", CASES)
def test_measurement_from_poses_matches_mujoco(task: str, variant: str) -> None:
    """What the tracker computes from body poses equals MuJoCo's own state (positions)."""
    env = gym.make(ENV_IDS[task], variant=variant).unwrapped
    env.reset(seed=2)
    w = env.world
    rng = np.random.default_rng(2)
    for _ in range(20):
        s = env.step(int(rng.integers(env.action_space.n)))[0]
        poses = {
            b: (w.data.body(b).xpos.copy(), w.data.body(b).xquat.copy())
            for b in env.task.tracked_bodies
        }
        m = env.task.measure(poses)
        derived = [dst for dst, _ in env.task.velocity_of]
        measured = [i for i in range(len(s)) if i not in derived]
        np.testing.assert_allclose(m[measured], s[measured], atol=1e-9)
        assert np.all(np.isnan(m[derived]))


def test_render_gives_an_image() -> None:
    env = gym.make(ENV_IDS["car_balance"], render_mode="rgb_array")
    env.reset(seed=0)
    try:
        frame = env.render()
    except mujoco.FatalError as exc:
        pytest.skip(f"no OpenGL here: {exc}")
    assert frame.shape == (480, 640, 3) and frame.std() > 0
