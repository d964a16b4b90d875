"""What every node's main (`node_main.spin_node`) sets up before its node runs."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time

# A node that cannot start (ValueError) still passes through spin_node's set-up; the child
# then reports its thread pools as threadpoolctl and torch see them.
CHILD = """
import json, sys
import os
import torch
from threadpoolctl import threadpool_info, threadpool_limits
torch.set_num_threads(2)
threadpool_limits(limits=2)  # two threads a pool, whatever this machine's cores
from taspl_core.nodes.node_main import spin_node

def broken():
    raise ValueError("no such task")

code = spin_node(broken, "probe", "probe: a node that cannot start", ["probe"])
import numpy as np, scipy.linalg  # a pool loaded after the set-up, as a node's first solve
scipy.linalg.solve(np.eye(3), np.ones(3))
pools = {d["filepath"]: d["num_threads"] for d in threadpool_info()}
env = {k: os.environ.get(k) for k in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS")}
print(json.dumps({"code": code, "torch": torch.get_num_threads(), "pools": pools, "env": env}))
"""


def test_every_node_runs_its_blas_openmp_and_torch_pools_on_one_thread() -> None:
    # Measured: a second spin-waiting thread a pool takes a core from the lockstep graph.
    env = {k: v for k, v in os.environ.items() if k != "OMP_NUM_THREADS"}  # it limits itself
    out = subprocess.run(
        [sys.executable, "-c", CHILD], capture_output=True, text=True, env=env, timeout=120
    )
    assert out.returncode == 0, out.stderr
    report = json.loads(out.stdout.strip().splitlines()[-1])
    assert report["code"] == 1 and "no such task" in out.stderr
    assert report["torch"] == 1
    assert report["pools"] and set(report["pools"].values()) == {1}, report
    # and the pools a node loads later read one thread from the environment as they load
    assert report["env"] == {"OMP_NUM_THREADS": "1", "OPENBLAS_NUM_THREADS": "1"}


HUNG_TEARDOWN = """
import time
from rclpy.node import Node
from taspl_core.nodes import node_main

class Stuck(Node):
    def __init__(self):
        super().__init__("stuck")

    def close(self):
        print("closed", flush=True)

    def destroy_node(self):
        time.sleep(60)  # as rclpy's teardown was seen to hang

node_main.TEARDOWN_S = 1.0
node_main.spin_node(Stuck, "stuck", "stuck: a node whose teardown hangs", ["stuck"],
                    done=lambda node: True)
"""


def test_a_node_whose_rclpy_teardown_hangs_still_exits_saying_where() -> None:
    # Its close() (bags, models) has run; a hang after it must not leave an orphan.
    env = {k: v for k, v in os.environ.items() if k != "ROS_DOMAIN_ID"} | {"ROS_DOMAIN_ID": "91"}
    out = subprocess.run(
        [sys.executable, "-c", HUNG_TEARDOWN], capture_output=True, text=True, env=env, timeout=30
    )
    assert out.returncode == 1, (out.stdout, out.stderr)
    assert "closed" in out.stdout
    assert "Timeout" in out.stderr and "destroy_node" in out.stderr, out.stderr


SPIN_CHILD = """
import json, time
import rclpy
from rclpy.experimental import EventsExecutor
from taspl_core.nodes.node_main import spin_for

rclpy.init()
node = rclpy.create_node("spin_probe")
executor = EventsExecutor()
executor.add_node(node)
report = {}
for name, period, work in (("light", 0.002, 0.0), ("overloaded", 0.002, 0.005)):
    fired = []
    timer = node.create_timer(period, lambda: (fired.append(1), time.sleep(work)))
    start = time.monotonic()
    spin_for(executor, 0.3)
    report[name] = {"fired": len(fired), "took": time.monotonic() - start}
    node.destroy_timer(timer)
print(json.dumps(report))
executor.remove_node(node)
node.destroy_node()
executor.shutdown()
rclpy.shutdown()
"""


def test_spin_for_runs_many_callbacks_in_one_slice_and_ends_it_on_time_even_overloaded() -> None:
    # The nodes' loop: callbacks run in the executor's C++ loop for the whole slice (spin_once
    # would return after the first), and the slice ends on time even when callbacks never
    # let the queue empty (a timer whose work outlasts its period), so `done` is checked.
    env = {k: v for k, v in os.environ.items() if k != "ROS_DOMAIN_ID"} | {"ROS_DOMAIN_ID": "91"}
    out = subprocess.run(
        [sys.executable, "-c", SPIN_CHILD], capture_output=True, text=True, env=env, timeout=60
    )
    assert out.returncode == 0, out.stderr
    report = json.loads(out.stdout.strip().splitlines()[-1])
    for name in ("light", "overloaded"):
        assert report[name]["fired"] >= 10, report
        assert 0.25 <= report[name]["took"] < 1.5, report


BUSY_CHILD = """
import sys, time
from rclpy.node import Node
from taspl_core.nodes.node_main import spin_node

class Busy(Node):
    def __init__(self):
        super().__init__("busy")
        self.create_timer(0.002, lambda: time.sleep(0.005))  # never lets its queue empty
        print("ready", flush=True)

    def close(self):
        print("closed", flush=True)

sys.exit(spin_node(Busy, "busy", "busy: a node that cannot keep up", ["busy"]))
"""


def test_a_node_that_cannot_keep_up_still_stops_drains_and_closes_on_sigint() -> None:
    env = {k: v for k, v in os.environ.items() if k != "ROS_DOMAIN_ID"} | {"ROS_DOMAIN_ID": "91"}
    child = subprocess.Popen(
        [sys.executable, "-c", BUSY_CHILD], stdout=subprocess.PIPE, text=True, env=env
    )
    try:
        assert child.stdout.readline().strip() == "ready"
        time.sleep(0.5)
        child.send_signal(signal.SIGINT)
        sent = time.monotonic()
        code = child.wait(timeout=20)
        took = time.monotonic() - sent
    finally:
        child.kill()
    assert code == 0
    assert child.stdout.read().split() == ["closed"]
    assert took < 5.0, f"{took:.1f} s from SIGINT to exit"
