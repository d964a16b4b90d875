"""Every taspl_msgs message crosses a process boundary over DDS intact."""

from __future__ import annotations

import math

import pytest
from builtin_interfaces.msg import Time
from geometry_msgs.msg import Vector3
from std_msgs.msg import Header

from taspl_msgs.msg import Correction, LearnerStatus, StepCommand, TaskState

pytestmark = pytest.mark.graph


def _header(i: int) -> Header:
    return Header(stamp=Time(sec=1_700_000_000 + i, nanosec=123_456_789), frame_id=f"world/{i}")


SAMPLES = [
    Correction(header=_header(0), h=[-1, 0, 1], source="joystick"),
    TaskState(
        header=_header(1),
        s=[0.25, -1.5e-3, math.pi / 7, -2.0e6],
        names=["x", "xdot", "theta", "thetadot"],
        observed=[0, 1],
    ),
    StepCommand(header=_header(2), action=4_000_000_000, delta=Vector3(x=0.0, y=-0.01, z=0.025)),
    LearnerStatus(
        header=_header(3),
        mode="relearn_dynamics",
        episode=12,
        step=4321,
        episode_return=-173.5,
        feedback_rate=0.125,
        fdm_loss=3.25e-5,
        policy_loss=0.5,
        rejected=7,
    ),
]


def _fields(msg: object) -> dict[str, object]:
    """A message as plain Python values, nested messages flattened, arrays as lists."""
    out = {}
    for name in msg.get_fields_and_field_types():
        value = getattr(msg, name)
        if hasattr(value, "get_fields_and_field_types"):
            out.update({f"{name}.{k}": v for k, v in _fields(value).items()})
        else:
            out[name] = (
                list(value) if hasattr(value, "__len__") and not isinstance(value, str) else value
            )
    return out


@pytest.mark.parametrize("sample", SAMPLES, ids=lambda m: type(m).__name__)
def test_message_survives_another_process(graph, sample) -> None:
    from taspl_core.nodes.dds_roundtrip import topic_for

    topic = topic_for(type(sample))
    echo = graph.spawn(["dds_roundtrip", "echo"])
    echo.wait_for_log("echoing")
    pub = graph.publisher(type(sample), topic)
    with graph.subscription(type(sample), topic + "/echo") as received:
        graph.wait_for_subscribers(pub)
        graph.wait_until(lambda: graph.node.count_publishers(topic + "/echo") > 0, 20, "echo pub")
        graph.wait_until(lambda: (pub.publish(sample), bool(received))[1], 20, "the echo")
    assert _fields(received[0]) == _fields(sample)
    assert echo.alive(), echo.log()
