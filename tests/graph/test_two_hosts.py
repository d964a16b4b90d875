"""The graph split over two hosts: the robot's share in one network namespace, the
learner and its teacher in another, joined by a veth pair of the test's own.

Default discovery (SUBNET, multicast over the veth), a domain the test chose, UDP only
(no shared memory between the "hosts"), nothing else reachable. A short lockstep
teaching run completes, and the bag recorded on the robot's host is whole.
"""

from __future__ import annotations

import os
import subprocess
from pathlib import Path

import pytest

from taspl_core.bags.bag_io import bag_info, read_messages
from taspl_core.method.episodes import EpisodeLog
from taspl_core.nodes.bag_info import project_typestore

pytestmark = pytest.mark.graph


def _ip(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run(["ip", *args], capture_output=True, text=True)


@pytest.fixture
def two_hosts():
    """Two network namespaces joined by a veth pair: (name_a, name_b). Skipped, with the
    reason, only where network namespaces cannot be made (not root); CI runs as root."""
    tag = os.getpid() % 100_000
    a, b = f"taspl_robot_{tag}", f"taspl_learner_{tag}"
    made = _ip("netns", "add", a)
    if made.returncode != 0:
        pytest.skip(f"cannot make network namespaces here: {made.stderr.strip()}")
    try:
        steps = [
            ("netns", "add", b),
            ("link", "add", f"va{tag}", "netns", a, "type", "veth", "peer", "name", f"vb{tag}",
             "netns", b),
        ]  # fmt: skip
        for ns, dev, addr in ((a, f"va{tag}", "10.231.7.1/24"), (b, f"vb{tag}", "10.231.7.2/24")):
            steps += [
                ("-n", ns, "link", "set", "lo", "up"),
                ("-n", ns, "addr", "add", addr, "dev", dev),
                ("-n", ns, "link", "set", dev, "up", "multicast", "on"),
                ("-n", ns, "route", "add", "224.0.0.0/4", "dev", dev),  # DDS discovery
            ]
        for step in steps:
            result = _ip(*step)
            assert result.returncode == 0, f"ip {' '.join(step)}: {result.stderr}"
        yield a, b
    finally:
        _ip("netns", "del", a)
        _ip("netns", "del", b)


def test_a_lockstep_teaching_run_across_two_hosts(graph, tmp_path: Path, two_hosts) -> None:
    robot_ns, learner_ns = two_hosts
    env = {"FASTDDS_BUILTIN_TRANSPORTS": "UDPv4"}  # a real network between them, not /dev/shm
    bag = tmp_path / "bag"
    common = ("--task", "car_balance", "--network", "true", "--record", "true", "--bag", str(bag))
    robot = graph.spawn(
        ["ip", "netns", "exec", robot_ns, "bringup", *common,
         "--nodes", "recorder,sim,tracker,cartesian_controller"],
        name="robot_host", **env,
    )  # fmt: skip
    learner = graph.spawn(
        ["ip", "netns", "exec", learner_ns, "bringup", *common,
         "--nodes", "oracle,learner", "--episodes", "2", "--explore-steps", "40",
         "--set", "learner.episode_seconds=10.0",
         "--checkpoint-dir", str(tmp_path / "ckpt")],
        name="learner_host", **env,
    )  # fmt: skip
    try:
        status = learner.popen.wait(300)
    finally:
        learner.stop()
    assert status == 0, learner.log()[-4000:] + robot.log()[-3000:]
    assert "discovery SUBNET" in learner.log()
    assert robot.stop(30) == 0, robot.log()[-4000:]
    episodes = EpisodeLog.read(tmp_path / "ckpt" / "episodes.csv")
    assert len(episodes) == 2
    ticks = sum(int(e["steps"]) for e in episodes)
    info = bag_info(bag)  # whole: metadata written, readable without --recover
    counts = {t.topic: t.count for t in info.topics}
    steps = list(read_messages([bag], ["/taspl/step"], project_typestore()))
    assert len(steps) == counts["/taspl/step"] == ticks, (counts, ticks)
    assert counts["/taspl/state"] >= ticks and counts["/taspl/status"] >= ticks
