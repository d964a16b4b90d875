"""`bench` runs the robot's agent: a fixed-seed CartPole curve of the benchmark loop is made by
method.agent.PilotingAgent (the learner node's; its car episode is pinned in
tests/graph/test_learner_node.py), so a change in the agent moves both."""

from __future__ import annotations

import pytest

from taspl_core.bench.runner import RunSpec, run
from taspl_core.method.agent import PilotingAgent

PINNED_RETURNS = [13.0, 61.0, 135.0, 200.0, 254.0, 500.0, 269.0]
PINNED_CORRECTIONS = [0, 15, 27, 39, 47, 52, 57]


def test_a_bench_cartpole_curve_is_the_agents_and_is_pinned(monkeypatch) -> None:
    calls = {"act": 0, "observe": 0, "learn": 0}
    for name in calls:
        method = getattr(PilotingAgent, name)

        def counted(self, *args, _method=method, _name=name, **kwargs):
            calls[_name] += 1
            return _method(self, *args, **kwargs)

        monkeypatch.setattr(PilotingAgent, name, counted)
    short = {"teach_steps": 300, "eval_episodes": 1}
    curve = run(RunSpec("piloting", "CartPole-v1", "offline", 0, overrides=short)).curves[0]
    # N_e = 500 exploring steps and 300 taught ones, each one act and one observe.
    assert calls["act"] == calls["observe"] == 800
    assert calls["learn"] >= 300
    assert curve["steps"] == [0, 50, 100, 150, 200, 250, 300]
    assert curve["returns"] == pytest.approx(PINNED_RETURNS, abs=0)
    assert curve["corrections"] == PINNED_CORRECTIONS
