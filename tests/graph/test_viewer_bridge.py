"""viewer_bridge in a live lockstep graph, seen by an independent Foxglove client: the
graph's topics advertised with their full ros2msg schemas, the binary messages decoded
from those schemas alone to the values the nodes published, every topic and field the
shipped layout plots among them, and a misbehaving client stopping neither the bridge
nor the graph."""

from __future__ import annotations

import asyncio
import json
import re
from pathlib import Path

import pytest
from ament_index_python.packages import get_package_share_directory

from taspl_core.nodes import qos
from taspl_msgs.msg import Correction, StepCommand, TaskState
from tests.foxglove_client import FoxgloveClient, decoder_from_schemas

pytestmark = pytest.mark.graph
WATCHED = ["/taspl/state", "/taspl/correction", "/taspl/step"]
URL = re.compile(r"serving the graph to Foxglove at (ws://[\d.]+:\d+)")
PATH = re.compile(r"^(/[\w/]+)\.(\w+)(?:\[(\d+)\])?$")


def layout_paths() -> list[tuple[str, str]]:
    """(topic, field) of every message path the shipped layout plots or draws."""
    layout = Path(get_package_share_directory("taspl_core")) / "foxglove" / "taspl_layout.json"
    panels = json.loads(layout.read_text())["configById"].values()
    paths = []
    for panel in panels:
        values = [p["value"] for p in panel.get("paths", [])]
        values += [panel["xAxisPath"]["value"]] if "xAxisPath" in panel else []
        for value in values:
            topic, name, _ = PATH.match(value).groups()
            paths.append((topic, name))
        paths += [(topic, "") for topic in panel.get("topics", {})]
    return paths


BAD_INPUT = [
    "{not json",
    '{"op": "no such op"}',
    "[]",
    '{"op": "subscribe"}',
    {"op": "subscribe", "subscriptions": [{"id": 1, "channelId": 99999}]},
    {"op": "unsubscribe", "subscriptionIds": [424242]},
    b"\xff\x00 not a client message",
]


async def misbehave(url: str) -> None:
    """A flood of subscriptions and a topic only it watches, left after a second; then
    each bad input on a connection of its own (the server may drop the sender)."""
    async with FoxgloveClient(url) as flood:
        await flood.wait_for_channels({"/taspl/state", "/taspl/desired"}, timeout=30)
        await flood.subscribe(["/taspl/desired"])
        await flood.receive_for(0.5)
        await flood.flood("/taspl/state", range(10, 5010))
        await flood.receive_for(1.0)
    for frame in BAD_INPUT:
        async with FoxgloveClient(url) as bad:
            await bad.wait_for_channels({"/taspl/state"}, timeout=30)
            await bad.send_json(frame)
            await bad.receive_for(0.3)


async def watch(url: str, bringup) -> FoxgloveClient:
    """Subscribe to WATCHED and read until the graph ends, while bad clients misbehave."""

    async def read_to_the_end(client: FoxgloveClient) -> None:
        while bringup.alive():
            await client.receive_for(0.5)
        await client.receive_for(1.0)

    async with FoxgloveClient(url) as client:
        await client.wait_for_channels(set(WATCHED), timeout=60)
        await client.subscribe(WATCHED)
        await asyncio.gather(read_to_the_end(client), misbehave(url))
    return client


def test_a_foxglove_client_decodes_the_live_graph_and_a_bad_one_stops_nothing(graph) -> None:
    with (
        graph.subscription(TaskState, "/taspl/state", qos.LOCKSTEP) as states,  # as latched
        graph.subscription(Correction, "/taspl/correction") as corrections,
        graph.subscription(StepCommand, "/taspl/step") as steps,
    ):
        bringup = graph.spawn(
            [
                "bringup",
                *("--task", "object_pulling", "--teacher", "oracle", "--mode", "teach"),
                *("--explore-steps", "30", "--episodes", "3", "--viewer-bridge", "true"),
                *("--set", "learner.episode_seconds=4", "viewer_bridge.port=0"),
            ],
            name="bringup",
        )
        url = URL.search(bringup.wait_for_log("serving the graph to Foxglove", 60)).group(1)
        client = asyncio.run(asyncio.wait_for(watch(url, bringup), 240))
        assert bringup.popen.wait(30) == 0, bringup.log()[-4000:]
    log = bringup.log()
    assert "Invalid message from" in log and "subscribe to unknown channel: 99999" in log
    for topic in WATCHED:  # taken off DDS while watched
        assert f"streaming {topic}: a viewer subscribed" in log
    # and no longer once its only viewer left
    assert "not streaming /taspl/desired: no viewer subscribes" in log

    assert client.server_info["name"] == "taspl viewer_bridge"
    channels = client.channels
    assert all(channels[t]["encoding"] == "cdr" for t in WATCHED)
    assert channels["/taspl/state"]["schemaName"] == "taspl_msgs/msg/TaskState"
    store = decoder_from_schemas(list(channels.values()))  # the schemas alone, no workspace
    published = {"/taspl/state": states, "/taspl/correction": corrections, "/taspl/step": steps}
    for topic, sent in published.items():
        by_stamp = {(m.header.stamp.sec, m.header.stamp.nanosec): m for m in sent}
        assert by_stamp, f"the test took nothing on {topic}"
        type_name = channels[topic]["schemaName"]
        decoded = [
            store.deserialize_cdr(cdr, type_name) for _, cdr in client.messages.get(topic, [])
        ]
        # the test's own subscription may match a new publisher after the bridge's did, and
        # miss its first messages: the bridge's leading ones stamped before it took any are
        # not compared (every later one is, whatever its stamp)
        first = min(by_stamp)
        start = next(
            (
                i
                for i, m in enumerate(decoded)
                if (m.header.stamp.sec, m.header.stamp.nanosec) >= first
            ),
            len(decoded),
        )
        got = decoded[start:]
        assert len(got) >= 10, f"{topic}: {len(got)} of {len(decoded)} messages compared"
        for msg in got:
            stamp = (msg.header.stamp.sec, msg.header.stamp.nanosec)
            assert stamp in by_stamp, (topic, msg, sorted(by_stamp)[:5])
            mine = by_stamp[stamp]
            if topic == "/taspl/state":
                assert list(msg.s) == list(mine.s) and list(msg.names) == list(mine.names)
            elif topic == "/taspl/correction":
                assert list(msg.h) == list(mine.h) and msg.source == mine.source
            else:
                assert msg.action == mine.action and msg.delta.z == mine.delta.z

    for topic, name in layout_paths():
        assert topic in channels, f"the layout plots {topic}, which the graph does not publish"
        fields = [f[0] for f in store.fielddefs[channels[topic]["schemaName"]][1]]
        assert not name or name in fields, f"{topic} has no field {name}: {fields}"
