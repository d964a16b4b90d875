"""Whom a command topic is obeyed from (taspl_core.robot.publisher_trust), without DDS."""

from __future__ import annotations

from taspl_core.robot.publisher_trust import PublisherTrust


def test_only_trusted_names_once_each_are_obeyed() -> None:
    trust = PublisherTrust("/taspl/step", ["learner"])
    assert trust.refusal([]) == ""
    assert trust.refusal([("learner", "/")]) == ""
    assert trust.refusal([("learner", "/robot1")]) == ""  # a bare name: any namespace
    stray = trust.refusal([("learner", "/"), ("test_probe_7", "/")])
    assert stray == (
        "/taspl/step has publishers this node does not trust (/test_probe_7; trusted: learner)"
    )
    assert "twice: a second graph" in trust.refusal([("learner", "/"), ("learner", "/")])
    assert "does not trust" in trust.refusal([("_NODE_NAME_UNKNOWN_", "_NODE_NAMESPACE_UNKNOWN_")])


def test_a_full_name_trusts_that_namespace_only_and_star_trusts_anyone() -> None:
    exact = PublisherTrust("/cmd", ["/robot1/cartesian_controller"])
    assert exact.refusal([("cartesian_controller", "/robot1")]) == ""
    assert "does not trust" in exact.refusal([("cartesian_controller", "/robot2")])
    anyone = PublisherTrust("/cmd", ["*"])
    assert anyone.anyone and anyone.refusal([("x", "/"), ("x", "/")]) == ""
