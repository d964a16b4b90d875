"""A robot that stood still (method/stalls): the IIDM does not repeat, from the state it stood
still in, the action that left it there (stall_escape); and the test the change detector
uses to skip such ticks (change_still)."""

from __future__ import annotations

import numpy as np
import pytest

from taspl_core.graph.learner_setup import learner_agent
from taspl_core.method.stalls import StallGuard, stood_still

S = np.array([0.55, 0.0, 0.20, 0.0])  # the puck, the tool 0.20 m from it
DELTA = np.array([0.002, 0.002, 0.01, 0.05])


def _agent(escape: float, **overrides):
    settings = {"stall_escape": escape, "explore_steps": 0, "detect_dynamics_change": False}
    agent, _ = learner_agent("object_pulling", overrides=settings | overrides, mode="execute")
    return agent


def test_a_robot_stood_still_when_no_dim_moved_past_the_tolerance() -> None:
    assert stood_still(S, S, DELTA, 0.1)
    assert stood_still(S, S + 0.09 * DELTA, DELTA, 0.1)
    assert not stood_still(S, S + np.array([0.0, 0.0, 0.0, 0.2 * 0.05]), DELTA, 0.1)  # phi
    assert not stood_still(S, S + 0.09 * DELTA, DELTA, 0.05)


def test_the_guard_names_the_action_only_while_the_state_has_not_moved() -> None:
    guard = StallGuard(_agent(0.1).spec, 0.1)
    assert guard.excluded(S, DELTA) is None  # nothing taken yet
    guard.took(S, 3)
    assert guard.excluded(S, DELTA) == 3
    assert guard.excluded(S + np.array([0.0, 0.0, 0.01, 0.0]), DELTA) is None  # d moved a step
    assert guard.excluded(S, None) is None  # no learned f: no steps to compare in
    guard.forget()
    assert guard.excluded(S, DELTA) is None
    off = StallGuard(guard.spec, 0.0)
    off.took(S, 3)
    assert off.excluded(S, DELTA) is None


@pytest.mark.parametrize("escape", [0.0, 0.1])
def test_a_world_that_ignores_the_action_gets_another_one(escape: float) -> None:
    """The IIDM is deterministic: in a state the world holds, it picks one action for good,
    unless stall_escape leaves out the one that just did nothing (then the next best)."""
    agent = _agent(escape)
    first = agent.act(S).action
    agent.observe(S)  # the world held the state
    second = agent.act(S).action
    agent.observe(S)
    assert (second != first) if escape else (second == first)
    costs = agent.iidm.costs(S, agent.policy.predict(S[:2])).copy()
    costs[~agent.spec.feasible(S)] = np.inf  # the puck's YAML: among the steps it can take
    if escape:  # the next best, not any other
        assert second == int(np.argsort(costs)[1]) and first == int(np.argmin(costs))
    agent.end_episode()  # a reset follows: nothing to leave out
    assert agent.act(S).action == first


def test_the_evaluation_escapes_stalls_as_execute_does_without_touching_the_agent() -> None:
    agent = _agent(0.1)
    first = agent.decide(S)
    assert agent.decide(S) != first  # evaluate() stepped a world that held the state
    assert agent.act(S).action == first  # the agent's own decisions have their own guard


def test_bad_stall_escape_is_one_line() -> None:
    with pytest.raises(ValueError, match="stall_escape is at least 0 steps"):
        _agent(-1.0)
    with pytest.raises(ValueError, match="stall_escape is for the discrete IIDM"):
        _agent(0.1, iidm="cem")
