"""Each named modification changes the physics as the thesis states; --set and bad input."""

from __future__ import annotations

import numpy as np
import pytest
from gymnasium.envs.box2d import lunar_lander

from taspl_core.envs.gym_tasks import TASKS, TaskEnv, parse_sets, resolve_params

CARTPOLE = {
    "mph": ("masspole", 0.05),
    "mpd": ("masspole", 0.2),
    "mch": ("masscart", 0.5),
    "mcd": ("masscart", 2.0),
    "lh": ("length", 0.25),
    "ld": ("length", 1.0),
    "fh": ("force_mag", 5.0),
    "fd": ("force_mag", 20.0),
    "fn": ("force_mag", -10.0),
}


@pytest.mark.parametrize("variant", list(CARTPOLE))
def test_cartpole_variant_sets_the_parameter_and_its_derived_constants(variant):
    key, value = CARTPOLE[variant]
    u = TaskEnv("CartPole-v1", variant).unwrapped
    assert getattr(u, key) == value
    assert u.total_mass == pytest.approx(u.masspole + u.masscart)
    assert u.polemass_length == pytest.approx(u.masspole * u.length)


def test_every_variant_of_every_task_is_listed_in_the_thesis_families():
    assert set(TASKS["CartPole-v1"].variants) == set(CARTPOLE)
    assert set(TASKS["MountainCar-v0"].variants) == {"fn"}
    assert set(TASKS["Pendulum-v1"].variants) == {"mph", "mpd", "fh", "fd", "fn"}
    assert set(TASKS["Acrobot-v1"].variants) == {"mh", "mv1", "mv2", "fh", "fd", "fn"}
    assert set(TASKS["LunarLander-v3"].variants) == {"mh", "md", "sh", "sd", "sn"}


def test_negated_force_reverses_the_push_in_cartpole_and_mountaincar():
    s = np.array([0.0, 0.0, 0.0, 0.0])
    right = TaskEnv("CartPole-v1").true_dynamics()(s, np.array([1]))[0]
    right_fn = TaskEnv("CartPole-v1", "fn").true_dynamics()(s, np.array([1]))[0]
    assert right[1] > 0 > right_fn[1]
    m = np.array([-0.5, 0.0])
    assert TaskEnv("MountainCar-v0").unwrapped.force == 0.001
    assert TaskEnv("MountainCar-v0", "fn").unwrapped.force == -0.001
    up = TaskEnv("MountainCar-v0").true_dynamics()(m, np.array([2]))[0]
    up_fn = TaskEnv("MountainCar-v0", "fn").true_dynamics()(m, np.array([2]))[0]
    assert up[1] > up_fn[1]


def test_pendulum_variants():
    assert TaskEnv("Pendulum-v1", "mph").unwrapped.m == 0.75
    assert TaskEnv("Pendulum-v1", "mpd").unwrapped.m == 1.5
    assert TaskEnv("Pendulum-v1", "fh").env_action(4)[0] == pytest.approx(1.5)
    assert TaskEnv("Pendulum-v1", "fd").env_action(4)[0] == pytest.approx(3.0)
    assert TaskEnv("Pendulum-v1", "fn").env_action(4)[0] == pytest.approx(-2.0)
    s = np.array([1.0, 0.0, 0.0])  # upright, still
    w = TaskEnv("Pendulum-v1").true_dynamics()(s, np.array([4]))[0][2]
    w_fd = TaskEnv("Pendulum-v1", "fd").true_dynamics()(s, np.array([4]))[0][2]
    w_fn = TaskEnv("Pendulum-v1", "fn").true_dynamics()(s, np.array([4]))[0][2]
    assert w_fd == pytest.approx(1.5 * w) and w_fn == pytest.approx(-w)


@pytest.mark.parametrize(
    "variant, m1, m2, torque",
    [
        ("mh", 0.75, 0.75, 1.0),
        ("mv1", 0.8, 1.2, 1.0),
        ("mv2", 1.2, 0.8, 1.0),
        ("fh", 1.0, 1.0, 0.75),
        ("fd", 1.0, 1.0, 1.5),
        ("fn", 1.0, 1.0, -1.0),
    ],
)
def test_acrobot_variants(variant, m1, m2, torque):
    u = TaskEnv("Acrobot-v1", variant).unwrapped
    assert (m1, m2) == (u.LINK_MASS_1, u.LINK_MASS_2)
    assert list(u.AVAIL_TORQUE) == [-torque, 0.0, torque]


@pytest.mark.parametrize(
    "variant, key, value",
    [
        ("mh", "MAIN_ENGINE_POWER", 10.0),
        ("md", "MAIN_ENGINE_POWER", 16.0),
        ("sh", "SIDE_ENGINE_POWER", 0.4),
        ("sd", "SIDE_ENGINE_POWER", 0.9),
        ("sn", "SIDE_ENGINE_POWER", -0.6),
    ],
)
def test_lunarlander_variant_changes_engine_power_only_while_it_steps(variant, key, value):
    env = TaskEnv("LunarLander-v3", variant)
    assert env.params[key] == value
    seen = {}
    real_step = lunar_lander.LunarLander.step

    def spy(self, action):
        seen[key] = getattr(lunar_lander, key)
        return real_step(self, action)

    lunar_lander.LunarLander.step = spy
    try:
        env.reset(seed=0)
        env.step(2 if key.startswith("MAIN") else 1)
    finally:
        lunar_lander.LunarLander.step = real_step
    assert seen[key] == value
    assert getattr(lunar_lander, key) == TASKS["LunarLander-v3"].params[key]


def test_main_engine_power_changes_the_lander_motion():
    def vy_after_main(variant):
        env = TaskEnv("LunarLander-v3", variant)
        env.reset(seed=3)
        return env.step(2)[0][3]

    assert vy_after_main("mh") < vy_after_main("original") < vy_after_main("md")


@pytest.mark.parametrize(
    "env, continuous",
    [(e, None) for e, t in TASKS.items() if t.has_true_dynamics]
    + [
        (e, True)
        for e, t in TASKS.items()
        if t.has_true_dynamics and t.action_box > t.spec.action_dim
    ],
)
def test_true_dynamics_reproduces_the_environment_step(env, continuous):
    e = TaskEnv(env, continuous=continuous)
    dyn = e.true_dynamics()
    rng = np.random.default_rng(0)
    s = e.reset(seed=1)
    for _ in range(30):
        if e.spec.continuous:
            a = rng.uniform(-1.0, 1.0, e.spec.action_dim)
        else:
            a = int(rng.integers(e.spec.num_actions))
        predicted = dyn(s, np.array([a]))[0]
        s2, _, terminated, truncated = e.step(a)
        np.testing.assert_allclose(predicted, s2, atol=1e-5)
        s = e.reset() if terminated or truncated else s2


def test_set_overrides_any_listed_parameter_on_top_of_a_variant():
    u = TaskEnv("CartPole-v1", "fn", parse_sets(["masspole=1.5"])).unwrapped
    assert (u.masspole, u.force_mag) == (1.5, -10.0)
    assert u.polemass_length == pytest.approx(1.5 * 0.5)


def test_bad_names_list_the_valid_choices():
    with pytest.raises(ValueError, match="valid: CartPole-v1, MountainCar-v0"):
        resolve_params("CartPole-v0")
    with pytest.raises(ValueError, match="valid: original, mph, mpd"):
        resolve_params("CartPole-v1", "mass")
    with pytest.raises(ValueError, match="valid: masspole, masscart, length, force_mag"):
        resolve_params("CartPole-v1", overrides={"mass": 1.0})
    with pytest.raises(ValueError, match="KEY=VALUE"):
        parse_sets(["masspole"])
    with pytest.raises(ValueError, match="not a number"):
        parse_sets(["masspole=heavy"])
    with pytest.raises(ValueError, match="no true FDM"):
        TaskEnv("LunarLander-v3").true_dynamics()
