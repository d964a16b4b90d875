"""Car balancing physics: the thread tilts the track, the variants change what a step does."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from taspl_sim.tasks import car_balance
from taspl_sim.tasks.expert import run_expert
from tests.sim.conftest import hold, world

UP, DOWN = 4, 0


def _tilt(variant: str, action: int, ticks: int = 3) -> np.ndarray:
    """From a level track with the car at the centre, step the tool `ticks` times, then wait."""
    w = world("car_balance", variant, start_range=(0.0, 0.0))
    w.reset(np.random.default_rng(0))
    for _ in range(ticks):
        w.step_action(action)
    return hold(w, 6)


def test_level_track_holds_the_car() -> None:
    s = _tilt("nominal", 2, ticks=1)
    assert abs(s[2]) < 0.01 and abs(s[0]) < 0.01


def test_pulling_up_lifts_end_b_and_the_car_rolls_to_a() -> None:
    up, down = _tilt("nominal", UP), _tilt("nominal", DOWN)
    assert up[2] > 0.05 and up[1] < -0.05
    assert down[2] < -0.05 and down[1] > 0.05


def test_push_variant_reverses_the_effect_of_a_tool_motion() -> None:
    nominal, push = _tilt("nominal", UP), _tilt("push", UP)
    assert np.sign(push[1]) == -np.sign(nominal[1]) != 0
    assert np.sign(push[2]) == -np.sign(nominal[2]) != 0


def test_moved_pivot_needs_larger_motions() -> None:
    """Same tool step, smaller tilt: the lever to the thread is 1.5x longer."""
    nominal, moved = _tilt("nominal", UP, ticks=2), _tilt("pivot_moved", UP, ticks=2)
    assert 0 < moved[2] < 0.8 * nominal[2]
    assert car_balance.VARIANTS["pivot_moved"].lever == pytest.approx(
        1.5 * car_balance.VARIANTS["nominal"].lever
    )


def test_the_thread_only_pulls() -> None:
    """Tool lowered past the taut range (bypassing the workspace): the track rests on its stop
    and the thread goes slack; it never pushes the track down."""
    w = world("car_balance")
    w.reset(np.random.default_rng(0))
    w.stepper.workspace = type(w.stepper.workspace)(lower=(0.5, 0, 0.15), upper=(0.5, 0, 0.65))
    for _ in range(15):
        w.step_action(DOWN)
    s = hold(w, 10)
    g = w.task.geometry
    assert s[2] == pytest.approx(-g.tilt_limit, abs=0.01)
    length = w.data.ten_length[mujoco.mj_name2id(w.model, mujoco.mjtObj.mjOBJ_TENDON, "link")]
    assert length < g.link_length - 0.1


def test_tool_range_is_within_contract_and_keeps_the_thread_taut() -> None:
    for variant in car_balance.VARIANTS:
        ws = car_balance.CarBalanceTask(variant).workspace
        assert car_balance.Z_RANGE[0] <= ws.lower[2] < ws.upper[2] <= car_balance.Z_RANGE[1]


@pytest.mark.parametrize("variant", sorted(car_balance.VARIANTS))
def test_the_expert_balances_the_car(variant: str) -> None:
    """The expert, through the env's own actions and the true FDM, centres the car and stops it."""
    w = world("car_balance", variant)
    for seed in (0, 1):
        result = run_expert(w, np.random.default_rng(seed), dead_band=0.005)
        assert result["success"], (variant, seed, result["states"][-1])
        assert result["return"] > -200
        assert abs(result["states"][0, 0]) >= 0.15


def test_reward_and_success() -> None:
    task = car_balance.CarBalanceTask()
    assert task.reward(np.array([0.01, 0.01, 0.1, 0.0])) == 0.0
    assert task.success(np.array([0.01, -0.02, 0.0, 0.0]))
    assert task.reward(np.array([0.05, 0.0, 0.0, 0.0])) == -1.0
    assert not task.success(np.array([0.0, 0.05, 0.0, 0.0]))


def test_expert_direction_points_to_the_centre() -> None:
    assert car_balance.expert_direction(np.array([0.2, 0.0, 0, 0])).tolist() == [-1, -1]
    assert car_balance.expert_direction(np.array([-0.2, 0.0, 0, 0])).tolist() == [1, 1]
    assert car_balance.expert_direction(np.array([0.001, 0.0, 0, 0]), 0.01).tolist() == [0, 0]
