"""Graph benchmarks, printed as markdown rows for docs/benchmarks.md.

    source env.sh && python scripts/bench_graph.py

1. learner compute per tick, car_balance settings, teach mode with a correction
   every third tick and online f updates, one thread: the part the command
   waits for (PilotingAgent.observe, f's update every T ticks, then act) and
   the whole tick (then learn, which the learner calls after publishing the
   command);
2. state -> command latency through the live graph in real time (a probe
   node times /taspl/state to the /taspl/step with the same stamp), beside the
   plain DDS round trip measured in the same run;
3. lockstep speed: simulated seconds per wall second over a car-balancing
   teaching run, and the recorder's count of every topic against the
   learner's own count of ticks and corrections in that run.
"""

from __future__ import annotations

import os
import re
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import torch

from taspl_core.bags.bag_io import bag_info
from taspl_core.graph.learner_setup import learner_agent
from taspl_core.method.episodes import EpisodeLog
from taspl_core.robot.task_registry import make_task

ENV = {**os.environ, "ROS_AUTOMATIC_DISCOVERY_RANGE": "LOCALHOST", "OMP_NUM_THREADS": "1"}


def learner_compute() -> list[str]:
    torch.set_num_threads(1)
    agent, _ = learner_agent("car_balance", overrides={"explore_steps": 0})
    rng = np.random.default_rng(0)
    to_command, whole = [], []
    for t in range(3000):
        s = rng.normal(size=4) * 0.1
        h = np.array([1, 0]) if t % 3 == 0 else None
        start = time.perf_counter()
        agent.observe(s)  # f learns from the transition that led here (every T ticks)
        agent.act(s, h)
        sent = time.perf_counter()
        agent.learn()
        to_command.append(sent - start)
        whole.append(time.perf_counter() - start)
    rows = []
    for what, times in (
        (
            "learner compute state -> command (observe: f every T ticks; act: pi_o + IIDM)",
            to_command,
        ),
        ("learner compute, whole tick (act + learn: pi_o updates after the command)", whole),
    ):
        ms = np.array(times[200:]) * 1e3
        rows.append(
            f"| {what} | p50 {np.percentile(ms, 50):.3f} ms, p99 {np.percentile(ms, 99):.3f} ms |"
        )
    return rows


PROBE = r"""
import sys, time, rclpy
from rclpy.qos import qos_profile_sensor_data, QoSProfile, ReliabilityPolicy
from taspl_msgs.msg import TaskState, StepCommand
rclpy.init(); node = rclpy.create_node("latency_probe")
seen = {}; lat = []
key = lambda h: (h.stamp.sec, h.stamp.nanosec)
node.create_subscription(TaskState, "/taspl/state", lambda m: seen.setdefault(key(m.header), time.perf_counter()), qos_profile_sensor_data)
def on_step(m):
    t0 = seen.pop(key(m.header), None)
    if t0 is not None: lat.append((time.perf_counter() - t0) * 1e6)
node.create_subscription(StepCommand, "/taspl/step", on_step, QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE))
end = time.monotonic() + float(sys.argv[1])
while time.monotonic() < end: rclpy.spin_once(node, timeout_sec=0.05)
import numpy as np; a = np.array(lat[20:])
print(f"{a.size} {np.percentile(a, 50):.0f} {np.percentile(a, 99):.0f}")
"""


def latency(seconds: float = 30.0) -> list[str]:
    env = {**ENV, "ROS_DOMAIN_ID": "77"}
    with tempfile.TemporaryDirectory() as tmp:
        graph = subprocess.Popen(
            [
                "bringup",
                "--task",
                "car_balance",
                "--teacher",
                "none",
                "--mode",
                "execute",
                "--lockstep",
                "false",
                "--explore-steps",
                "0",
                "--checkpoint-dir",
                tmp,
            ],
            env=env,
            stdout=subprocess.DEVNULL,
            stderr=subprocess.DEVNULL,
            start_new_session=True,
        )
        time.sleep(15)
        probe = subprocess.run(
            [sys.executable, "-c", PROBE, str(seconds)], env=env, capture_output=True, text=True
        )
        echo = subprocess.Popen(
            ["dds_roundtrip", "echo"], env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL
        )
        ping = subprocess.run(
            ["dds_roundtrip", "ping", "--count", "1000", "--rate", "200"],
            env=env,
            capture_output=True,
            text=True,
        )
        echo.terminate()
        os.killpg(graph.pid, 2)
        graph.wait(30)
    n, p50, p99 = probe.stdout.split()
    rt = re.search(r"p50 (\d+) us, p99 (\d+) us", ping.stdout)
    return [
        f"| state -> command through the graph (tracker -> learner -> /taspl/step), real time, {n} ticks | p50 {p50} us, p99 {p99} us |",
        f"| plain DDS round trip, same run (dds_roundtrip, 1000 msgs) | p50 {rt.group(1)} us, p99 {rt.group(2)} us |",
    ]


def lockstep_run() -> list[str]:
    env = {**ENV, "ROS_DOMAIN_ID": "78"}
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        start = time.monotonic()
        run = subprocess.run(
            [
                "bringup",
                "--task",
                "car_balance",
                "--teacher",
                "oracle",
                "--episodes",
                "14",
                "--record",
                "true",
                "--bag",
                str(tmp / "bag"),
                "--checkpoint-dir",
                str(tmp / "ckpt"),
            ],
            env=env,
            capture_output=True,
            text=True,
        )
        wall = time.monotonic() - start
        rows = EpisodeLog.read(tmp / "ckpt" / "episodes.csv")
        period = 1.0 / make_task("car_balance").control_rate
        steps = sum(int(r["steps"]) for r in rows)
        corrections = sum(int(r["corrections"]) for r in rows)
        counts = {t.topic: t.count for t in bag_info(tmp / "bag").topics}
    sim_s = steps * period
    return [
        f"| lockstep teaching run, car_balance, 14 episodes | {steps} ticks = {sim_s:.0f} s simulated in {wall:.0f} s wall (incl. start-up): {sim_s / wall:.1f}x real time |",
        f"| recorder vs learner, same run | /taspl/step {counts.get('/taspl/step')} recorded of {steps} steps taken; /taspl/correction_applied {counts.get('/taspl/correction_applied')} of {corrections}; {sum(counts.values())} messages on {len(counts)} topics |",
    ] + ([f"(bringup exit {run.returncode})"] if run.returncode else [])


if __name__ == "__main__":
    print("| what | figure |\n|---|---|")
    print(*learner_compute(), sep="\n", flush=True)
    for row in latency():
        print(row, flush=True)
    for row in lockstep_run():
        print(row, flush=True)
