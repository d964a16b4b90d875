"""The lockstep loop with the real sim and tracker, the test playing the learner.

sim -> tracker -> /taspl/state -> oracle -> /taspl/correction; the test waits
for the oracle's answer to each state (as the learner does in lockstep),
sends a step, and the cartesian_controller turns it into the joint command
that advances the sim one period. Every state gets exactly one answer, and
the loop never stalls.
"""

from __future__ import annotations

import numpy as np
import pytest
from geometry_msgs.msg import Vector3

from taspl_msgs.msg import Correction, StepCommand, TaskState
from taspl_sim.tasks.registry import make_task
from tests.rosgraph import TRUST_ANY
from tests.teleop.helpers import LOCKSTEP

pytestmark = pytest.mark.graph

STEPS = 40


def stamp_key(msg) -> tuple[int, int]:
    return msg.header.stamp.sec, msg.header.stamp.nanosec


def test_every_state_answered_once_and_the_loop_runs(graph) -> None:
    task = make_task("car_balance")
    sim_time = ["-p", "use_sim_time:=true"]
    with (
        graph.subscription(TaskState, "/taspl/state", LOCKSTEP) as states,
        graph.subscription(Correction, "/taspl/correction", LOCKSTEP) as answers,
    ):
        procs = [
            graph.spawn(["sim", "--ros-args", "-p", "task:=car_balance", "-p", "seed:=3"]),
            graph.spawn(["tracker", "--ros-args", *sim_time]),
            graph.spawn(["cartesian_controller", "--ros-args", *sim_time, *TRUST_ANY]),
            graph.spawn(["oracle", "--ros-args", *sim_time, "-p", "seed:=1", "-p", "p0:=1.0"]),
        ]
        steps = graph.publisher(StepCommand, "/taspl/step")
        graph.wait_for_subscribers(steps)
        for i in range(STEPS):
            graph.wait_until(lambda n=i: len(states) > n, 30, f"state {i + 1}")
            key = stamp_key(states[i])
            graph.wait_until(
                lambda k=key: any(stamp_key(a) == k for a in answers), 30, f"answer {i + 1}"
            )
            h = next(a for a in answers if stamp_key(a) == key).h
            # Any valid action keeps the loop going; this one follows the sign of h on x.
            action = 3 if h[0] < 0 else 1 if h[0] > 0 else 2
            d = task.actions[action]
            cmd = StepCommand(action=action, delta=Vector3(x=d[0], y=d[1], z=d[2]))
            cmd.header = states[i].header
            steps.publish(cmd)
        graph.wait_until(lambda: len(states) > STEPS, 30, "the state after the last step")
    keys = [stamp_key(s) for s in states[: STEPS + 1]]
    assert len(set(keys)) == len(keys)  # one state per period, simulated time moving on
    answered = [stamp_key(a) for a in answers]
    assert answered[:STEPS] == keys[:STEPS]  # each state answered once, in order
    assert all(a.source == "oracle" and len(a.h) == 2 for a in answers)
    assert np.any([list(a.h) != [0, 0] for a in answers])  # p0 = 1: it does give feedback
    assert all(p.alive() for p in procs)
