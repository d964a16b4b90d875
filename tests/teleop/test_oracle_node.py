"""The oracle node: exactly one Correction per TaskState, stamped like it, seeded, goal-ward."""

from __future__ import annotations

import numpy as np
import pytest
from diagnostic_msgs.msg import DiagnosticArray

from taspl_core.algorithms.oracle_teacher import SimulatedTeacher
from taspl_msgs.msg import Correction, TaskState
from taspl_sim.tasks import car_balance, object_pulling
from tests.teleop.helpers import CAR_NAMES, LOCKSTEP, PUCK_NAMES, state, status, wait_status

pytestmark = pytest.mark.graph

SEED, P0, BETA = 5, 0.6, 0.01


def run_oracle(
    graph, states: list[TaskState], pub=None, *args: str
) -> tuple[list[Correction], dict[str, str], object]:
    """Start an oracle and send it `states` on a new publisher - or, given `pub` that sent
    them before, let the oracle get them from its transient-local history, as a late joiner.
    What it answered and its last status; the oracle is stopped afterwards."""
    proc = graph.spawn(
        [
            "oracle",
            "--ros-args",
            "-p",
            f"seed:={SEED}",
            "-p",
            f"p0:={P0}",
            "-p",
            f"beta:={BETA}",
            "-p",
            "status_period_s:=0.1",
            *args,
        ]
    )
    proc.wait_for_log("oracle teacher")
    late = pub is not None
    if pub is None:
        pub = graph.publisher(TaskState, "/taspl/state", LOCKSTEP)  # as the tracker in lockstep
    # Transient-local, as the oracle publishes: an answer sent before this subscription has
    # matched the oracle's publisher (a DDS start-up race, seen once in CI) still arrives.
    with (
        graph.subscription(Correction, "/taspl/correction", LOCKSTEP) as corrections,
        graph.subscription(DiagnosticArray, "/diagnostics") as diags,
    ):
        graph.wait_for_subscribers(pub)
        graph.wait_until(lambda: graph.node.count_publishers("/taspl/correction") > 0, 20, "pub")
        for msg in states if not late else ():
            pub.publish(msg)
        graph.wait_until(lambda: len(corrections) >= len(states), 30, "all the answers")
        wait_status(graph, diags, "oracle", "answered", str(len(states)))
        answered, last_status = list(corrections), status(diags, "oracle")
    assert proc.stop() == 0
    graph.processes.remove(proc)  # stopped on purpose: not a death the graph should report
    return answered, last_status, pub


def expected(expert, band, states: list[TaskState], seed: int = SEED) -> np.ndarray:
    teacher = SimulatedTeacher(expert, band, P0, BETA, seed)
    return np.array([teacher(np.asarray(m.s)) for m in states])


def test_one_answer_per_state_towards_the_goal_and_the_same_for_the_same_seed(graph) -> None:
    rng = np.random.default_rng(1)
    states = [
        state(i, [rng.uniform(-0.3, 0.3), rng.uniform(-0.2, 0.2), 0.0, 0.0], CAR_NAMES)
        for i in range(1, 81)
    ]
    answers, last, pub = run_oracle(graph, states)
    assert len(answers) == len(states)
    assert last["rejected"] == "0" and last["expert"] == "car_balance"
    assert [a.header.stamp.sec for a in answers] == list(range(1, 81))
    assert all(a.source == "oracle" and a.header.frame_id == "world" for a in answers)
    h = np.array([list(a.h) for a in answers])
    band = (0.25 * car_balance.E_O[0], 0.25 * car_balance.E_O[1])
    np.testing.assert_array_equal(h, expected(car_balance.expert_difference, band, states))
    given = h.any(axis=1)
    assert 0 < given.sum() < len(states)  # silent on some states (all zeros), not on all
    for msg, hi in zip(states, h, strict=True):
        if hi[0]:
            assert hi[0] == -np.sign(msg.s[0])  # towards the centre
    # A second oracle with the same seed, started after the states went out: it gets them
    # all from the publisher's transient-local history and answers them the same way.
    again, _, _ = run_oracle(graph, states, pub)
    assert [list(a.h) for a in again] == h.tolist()


def test_puck_states_and_bad_states(graph) -> None:
    path = object_pulling.REFERENCE.points
    puck = [state(i, [*path[10 * i], 0.24, 0.3], PUCK_NAMES) for i in range(1, 11)]
    bad_nan = state(11, [float("nan"), 0.0, 0.24, 0.3], PUCK_NAMES)
    bad_dims = state(12, [0.1, 0.0, 0.0, 0.0], ["a", "b", "c", "d"])
    answers, last, _ = run_oracle(graph, [*puck, bad_nan, bad_dims])
    assert last["rejected"] == "2" and last["expert"] == "object_pulling"
    assert [a.header.stamp.sec for a in answers] == list(range(1, 13))
    h = np.array([list(a.h) for a in answers])
    band = (0.25 * object_pulling.E_O[0], 0.25 * object_pulling.E_O[1])
    # The NaN state still took its draw, so the reference teacher sees it too.
    want = expected(object_pulling.expert_difference, band, puck)
    np.testing.assert_array_equal(h[:10], want)
    assert h[:10].any()
    np.testing.assert_array_equal(h[10:], [[0, 0], [0, 0]])  # bad states: zeros, still answered


def test_any_task_state_with_a_configured_expert(graph) -> None:
    """expert:=module:function with custom_e_o: the oracle judges states of no known task."""
    names = ["pos", "vel", "a", "b"]
    rng = np.random.default_rng(4)
    states = [state(i, [*rng.uniform(-0.3, 0.3, 2), 0.0, 0.0], names) for i in range(1, 21)]
    answers, last, _ = run_oracle(
        graph,
        states,
        None,
        "-p",
        "expert:=taspl_sim.tasks.car_balance:expert_difference",
        "-p",
        "custom_e_o:=[0.1, 0.1]",
    )
    assert last["rejected"] == "0"
    band = (0.25 * 0.1, 0.25 * 0.1)
    want = expected(car_balance.expert_difference, band, states)
    np.testing.assert_array_equal(np.array([list(a.h) for a in answers]), want)
