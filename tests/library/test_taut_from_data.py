"""taut_from_data: once f relearns, the IIDM aims a taut dim (the puck's string) at least as
far as the agent has seen it go, and one probe further while f relearns, so a string
lengthened unannounced is found by pulling until it is taut again; before that, and with
the setting off, n(s)'s reach is the target. A value counts once held over two states, so
one outlier of the tracker's does not set it. With taut_probe_still, an executing agent whose
puck has stood still that many ticks probes past the largest seen too, before any
relearning: a string lengthened under a tool held at the old reach shows only so."""

from __future__ import annotations

import numpy as np
import pytest

from taspl_core.graph.learner_setup import learner_agent
from taspl_core.method.agent import PilotingAgent
from taspl_core.method.task_spec import TaskSpec

S = np.array([0.55, 0.0, 0.20, 0.0])  # the puck, the tool 0.20 m from it
O_DES = S[:2] + np.array([0.02, 0.0])


def _agent(on: bool, **settings):
    overrides = {"taut_from_data": on, "explore_steps": 0, "detect_dynamics_change": False}
    return learner_agent("object_pulling", overrides=overrides | settings, mode="execute")


def _see(agent, *distances: float) -> None:
    for d in distances:
        agent.act(S)
        agent.observe(np.array([*S[:2], d, 0.0]))


def _aim(agent, mode: str | None = None) -> float:
    """Where the IIDM aims d in `mode` (default: the agent's)."""
    floor = agent.taut_floor(mode or agent.mode)
    return float(agent.iidm.target(S, O_DES, floor)[2])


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


def test_a_lost_track_holds_nothing_and_never_poisons_the_floor() -> None:
    agent, task = _agent(True)
    _see(agent, 0.40, float("nan"), 0.45)  # no two finite states in a row
    agent.set_mode("relearn_dynamics")
    assert _aim(agent) == pytest.approx(task.geometry.reach)
    _see(agent, 0.45)  # 0.45 held over two states now
    assert _aim(agent) == pytest.approx(0.45 + agent.cfg.taut_probe)


def test_the_last_state_of_an_episode_is_not_held_with_the_next_ones() -> None:
    agent, task = _agent(True)
    agent.set_mode("relearn_dynamics")
    _see(agent, 0.40)
    agent.end_episode()
    _see(agent, 0.40)  # a reset: one state of a new episode holds nothing yet
    assert _aim(agent) == pytest.approx(task.geometry.reach)
    _see(agent, 0.40)
    assert _aim(agent) == pytest.approx(0.40 + agent.cfg.taut_probe)


def test_evaluation_aims_without_the_probe() -> None:
    """decide() chooses as execute would: the floor, not the floor and the probe."""
    agent, _ = _agent(True)
    agent.set_mode("relearn_dynamics")
    _see(agent, 0.40, 0.40)
    floors = []
    chooser = agent.iidm
    agent.iidm = lambda s, o_des, weight=None, *, floor=None: (
        floors.append(floor) or chooser(s, o_des, weight, floor=floor)
    )
    agent.decide(S)
    agent.act(S)
    assert [float(f[0]) for f in floors] == pytest.approx([0.40, 0.40 + agent.cfg.taut_probe])


def record_floors(agent: PilotingAgent) -> list[float | None]:
    """The IIDM's floor of d at each of the agent's choices from now on (None: no floor)."""
    floors: list[float | None] = []
    chooser = agent.iidm
    agent.iidm = lambda s, o_des, weight=None, *, floor=None, **kw: (
        floors.append(None if floor is None else float(floor[0]))
        or chooser(s, o_des, weight, floor=floor, **kw)
    )
    return floors


def test_a_still_puck_in_execute_is_probed_past_the_reach_seen_and_a_moving_one_is_not() -> None:
    agent, _ = _agent(True, taut_probe_still=3)
    probe = agent.cfg.taut_probe
    floors = record_floors(agent)

    def tick(puck_x: float, d: float) -> None:
        s = np.array([puck_x, 0.0, d, 0.0])
        agent.act(s)
        agent.observe(s)

    for d in (0.21, 0.21, 0.21, 0.22):  # the tool moves, the puck stays: 3 still ticks
        tick(S[0], d)
    assert floors == [None, None, None, pytest.approx(0.21 + probe)]  # the largest held + probe
    tick(S[0] + 0.002, 0.22)  # the puck moved a step: no probe
    assert floors[-1] is None
    agent.end_episode()  # a reset starts the count again
    tick(S[0], 0.22)
    assert floors[-1] is None
    assert agent.taut_floor("execute") is None  # the target as without it, unless still
    agent.set_mode("teach")  # a teacher is there: taught and executed as without the setting
    for _ in range(5):
        tick(S[0], 0.22)
    assert floors[-1] is None


@pytest.mark.parametrize("on", [True, False])
def test_the_evaluation_watches_its_own_still_puck(on: bool) -> None:
    """The probe is its own setting: without taut_from_data it probes a still puck, and the
    largest seen is no floor once f relearns."""
    agent, task = _agent(on, taut_probe_still=2)
    _see(agent, 0.30, 0.30)
    chooser = agent.iidm
    floors = record_floors(agent)
    for _ in range(3):
        agent.decide(S)
    assert floors == [None, None, pytest.approx(0.30 + agent.cfg.taut_probe)]
    agent.iidm = chooser
    agent.set_mode("relearn_dynamics")
    agent.set_mode("execute")
    assert _aim(agent) == pytest.approx(0.30 if on else task.geometry.reach)


def test_a_string_seen_longer_than_in_the_warmup_is_a_change_the_agent_says_so() -> None:
    """change_taut_margin (the puck's YAML: 1.5 cm): executing, the tool held 3 cm further
    from the puck than the detector's warm-up ever saw it: the string is longer, so f is
    relearned at once, pi_o kept, and the notice says what was seen."""
    agent, task = _agent(False, detect_dynamics_change=True, change_warmup=10)
    reach = task.geometry.reach
    _see(agent, *[reach] * 12)
    assert agent.detector.armed and agent.detector.taut_max.tolist() == [reach]
    _see(agent, reach + 0.01, reach + 0.01)  # within the margin: no change
    assert agent.changes_detected == 0 and agent.mode == "execute"
    _see(agent, reach + 0.03, reach + 0.03)
    assert agent.changes_detected == 1 and agent.mode == "relearn_dynamics"
    said = f"d held at [{reach + 0.03:.3f}], more than 0.015 past the largest before "
    assert f"{said}([{reach:.3f}])" in agent.notice


def test_bad_settings_are_refused() -> None:
    with pytest.raises(ValueError, match="taut_probe_still is at least 0"):
        _agent(True, taut_probe_still=-1)
    with pytest.raises(ValueError, match="taut_probe"):
        learner_agent("object_pulling", overrides={"taut_probe": -0.01}, mode="execute")
    _, task = _agent(True)
    spec = task.spec
    with pytest.raises(ValueError, match="not angles"):
        TaskSpec(**{**vars(spec), "taut_dims": spec.angular})
    with pytest.raises(ValueError, match="repeats"):
        TaskSpec(**{**vars(spec), "taut_dims": (2, 2)})
