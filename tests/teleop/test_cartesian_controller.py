"""StepGate (the cartesian_controller's logic without ROS): steps, clamping, refusals, watchdog."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from taspl_core.robot import CartesianStepper
from taspl_core.robot.step_gate import RejectedStep, StepGate
from taspl_core.robot.steps import CONTINUOUS_ACTION
from taspl_msgs.msg import StepCommand
from taspl_sim.tasks.registry import make_task
from taspl_sim.tasks.world import TaskWorld

PERIOD = 0.05
STALE = 3 * PERIOD


def start_q_of(task_name: str) -> np.ndarray:
    world = TaskWorld(make_task(task_name))
    world.reset(np.random.default_rng(0))
    return world.joint_positions()


@pytest.fixture
def start_q() -> np.ndarray:
    return start_q_of("car_balance")


def gate_for(task_name: str = "car_balance") -> StepGate:
    task = make_task(task_name)
    stepper = CartesianStepper(task.workspace, PERIOD)
    return StepGate(
        stepper, task.actions, task.steps, STALE, resync_tolerance=0.05, delta_tolerance=1e-6
    )


def tool(gate: StepGate, q: np.ndarray) -> np.ndarray:
    return gate.stepper.kin.fk(q).position


def test_steps_move_the_tool_by_their_deltas(start_q) -> None:
    gate = gate_for()
    actions = gate.actions
    gate.joint_state(start_q, 0.0)
    p0 = tool(gate, start_q)
    t, q = 0.0, start_q
    for a in (4, 4, 3, 1, 0, 4):  # +2, +2, +1, -1, -2, +2 cm on z
        t += PERIOD
        gate.joint_state(q, t)  # an ideal arm: it is where it was told to be
        result = gate.step(a, actions[a], t)
        q = result.q
        assert not result.clamped
    np.testing.assert_allclose(tool(gate, q) - p0, [0.0, 0.0, 0.04], atol=5e-4)
    assert gate.resyncs == 1 and not gate.holding


def test_a_step_beyond_the_workspace_is_clamped(start_q) -> None:
    gate = gate_for()
    upper_z = gate.stepper.workspace.upper[2]
    t, q, result = 0.0, start_q, None
    for _ in range(12):  # 12 x 2 cm up from the middle of a 14 cm range
        t += PERIOD
        gate.joint_state(q, t)
        result = gate.step(4, gate.actions[4], t)
        q = result.q
    assert result.clamped
    assert result.target[2] == pytest.approx(upper_z)
    assert tool(gate, q)[2] == pytest.approx(upper_z, abs=5e-4)
    assert gate.stepper.workspace.contains(result.target)


@pytest.mark.parametrize(
    ("action", "delta", "key"),
    [
        (5, (0.0, 0.0, 0.0), "bad_action"),
        (CONTINUOUS_ACTION - 1, (0.0, 0.0, 0.0), "bad_action"),
        (-1, (0.0, 0.0, 0.0), "bad_action"),
        (4, (0.0, 0.0, float("nan")), "bad_delta"),
        (4, (0.0, 0.0, float("inf")), "bad_delta"),
        (4, (0.0, 0.0, 0.5), "bad_delta"),  # not what action 4 means
        (CONTINUOUS_ACTION, (0.0, 0.0, 0.021), "bad_delta"),  # past the car's 2 cm
        (CONTINUOUS_ACTION, (0.0, 0.0, -0.021), "bad_delta"),
        (CONTINUOUS_ACTION, (0.0, 0.0, 0.02 + 2e-6), "bad_delta"),  # past the tolerance
        (CONTINUOUS_ACTION, (0.0, 0.0, 1e308), "bad_delta"),
        (CONTINUOUS_ACTION, (0.0, 0.0, float("nan")), "bad_delta"),
        (CONTINUOUS_ACTION, (0.005, 0.0, 0.0), "bad_delta"),  # the car steps along z only
    ],
)
def test_bad_steps_are_refused_and_move_nothing(start_q, action, delta, key) -> None:
    gate = gate_for()
    gate.joint_state(start_q, 0.0)
    gate.step(2, gate.actions[2], 0.0)
    q_before, target_before = gate.stepper.q.copy(), gate.stepper.target.copy()
    with pytest.raises(RejectedStep) as err:
        gate.step(action, np.array(delta), 0.01)
    assert err.value.key == key
    np.testing.assert_array_equal(gate.stepper.q, q_before)
    np.testing.assert_array_equal(gate.stepper.target, target_before)


def test_continuous_steps_move_the_tool_by_their_delta_within_the_tasks_box(start_q) -> None:
    """A CONTINUOUS step moves the target by its own delta, one no discrete action has; the
    puck's disc takes 1.4 cm diagonally (inside 1.5 cm) and refuses 1.7 cm, where each of
    its axes alone is within reach."""
    gate = gate_for()
    gate.joint_state(start_q, 0.0)
    before = gate.step(2, gate.actions[2], 0.0).target  # synced: action 2 stays
    result = gate.step(CONTINUOUS_ACTION, np.array([0.0, 0.0, 0.0137]), 0.01)
    np.testing.assert_allclose(result.target - before, [0.0, 0.0, 0.0137], atol=1e-12)

    result = gate.step(CONTINUOUS_ACTION, np.array([0.0, 0.0, -0.02 - 5e-7]), 0.02)
    np.testing.assert_allclose(result.target - before, [0.0, 0.0, -0.0063 - 5e-7], atol=1e-12)

    puck = gate_for("object_pulling")
    puck.joint_state(start_q_of("object_pulling"), 0.0)
    before = puck.step(0, puck.actions[0], 0.0).target
    result = puck.step(CONTINUOUS_ACTION, np.array([-0.009, 0.011, 0.0]), 0.01)
    assert not result.clamped
    np.testing.assert_allclose(result.target - before, [-0.009, 0.011, 0.0], atol=1e-12)
    with pytest.raises(RejectedStep, match="no continuous step"):
        puck.step(CONTINUOUS_ACTION, np.array([0.012, 0.012, 0.0]), 0.02)
    disc = puck.steps
    assert disc.error(np.array([0.01, 0.01, 0.0]), 1e-6) == ""
    assert "no continuous step" in disc.error(np.array([0.012, 0.012, 0.0]), 1e-6)
    assert "no continuous step" in disc.error(np.array([0.0, 0.0, 0.001]), 1e-6)  # z is fixed
    np.testing.assert_allclose(disc.delta(disc.action([0.003, -0.011, 0.0])), [0.003, -0.011, 0])
    np.testing.assert_allclose(np.linalg.norm(disc.delta([1.0, 1.0])), 0.015)  # the disc's edge
    # one-to-one: every box action its own step, the corners too (a clip would merge them)
    box = np.random.default_rng(0).uniform(-1.0, 1.0, (1000, 2))
    box = np.concatenate([box, [[1.0, 1.0], [-1.0, 1.0], [1.0, -1.0], [-1.0, -1.0]]])
    np.testing.assert_allclose(disc.action(disc.delta(box)), box, atol=1e-9)
    assert StepCommand.CONTINUOUS == CONTINUOUS_ACTION


def test_never_commands_from_stale_joint_states(start_q) -> None:
    gate = gate_for()
    assert gate.step(4, gate.actions[4], 0.0) is None  # nothing received yet: it waits
    assert gate.holding and gate.hold_reason == "joint_states stale"
    result = gate.joint_state(start_q, 0.05)  # ... and runs on the first fresh state
    assert result is not None and not gate.holding
    np.testing.assert_allclose(result.target - tool(gate, start_q), [0, 0, 0.02], atol=1e-4)
    assert gate.step(4, gate.actions[4], STALE + 0.05) is not None  # at the limit: still fresh
    assert gate.step(4, gate.actions[4], STALE + 0.06) is None  # too old: waits again
    q_before = gate.stepper.q.copy()
    assert gate.watchdog(2 * STALE + 0.07) is None  # already holding
    assert gate.dropped_stale == 1  # it waited too long: dropped, nothing moved
    assert gate.joint_state(start_q, 2 * STALE + 0.08) is None
    np.testing.assert_array_equal(gate.stepper.q, q_before)


def test_a_newer_step_replaces_one_still_waiting(start_q) -> None:
    gate = gate_for()
    assert gate.step(4, gate.actions[4], 0.0) is None
    assert gate.step(0, gate.actions[0], 0.01) is None
    result = gate.joint_state(start_q, 0.02)
    np.testing.assert_allclose(result.target - tool(gate, start_q), [0, 0, -0.02], atol=1e-4)
    assert gate.dropped_stale == 1


def test_watchdog_holds_once_and_a_new_step_restarts_from_the_measured_joints(start_q) -> None:
    gate = gate_for()
    assert gate.holding  # nothing commanded yet
    gate.joint_state(start_q, 0.0)
    q = gate.step(4, gate.actions[4], 0.0).q
    assert not gate.holding
    gate.joint_state(q, 0.1)
    assert gate.watchdog(0.1) is None
    assert gate.watchdog(0.2) == "no step command"
    assert gate.watchdog(0.25) is None  # one report per hold
    gate.joint_state(start_q, 0.3)  # meanwhile the arm was put back (an episode reset)
    q2 = gate.step(4, gate.actions[4], 0.3).q
    assert gate.resyncs == 2 and not gate.holding
    # the new command starts from where the arm is, not from the old target
    np.testing.assert_allclose(tool(gate, q2) - tool(gate, start_q), [0, 0, 0.02], atol=5e-4)
    assert gate.watchdog(0.3 + STALE + 0.01) == "joint_states stale"


def test_measured_joints_far_from_the_last_command_resync(start_q) -> None:
    gate = gate_for()
    gate.joint_state(start_q, 0.0)
    q = gate.step(2, gate.actions[2], 0.0).q
    gate.joint_state(q, 0.05)
    gate.step(2, gate.actions[2], 0.05)
    assert gate.resyncs == 1
    moved = q.copy()
    moved[0] += 0.2
    gate.joint_state(moved, 0.1)
    result = gate.step(2, gate.actions[2], 0.1)
    assert gate.resyncs == 2
    # within one period's speed limits of the measured joints
    assert np.all(np.abs(result.q - moved) <= gate.stepper.max_delta + 1e-9)


def test_a_clock_that_jumps_back_holds_and_restarts_from_the_arm(start_q) -> None:
    gate = gate_for()
    gate.joint_state(start_q, 50.0)
    gate.step(4, gate.actions[4], 50.0)
    gate.joint_state(start_q, 0.0)  # the simulator reset the arm, and its clock to 0
    assert gate.watchdog(0.0) == "no step command"
    q = gate.step(4, gate.actions[4], 0.0).q
    assert gate.resyncs == 2
    # +2 cm from the arm's start again, not +4 cm from the old target
    np.testing.assert_allclose(tool(gate, q) - tool(gate, start_q), [0, 0, 0.02], atol=5e-4)


def test_lockstep_step_waits_for_the_joint_states_of_its_own_stamp(start_q) -> None:
    """Delivery order does not matter in lockstep: a step stamped t is computed from the
    joint states stamped t, even when the previous period's are still the newest."""
    task = make_task("car_balance")
    gate = StepGate(
        CartesianStepper(task.workspace, PERIOD),
        task.actions,
        task.steps,
        STALE,
        resync_tolerance=0.05,
        delta_tolerance=1e-6,
        lockstep=True,
    )
    moved = start_q + 0.01
    gate.joint_state(start_q, 0.0)
    assert gate.step(4, task.actions[4], PERIOD) is None  # the states of t=PERIOD are not in
    assert gate.joint_state(start_q, 0.0) is None  # a repeat of the old ones: still waiting
    result = gate.joint_state(moved, PERIOD)
    assert result is not None and gate.resyncs == 1
    fresh = gate_for()
    fresh.joint_state(moved, PERIOD)
    np.testing.assert_allclose(result.q, fresh.step(4, task.actions[4], PERIOD).q)
    # The next step, early again: waiting is no hold, so it goes on from its own last command
    # (no resync) exactly as if the joint states had come first.
    assert gate.step(3, task.actions[3], 2 * PERIOD) is None
    late = gate.joint_state(result.q, 2 * PERIOD)
    early = fresh.joint_state(result.q, 2 * PERIOD) or fresh.step(3, task.actions[3], 2 * PERIOD)
    assert gate.resyncs == 1
    np.testing.assert_array_equal(late.q, early.q)
    # An episode reset: the clock jumps past stale_after_s; the next step restarts from the
    # measured joints even though they are within resync_tolerance of the last command.
    reset_t = 2 * PERIOD + STALE + 1.0
    gate.joint_state(late.q + 0.001, reset_t)
    gate.step(2, task.actions[2], reset_t)
    assert gate.resyncs == 2
    assert gate.watchdog(100.0) is None and not gate.holding  # nothing goes stale in lockstep


def _burst_after_stall(gate: StepGate, q: np.ndarray) -> tuple[list[tuple[float, np.ndarray]], int]:
    """Five steps at the control rate, a 3 s stall, then a backlog of 17 steps 2 ms apart
    (as states queued during a stall arrive); the commands sent and the steps refused."""
    period, action = gate.stepper.control_period, 4
    delta = gate.actions[action]
    t, sent, refused = 0.0, [], 0
    for k in range(5 + 17):
        t += period if k < 5 else (3.0 if k == 5 else 0.002)
        gate.joint_state(q, t)  # an ideal arm: it is where it was told to be
        try:
            q = gate.step(action, delta, t).q
        except RejectedStep as exc:
            assert exc.key == "too_soon"
            refused += 1
            continue
        sent.append((t, q))
    return sent, refused


def test_joint_speed_is_limited_per_second_and_a_burst_runs_at_the_control_rate(start_q) -> None:
    task = make_task("car_balance")
    period = 0.01  # 2 cm a step at 100 Hz asks more than the joints can do: the budget binds
    limits = CartesianStepper(task.workspace, period).kin.speed_limits

    def speeds(sent: list[tuple[float, np.ndarray]]) -> np.ndarray:
        return np.array(
            [np.abs(q1 - q0) / (t1 - t0) for (t0, q0), (t1, q1) in itertools.pairwise(sent)]
        )

    for min_interval in (0.0, 0.8 * period):
        gate = StepGate(
            CartesianStepper(task.workspace, period),
            task.actions,
            task.steps,
            3 * period,
            resync_tolerance=0.05,
            delta_tolerance=1e-6,
            min_interval_s=min_interval,
        )
        sent, refused = _burst_after_stall(gate, start_q)
        v = speeds(sent)
        assert np.all(v <= limits * (1 + 1e-6)), (v / limits).max()
        assert (v / limits).max() > 0.9  # the limit was what bound the motion
        burst = [t for t, _ in sent if t > 3.0]
        if min_interval:
            assert np.all(np.diff(burst) >= min_interval - 1e-9) and len(burst) <= 5
            assert refused == 17 - len(burst) >= 12
        else:
            assert refused == 0 and len(burst) == 17
