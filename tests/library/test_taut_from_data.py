"""taut_from_data: once f relearns, the IIDM aims a taut dim (the puck's string) at least as
far as the agent has seen it go, and one probe further while f relearns, so a string
lengthened unannounced is found by pulling until it is taut again; before that, and with
the setting off, n(s)'s reach is the target. A value counts once held over two states, so
one outlier of the tracker's does not set it."""

from __future__ import annotations

import numpy as np
import pytest

from taspl_core.graph.learner_setup import learner_agent

S = np.array([0.55, 0.0, 0.20, 0.0])  # the puck, the tool 0.20 m from it
O_DES = S[:2] + np.array([0.02, 0.0])


def _agent(on: bool):
    overrides = {"taut_from_data": on, "explore_steps": 0, "detect_dynamics_change": False}
    return learner_agent("object_pulling", overrides=overrides, mode="execute")


def _see(agent, *distances: float) -> None:
    for d in distances:
        agent.act(S)
        agent.observe(np.array([*S[:2], d, 0.0]))


def _aim(agent) -> float:
    return float(agent.iidm.target(S, O_DES)[2])


@pytest.mark.parametrize("on", [True, False])
def test_the_string_is_aimed_as_far_as_seen_and_probed_past_while_f_relearns(on: bool) -> None:
    agent, task = _agent(on)
    reach, probe = task.geometry.reach, agent.cfg.taut_probe
    assert _aim(agent) == pytest.approx(reach)  # nothing seen yet: n(s)'s reach
    _see(agent, 0.30, 0.40, 0.40, 0.35, 0.90)  # a longer string taut at 0.40 m; an outlier
    assert _aim(agent) == pytest.approx(reach)  # before f relearns: as without the setting
    agent.set_mode("relearn_dynamics")
    assert _aim(agent) == pytest.approx(0.40 + probe if on else reach)
    agent.set_mode("execute")
    assert _aim(agent) == pytest.approx(0.40 if on else reach)


def test_a_string_seen_shorter_than_its_reach_keeps_the_reach() -> None:
    agent, task = _agent(True)
    _see(agent, 0.20, 0.20)  # slack, not the string's length
    agent.set_mode("relearn_dynamics")
    agent.set_mode("execute")
    assert _aim(agent) == pytest.approx(task.geometry.reach)


def test_a_detected_change_turns_it_on_and_an_agent_made_to_relearn_has_it_on() -> None:
    agent, _ = _agent(True)
    _see(agent, 0.40, 0.40)
    agent.relearn()  # what the change detector calls
    assert agent.mode == "relearn_dynamics" and _aim(agent) > 0.40
    overrides = {"taut_from_data": True, "explore_steps": 0}
    reuse, _ = learner_agent("object_pulling", overrides=overrides, mode="relearn_dynamics")
    _see(reuse, 0.40, 0.40)
    assert _aim(reuse) == pytest.approx(0.40 + reuse.cfg.taut_probe)
