"""The Foxglove relay without DDS: one channel a topic with its full ros2msg schema, the CDR
bytes relayed untouched to an independent client only while it subscribes, and a run kept
on this machine unless the settings say otherwise."""

from __future__ import annotations

import asyncio
import socket
from pathlib import Path

import numpy as np
import pytest
from ament_index_python.packages import get_package_share_directory

from taspl_core.bags.bag_io import make_typestore
from taspl_core.graph.foxglove_relay import FoxgloveRelay, ViewerBridgeSettings, check_address
from taspl_core.nodes.topic_follower import CUSTOM_MESSAGE_PACKAGES
from tests.foxglove_client import FoxgloveClient, decoder_from_schemas

TASK_STATE = "taspl_msgs/msg/TaskState"


@pytest.fixture
def relay():

    shares = [Path(get_package_share_directory(p)) for p in CUSTOM_MESSAGE_PACKAGES]
    relay = FoxgloveRelay(make_typestore(shares), ViewerBridgeSettings(port=0))
    yield relay
    relay.close()


def cdr_of_state(relay: FoxgloveRelay, s: list[float]) -> bytes:
    store = relay.typestore
    cls = store.types[TASK_STATE]
    header = store.types["std_msgs/msg/Header"](
        store.types["builtin_interfaces/msg/Time"](sec=7, nanosec=5), "base"
    )
    msg = cls(header, np.array(s), ["x", "xdot"], np.array([0], np.uint8), ["m", "m/s"])
    return bytes(store.serialize_cdr(msg, TASK_STATE))


async def session(relay: FoxgloveRelay) -> FoxgloveClient:
    async with FoxgloveClient(relay.url) as client:
        await client.wait_for_channels({"/taspl/state"}, timeout=10)
        relay.send("/taspl/state", cdr_of_state(relay, [9.0, 9.0]), 1)  # nobody subscribes yet
        assert relay.wanted() == set()
        await client.subscribe(["/taspl/state"])
        for _ in range(50):
            await client.receive_for(0.05)
            if relay.wanted():
                break
        assert relay.wanted() == {"/taspl/state"}
        relay.send("/taspl/state", cdr_of_state(relay, [0.25, -1.5]), 123_456_789)
        await client.receive_for(0.5)
    return client


def test_a_client_gets_the_schema_and_exactly_the_bytes_sent_while_subscribed(relay) -> None:
    relay.advertise("/taspl/state", TASK_STATE)
    client = asyncio.run(session(relay))
    channel = client.channels["/taspl/state"]
    assert (channel["encoding"], channel["schemaEncoding"]) == ("cdr", "ros2msg")
    assert "MSG: std_msgs/Header" in channel["schema"]  # the types it uses, in full
    [(log_time, cdr)] = client.messages["/taspl/state"]
    assert log_time == 123_456_789 and cdr == cdr_of_state(relay, [0.25, -1.5])
    msg = decoder_from_schemas([channel]).deserialize_cdr(cdr, TASK_STATE)
    assert list(msg.s) == [0.25, -1.5] and list(msg.units) == ["m", "m/s"]
    assert msg.header.stamp.sec == 7
    for _ in range(20):  # the client left: the topic is no longer wanted
        if not relay.wanted():
            break
        asyncio.run(asyncio.sleep(0.05))
    assert relay.wanted() == set()


def test_the_run_stays_on_this_machine_unless_allowed() -> None:
    for local in ("127.0.0.1", "localhost", "::1"):
        check_address(local, allow_network=False)
    check_address("0.0.0.0", allow_network=True)
    with pytest.raises(ValueError, match="set allow_network:=true"):
        check_address("0.0.0.0", allow_network=False)
    with pytest.raises(ValueError, match="not an IP address"):
        check_address("robot-pc", allow_network=True)


def test_a_taken_port_is_one_clear_error(relay) -> None:
    with socket.socket() as taken:
        taken.bind(("127.0.0.1", 0))
        taken.listen()
        port = taken.getsockname()[1]
        with pytest.raises(OSError, match=f"cannot serve on 127.0.0.1:{port}"):
            FoxgloveRelay(relay.typestore, ViewerBridgeSettings(port=port))
