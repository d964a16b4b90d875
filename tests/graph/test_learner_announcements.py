"""The learner's word when its agent switches itself: a log line and /diagnostics, both ways."""

from __future__ import annotations

import time
from types import SimpleNamespace

import pytest
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus

from taspl_core.method.change_detection import ChangeDetector
from taspl_core.nodes.learner_views import LearnerViews
from taspl_core.robot.task_registry import make_task

pytestmark = pytest.mark.graph


def test_a_detection_is_a_warn_and_the_return_an_ok_and_each_notice_is_said_once(graph) -> None:
    views = LearnerViews(graph.node, make_task("car_balance"))
    detector = ChangeDetector(warmup=10, drift=0.5, threshold=20.0)
    agent = SimpleNamespace(mode="explore", changes_detected=1, detector=detector, notice="")
    with graph.subscription(DiagnosticArray, "/diagnostics") as received:
        graph.wait_for_subscribers(views.diagnostics_pub)
        for mode, notice in (("explore", "the dynamics changed"), ("execute", "settled")):
            agent.mode, agent.notice = mode, notice
            views.announce(agent)  # twice from one call site, at two severities
            assert agent.notice is None
            views.announce(agent)  # nothing new to say
        graph.wait_until(lambda: len(received) >= 2, 10, "two diagnostics")
        time.sleep(0.5)  # a third, said twice, would have arrived by now
    assert len(received) == 2
    statuses = [msg.status[0] for msg in received]
    assert [s.level for s in statuses] == [DiagnosticStatus.WARN, DiagnosticStatus.OK]
    assert [s.message for s in statuses] == ["the dynamics changed", "settled"]
    values = {kv.key: kv.value for kv in statuses[0].values}
    assert values["mode"] == "explore" and values["changes_detected"] == "1"
