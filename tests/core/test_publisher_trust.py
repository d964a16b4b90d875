"""Whom a command topic is obeyed from (taspl_core.robot.publisher_trust), without DDS."""

from __future__ import annotations

from taspl_core.robot.publisher_trust import UNKNOWN_NAME, PublisherTrust, Verdict

UNKNOWN = (UNKNOWN_NAME, "_NODE_NAMESPACE_UNKNOWN_")


def test_only_trusted_names_once_each_are_obeyed() -> None:
    trust = PublisherTrust("/taspl/step", ["learner"])
    assert trust.judge([])[0] is Verdict.WAIT  # a message before its publisher is in the graph
    assert trust.judge([("learner", "/")]) == (Verdict.OBEY, "")
    assert trust.judge([("learner", "/robot1")])[0] is Verdict.OBEY  # any namespace
    assert trust.judge([("learner", "/"), ("test_probe_7", "/")]) == (
        Verdict.REFUSE,
        "/taspl/step has publishers this node does not trust (/test_probe_7; trusted: learner)",
    )
    verdict, why = trust.judge([("learner", "/"), ("learner", "/")])
    assert verdict is Verdict.REFUSE and "twice: a second graph" in why


def test_a_publisher_not_yet_named_is_waited_for_but_a_stranger_still_refused() -> None:
    """The learner's first step can arrive before DDS reports its node's name."""
    trust = PublisherTrust("/taspl/step", ["learner"])
    assert trust.judge([UNKNOWN])[0] is Verdict.WAIT
    assert trust.judge([("learner", "/"), UNKNOWN])[0] is Verdict.WAIT
    assert trust.judge([("probe", "/"), UNKNOWN])[0] is Verdict.REFUSE


def test_a_full_name_trusts_that_namespace_only_and_star_trusts_anyone() -> None:
    exact = PublisherTrust("/cmd", ["/robot1/cartesian_controller"])
    assert exact.judge([("cartesian_controller", "/robot1")])[0] is Verdict.OBEY
    assert exact.judge([("cartesian_controller", "/robot2")])[0] is Verdict.REFUSE
    anyone = PublisherTrust("/cmd", ["*"])
    assert anyone.anyone and anyone.judge([("x", "/"), ("x", "/"), UNKNOWN])[0] is Verdict.OBEY
