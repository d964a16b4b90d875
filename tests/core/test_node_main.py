"""What every node's main (`node_main.spin_node`) sets up before its node runs."""

from __future__ import annotations

import json
import os
import subprocess
import sys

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
