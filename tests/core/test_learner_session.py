"""The learner node's logic without DDS: input checks, lockstep pairing by stamp, the
episode gate around resets, fresh corrections, start-up peers and the episode log."""

from __future__ import annotations

import dataclasses
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest

from taspl_core.method import learner_session as session
from taspl_core.method.agent import PilotingAgent
from taspl_core.method.settings import AgentConfig
from taspl_core.method.task_spec import TaskSpec

SPEC = TaskSpec("toy", ("x", "v"), (0,), 3, (0.1,), (1.0, 0.1), lambda s: np.asarray(s)[1:])


def test_states_and_corrections_that_do_not_fit_the_task_are_named() -> None:
    ok = np.array([0.1, 0.0])
    assert session.state_error(SPEC, ok, ["x", "v"], [0]) == ""
    assert "3 values" in session.state_error(SPEC, np.zeros(3), [], [])
    assert "NaN" in session.state_error(SPEC, np.array([np.nan, 0.0]), [], [])
    assert "named" in session.state_error(SPEC, ok, ["a", "b"], [])
    assert "observing" in session.state_error(SPEC, ok, [], [1])
    assert session.correction_error(SPEC, np.array([1]), "keys") == ""
    assert "from 'keys'" in session.correction_error(SPEC, np.array([2]), "keys")
    assert "1 values" in session.correction_error(SPEC, np.array([1, 0]), "keys")


def test_lockstep_pairs_by_stamp_whichever_comes_first_and_gives_up_on_a_late_teacher() -> None:
    pair = session.LockstepPairing(capacity=2)
    assert pair.state((1, 0), "s1") is None  # waits for its correction
    assert pair.correction((1, 0), "h1") == ("s1", "h1")
    assert pair.correction((2, 0), "h2") is None  # kept until its state comes
    assert pair.state((2, 0), "s2") == ("s2", "h2")
    assert pair.state((3, 0), "s3") is None
    assert pair.give_up() == "s3" and pair.give_up() is None
    for k in range(5):  # only the newest corrections are kept
        pair.correction((10 + k, 0), k)
    assert pair.state((10, 0), "old") is None
    assert pair.state((14, 0), "new") == ("new", 4)


def test_the_gate_holds_the_newest_state_while_resetting_and_drops_older_stamps() -> None:
    gate = session.EpisodeGate()
    gate.close()
    assert not gate.admit((5, 0), "raced ahead")
    assert gate.open((5, 0)) == "raced ahead"
    assert gate.admit((5, 0), "s") and not gate.admit((4, 0), "from before the reset")


def test_a_fresh_correction_is_used_once_and_only_while_fresh() -> None:
    fresh = session.FreshCorrection(max_age=0.2)
    fresh.offer("h", now=1.0)
    assert fresh.take(now=1.1) == "h" and fresh.take(now=1.1) is None
    fresh.offer("h", now=1.0)
    assert fresh.take(now=1.5) is None


def test_a_keyboard_correction_applies_at_the_next_state_when_it_comes_a_little_late() -> None:
    """Real time, the car at 5 Hz: a teacher answers state k a millisecond after it (the
    learner has already acted on k), and state k+1 comes 10 ms late on a loaded machine.
    The correction must apply there: it was lost when it went stale after one period."""
    match = session.CorrectionMatch(session.LearnerSettings(control_rate=5.0))
    assert match.state((0, 0), "state k", now=10.000) == ("state k", None)
    assert match.correction((0, 0), "h", nonzero=True, now=10.001) is None
    assert match.state((0, 200_000_000), "state k+1", now=10.210) == ("state k+1", "h")
    assert match.state((0, 400_000_000), "state k+2", now=10.400) == ("state k+2", None)
    with pytest.raises(ValueError, match="correction_max_periods must be over 1"):
        session.CorrectionMatch(session.LearnerSettings(correction_max_periods=1.0))
    session.CorrectionMatch(  # waiting for the teacher's stamped correction, the age is unused
        session.LearnerSettings(correction_max_periods=1.0, wait_for_teacher=True)
    )
    with pytest.raises(ValueError, match="control_rate must be positive"):
        session.CorrectionMatch(session.LearnerSettings(control_rate=0.0))


def readers_of(by_topic: dict[str, list[str]]):
    """rclpy's get_subscriptions_info_by_topic, as far as missing_peers reads it."""
    return lambda topic: [SimpleNamespace(node_name=n) for n in by_topic.get(topic, [])]


def test_start_up_waits_for_whoever_the_settings_say() -> None:
    cfg = session.LearnerSettings(wait_for_teacher=True, wait_for_recorder=True)
    viewer = readers_of({"/taspl/step": ["viewer_bridge"], "/taspl/status": ["viewer_bridge"]})
    assert session.missing_peers(cfg, viewer, ["/taspl/status"], teachers=0) == [
        "cartesian_controller and recorder reading /taspl/step",  # a viewer reads; not enough
        "the recorder reading /taspl/status",
        "a teacher writing /taspl/correction",
    ]
    recorder = readers_of({"/taspl/step": ["recorder"], "/taspl/status": ["recorder"]})
    assert session.missing_peers(cfg, recorder, ["/taspl/status"], 1) == [
        "cartesian_controller reading /taspl/step"
    ]
    ready = readers_of({"/taspl/step": ["viewer_bridge", "cartesian_controller"]})
    assert session.missing_peers(session.LearnerSettings(), ready, ["/taspl/status"], 0) == []


class ToyTask:
    spec = SPEC
    episode_seconds = 1.0

    @staticmethod
    def reward(s: np.ndarray) -> float:
        return -abs(float(s[0]))

    @staticmethod
    def success(s: np.ndarray) -> bool:
        return abs(float(s[0])) < 0.01


def test_episodes_end_by_goal_or_time_are_logged_and_the_models_saved(tmp_path: Path) -> None:
    agent = PilotingAgent.create(SPEC, (1.0, 1.0), (0.1, 0.1), AgentConfig(explore_steps=0))
    cfg = session.LearnerSettings(checkpoint_dir=str(tmp_path), control_rate=5.0, max_episodes=2)
    run = session.LearnerSession(agent, ToyTask(), cfg)
    assert run.max_steps == 5
    decisions = [run.tick(np.array([0.5, 0.0]), None) for _ in range(6)]
    assert all(d is not None for d in decisions[:5]) and decisions[5] is None  # time is up
    record = run.end()
    assert (record.steps, record.success) == (5, False)
    assert run.tick(np.array([0.0, 0.0]), None) is None  # the goal at once
    assert run.end().success and run.finished
    assert len(session.EpisodeLog.read(tmp_path / "episodes.csv")) == 2
    assert (tmp_path / "policy.pt").exists() and (tmp_path / "dynamics.pt").exists()
    assert session.LearnerSession(agent, ToyTask(), cfg).set_mode("dance")[0] is False


def test_the_start_up_lines_say_what_max_episodes_counts_and_warn_when_it_ends_in_exploration(
    tmp_path: Path,
) -> None:
    def lines(max_episodes: int) -> list[str]:
        agent = PilotingAgent.create(SPEC, (1.0, 1.0), (0.1, 0.1), AgentConfig(explore_steps=12))
        cfg = session.LearnerSettings(
            checkpoint_dir=str(tmp_path), control_rate=5.0, max_episodes=max_episodes
        )
        return session.LearnerSession(agent, ToyTask(), cfg).describe(lockstep=True)

    ready, *warning = lines(3)  # 12 explore steps at 5 a episode: 3 exploring episodes
    assert "explore for 12 steps (3 episodes), then teach" in ready
    assert "3 episodes in all, exploration's included" in ready
    assert warning == [
        "max_episodes 3 ends within exploration: no teach episode will run (give at least 4)"
    ]
    assert len(lines(4)) == 1 and len(lines(0)) == 1


def test_a_non_finite_model_is_not_saved_at_an_episode_end_and_the_files_are_kept(
    tmp_path: Path,
) -> None:
    import torch

    agent = PilotingAgent.create(SPEC, (1.0, 1.0), (0.1, 0.1), AgentConfig(explore_steps=0))
    heard: list[str] = []
    cfg = session.LearnerSettings(checkpoint_dir=str(tmp_path), control_rate=5.0)
    run = session.LearnerSession(agent, ToyTask(), cfg, heard.append)
    run.tick(np.array([0.0, 0.0]), None)
    run.end()
    good = {p.name: p.read_bytes() for p in tmp_path.glob("*.pt")}
    with torch.no_grad():
        next(agent.policy.parameters()).fill_(float("nan"))
    run.tick(np.array([0.0, 0.0]), None)
    run.end()
    assert {p.name: p.read_bytes() for p in tmp_path.glob("*.pt")} == good
    assert len(heard) == 1 and "save failed, the files kept as they were" in heard[0]
    assert "holds non-finite values" in heard[0]


def test_pause_holds_the_newest_tick_for_lockstep_and_drops_it_in_real_time(
    tmp_path: Path,
) -> None:
    agent = PilotingAgent.create(SPEC, (1.0, 1.0), (0.1, 0.1), AgentConfig(explore_steps=0))
    cfg = session.LearnerSettings(checkpoint_dir=str(tmp_path), control_rate=5.0)
    run = session.LearnerSession(agent, ToyTask(), cfg)
    assert run.pause(True) == (True, "paused") and run.status(0)["paused"]
    assert run.pause(True) == (True, "already paused")
    run.hold("state 1", None)
    run.hold("state 2", "correction 2")  # only the newest waits
    assert run.release(lockstep=True) == ("state 2", "correction 2")
    assert run.release(lockstep=True) is None
    run.hold("state 3", None)
    assert run.release(lockstep=False) is None  # stale in real time: the next state acts
    assert run.pause(False) == (True, "resumed") and not run.status(0)["paused"]
    run.tick(np.array([0.5, 0.0]), np.array([1.0]))
    run.tick(np.array([0.4, 0.0]), None)
    fields = run.status(0)
    assert (fields["episode_step"], fields["episode_corrections"]) == (2, 1)


def test_a_viewer_gets_fs_prediction_of_each_state_the_recent_feedback_rate_and_the_path(
    tmp_path: Path,
) -> None:
    agent = PilotingAgent.create(SPEC, (1.0, 1.0), (0.1, 0.1), AgentConfig(explore_steps=0))
    cfg = session.LearnerSettings(checkpoint_dir=str(tmp_path), control_rate=5.0)
    cfg = dataclasses.replace(cfg, feedback_window=3)
    run = session.LearnerSession(agent, ToyTask(), cfg)
    states = [np.array([0.5, 0.1 * k]) for k in range(5)]
    corrected = [np.array([1]), None, np.array([1]), None, None]
    expected = None
    for s, h in zip(states, corrected, strict=True):
        decision = run.tick(s, h)
        run.foresee()
        if expected is None:
            assert run.predicted is None  # the episode's first state: nothing predicted it
        else:
            np.testing.assert_array_equal(run.predicted, expected)
        expected = agent.predict_next(s, decision.action)
        assert expected.shape == (2,) and np.all(np.isfinite(expected))
    # the last 3 ticks held one correction; the episode's 5 held two
    assert run.status(0)["recent_feedback_rate"] == 1 / 3
    assert run.status(0)["feedback_rate"] == 2 / 5
    assert run.tick(states[0], None) is None  # time is up
    run.end()
    np.testing.assert_array_equal(run.last_path, np.stack([*states, states[0]])[:, [0]])
    run.tick(states[0], np.array([1]))
    assert run.predicted is None  # a new episode starts from a reset, not from f's guess
    assert run.status(0)["recent_feedback_rate"] == 1 / 3  # the window runs across episodes
    with pytest.raises(ValueError, match="feedback_window must be 1 or more"):
        session.LearnerSession(agent, ToyTask(), dataclasses.replace(cfg, feedback_window=0))
