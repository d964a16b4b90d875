"""The recorder keeps every message, with its QoS, and survives a SIGKILL."""

from __future__ import annotations

import signal
import subprocess
import time
from pathlib import Path

import pytest
from geometry_msgs.msg import PoseStamped
from mcap.reader import make_reader
from rclpy.qos import QoSProfile, ReliabilityPolicy, qos_profile_sensor_data
from rosbags.interfaces import QosReliability

from taspl_core.bags.bag_io import bag_info, read_messages
from taspl_core.nodes.bag_info import project_typestore
from taspl_msgs.msg import Correction, TaskState

pytestmark = pytest.mark.graph
RELIABLE_DEEP = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE)


def _publish(pub, make, count: int, rate_hz: float) -> None:
    period = 1.0 / rate_hz
    start = time.perf_counter()
    for i in range(count):
        pub.publish(make(i))
        delay = start + (i + 1) * period - time.perf_counter()
        if delay > 0:
            time.sleep(delay)


def _state(i: int) -> TaskState:
    return TaskState(s=[float(i), -float(i)], names=["x", "xdot"], observed=[0])


def test_every_message_recorded_with_qos(graph, tmp_path: Path) -> None:
    bag = tmp_path / "bag"
    recorder = graph.spawn(["recorder", "--ros-args", "-p", f"output:={bag}"])
    recorder.wait_for_log("recording to")
    states = graph.publisher(TaskState, "/taspl/state", RELIABLE_DEEP)
    graph.wait_for_subscribers(states)
    _publish(states, _state, 1500, rate_hz=1500)

    # A topic that appears after the recorder started, best effort like a mocap stream.
    poses = graph.publisher(PoseStamped, "/mocap/puck/pose", qos_profile_sensor_data)
    corrections = graph.publisher(Correction, "/taspl/correction", RELIABLE_DEEP)
    graph.wait_for_subscribers(poses)
    graph.wait_for_subscribers(corrections)
    _publish(corrections, lambda i: Correction(h=[i % 3 - 1], source="oracle"), 200, rate_hz=500)
    _publish(poses, lambda i: PoseStamped(), 50, rate_hz=100)
    time.sleep(0.5)
    assert recorder.stop() == 0, recorder.log()

    info = {t.topic: t for t in bag_info(bag).topics}
    assert info["/taspl/state"].count == 1500
    assert info["/taspl/correction"].count == 200
    assert info["/taspl/state"].msgtype == "taspl_msgs/msg/TaskState"
    assert info["/taspl/state"].qos[0].reliability == QosReliability.RELIABLE
    assert info["/mocap/puck/pose"].qos[0].reliability == QosReliability.BEST_EFFORT
    assert info["/mocap/puck/pose"].count > 0

    store = project_typestore()
    xs = [m.s[0] for _, _, m in read_messages([bag], ["/taspl/state"], store)]
    assert xs == [float(i) for i in range(1500)]
    hs = [int(m.h[0]) for _, _, m in read_messages([bag], ["/taspl/correction"], store)]
    assert hs == [i % 3 - 1 for i in range(200)]

    # An independent MCAP reader agrees on what the file holds.
    with next(bag.glob("*.mcap")).open("rb") as f:
        counted = sum(1 for _ in make_reader(f).iter_messages())
    assert counted == sum(t.count for t in info.values())


def test_bag_cut_by_sigkill_is_recovered(graph, tmp_path: Path) -> None:
    bag = tmp_path / "killed"
    recorder = graph.spawn(
        ["recorder", "--ros-args", "-p", f"output:={bag}", "-p", "flush_period:=0.2"]
    )
    recorder.wait_for_log("recording to")
    states = graph.publisher(TaskState, "/taspl/state", RELIABLE_DEEP)
    graph.wait_for_subscribers(states)
    _publish(states, _state, 400, rate_hz=1000)
    time.sleep(1.0)  # several flush periods
    recorder.popen.send_signal(signal.SIGKILL)
    recorder.popen.wait(10)

    damaged = subprocess.run(["bag_info", str(bag)], capture_output=True, text=True, env=graph.env)
    assert damaged.returncode == 1
    assert "bag_info --recover" in damaged.stderr

    fixed = tmp_path / "recovered"
    result = subprocess.run(
        ["bag_info", "--recover", str(bag), str(fixed)],
        capture_output=True,
        text=True,
        env=graph.env,
    )
    assert result.returncode == 0, result.stderr
    xs = [m.s[0] for _, _, m in read_messages([fixed], ["/taspl/state"], project_typestore())]
    assert xs == [float(i) for i in range(400)]


@pytest.fixture
def small_disk(tmp_path: Path):
    """A 2 MB tmpfs of the test's own (root in CI); skipped, with the reason, where no
    tmpfs can be mounted."""
    where = tmp_path / "small_disk"
    where.mkdir()
    mounted = subprocess.run(
        ["mount", "-t", "tmpfs", "-o", "size=2m", "tmpfs", str(where)],
        capture_output=True,
        text=True,
    )
    if mounted.returncode != 0:
        pytest.skip(f"cannot mount a tmpfs here: {mounted.stderr.strip()}")
    yield where
    subprocess.run(["umount", "-l", str(where)], check=False)


def test_a_full_disk_ends_the_teaching_run_with_a_whole_bag_and_one_line(
    graph, tmp_path: Path, small_disk: Path
) -> None:
    bag = small_disk / "bag"
    run = graph.spawn(
        [
            "bringup",
            *("--task", "car_balance", "--teacher", "oracle", "--episodes", "20"),
            *("--record", "true", "--bag", str(bag), "--checkpoint-dir", str(tmp_path / "ck")),
        ],
        name="bringup",
    )
    assert run.popen.wait(180) != 0
    log = run.log()
    assert "recording stopped: disk nearly full under" in log, log[-3000:]
    assert "recorder died with status 1; stopping the whole graph" in log
    assert "Traceback" not in log and "Errno 28" not in log
    assert (bag / "metadata.yaml").exists()
    info = bag_info(bag)  # a whole bag: no --recover needed
    assert info.message_count > 1000 and info.size_bytes < 2e6
    states = list(read_messages([bag], ["/taspl/state"], project_typestore()))
    assert len(states) > 10
    assert (tmp_path / "ck" / "policy.pt").exists()  # the learner stopped cleanly and saved
