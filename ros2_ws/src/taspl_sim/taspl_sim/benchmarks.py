"""Benchmarks of the robot world (docs/benchmarks.md): raw physics, the sim node, the loop.

`python -m taspl_sim.benchmarks` measures, in one run on this machine:
1. the raw mj_step rate of each scene;
2. the `sim` node's physics rate in lockstep (mj_step/s while it handles
   commands, publishing included) against (1), for each task;
3. the whole lockstep loop sim -> tracker -> trivial responder -> sim, in
   control ticks per second;
4. what one mocap pose costs the publishing thread, with nobody subscribed and
   with the real tracker subscribed in its own process, beside what the 2x
   budget of (2) leaves a control period for everything but physics;
5. what taking one pose costs a subscriber process (the events executor, as
   the nodes spin): as rclpy's message object, and as bytes read with
   `pose_cdr.read_pose_stamped`, the tracker's way; and the bytes again in the
   executor's C++ loop instead of one `spin_once` from Python a callback;
6. a pose published and taken by two nodes in one process (one executor), both
   sides, against a publish and a take in two processes.
The sim and tracker run as real processes on a private ROS domain.
"""

from __future__ import annotations

import argparse
import contextlib
import os
import random
import re
import shutil
import signal
import subprocess
import tempfile
import time
from collections.abc import Iterator
from typing import Any

import mujoco
import numpy as np

from taspl_sim.tasks.registry import VARIANTS, make_task
from taspl_sim.tasks.world import TaskWorld


def raw_rate(task: str, variant: str, steps: int) -> float:
    w = TaskWorld(make_task(task, variant))
    w.reset(np.random.default_rng(0))
    mujoco.mj_step(w.model, w.data)
    t0 = time.perf_counter()
    for _ in range(steps):
        mujoco.mj_step(w.model, w.data)
    return steps / (time.perf_counter() - t0)


def _domain_env(domain: int) -> dict[str, str]:
    """The environment of a node process on the private ROS domain `domain`."""
    return dict(os.environ, ROS_DOMAIN_ID=str(domain), ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST")


@contextlib.contextmanager
def _ros_context(domain: int) -> Iterator[Any]:
    """An rclpy context on the private ROS domain `domain`, shut down however the block ends."""
    import rclpy

    ctx = rclpy.Context()
    rclpy.init(context=ctx, domain_id=domain)
    try:
        yield ctx
    finally:
        rclpy.shutdown(context=ctx)


def lockstep_loop(task: str, ticks: int) -> tuple[float, str]:
    """Ticks/s of sim -> tracker -> responder -> sim, and the sim's own stats line."""
    domain = random.randint(150, 230)
    env = _domain_env(domain)
    logdir = tempfile.mkdtemp()
    procs = []
    for exe in ("sim", "tracker"):
        log = open(os.path.join(logdir, exe), "wb")  # noqa: SIM115 - closed with the process
        cmd = [exe, "--ros-args", "-p", f"task:={task}"]
        if exe == "sim":  # the responder stands in for the cartesian_controller
            cmd += ["-p", "trusted_publishers:=['bench_responder']"]
        procs.append((subprocess.Popen(cmd, env=env, stdout=log, stderr=subprocess.STDOUT), log))
    try:
        rate = _respond(task, ticks, domain)
    finally:
        for p, log in procs:
            p.send_signal(signal.SIGINT)
            p.wait(10)
            log.close()
    with open(os.path.join(logdir, "sim")) as f:
        stats = re.search(r"lockstep stats: .*", f.read())
    shutil.rmtree(logdir)
    return rate, stats.group(0) if stats else "no stats"


def _respond(task: str, ticks: int, domain: int) -> float:
    """Answer every TaskState with a hold command; return ticks/s (the first tick excluded)."""
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.node import Node
    from sensor_msgs.msg import JointState
    from std_msgs.msg import Float64MultiArray

    from taspl_msgs.msg import TaskState
    from taspl_sim.nodes.common import LOCKSTEP_QOS

    os.environ.update(ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST")
    with _ros_context(domain) as ctx:
        node = Node("bench_responder", context=ctx)
        executor = SingleThreadedExecutor(context=ctx)
        executor.add_node(node)
        pub = node.create_publisher(
            Float64MultiArray, "/forward_position_controller/commands", LOCKSTEP_QOS
        )
        hold = Float64MultiArray()
        count = [0, 0.0]

        def respond(_: TaskState) -> None:
            count[0] += 1
            if count[0] == 2:
                count[1] = time.perf_counter()
            if count[0] <= ticks + 1:
                pub.publish(hold)

        joints: list = []
        node.create_subscription(JointState, "/joint_states", joints.append, LOCKSTEP_QOS)
        while not joints:
            executor.spin_once(timeout_sec=0.1)
        hold.data = list(joints[-1].position)
        node.create_subscription(TaskState, "/taspl/state", respond, LOCKSTEP_QOS)
        deadline = time.monotonic() + 120
        while count[0] < ticks + 1 and time.monotonic() < deadline:
            executor.spin_once(timeout_sec=0.1)
        elapsed = time.perf_counter() - count[1]
        executor.shutdown()
        node.destroy_node()
        return (count[0] - 2) / elapsed


def isolated_node_rate(task: str, periods: int) -> float:
    """mj_step/s of the sim node's command handler in this process with nobody subscribed:
    its own cost (physics, poses, joint states, clock) without DDS delivery."""
    from std_msgs.msg import Float64MultiArray

    from taspl_sim.nodes.sim import Sim

    with _ros_context(random.randint(150, 230)) as ctx:
        node = Sim(context=ctx, parameter_overrides=_overrides(task))
        cmd = Float64MultiArray(data=node.world.joint_positions().tolist())
        for _ in range(10):
            node._on_command(cmd)
        t0 = time.thread_time()
        for _ in range(periods):
            node._on_command(cmd)
        rate = periods * node.world.substeps / (time.thread_time() - t0)
        node.destroy_node()
    return rate


def publish_cost(task: str, messages: int) -> tuple[float, float]:
    """Thread CPU (us) of one packed-pose publish with the sim's QoS: nobody subscribed, then
    the tracker (its own process) subscribed, as in the loop. Bursts of 10, as a period."""
    import rclpy
    from geometry_msgs.msg import PoseStamped

    from taspl_sim.nodes.common import LOCKSTEP_QOS, defaults
    from taspl_sim.nodes.pose_cdr import pose_stamped_packer
    from taspl_sim.tracking import pose_topic

    domain = random.randint(150, 230)
    with _ros_context(domain) as ctx:
        node = rclpy.create_node("bench_publisher", context=ctx)
        body = make_task(task, "nominal").tracked_bodies[0]
        pub = node.create_publisher(
            PoseStamped, pose_topic(defaults("sim")["mocap_namespace"], body), LOCKSTEP_QOS
        )
        pack = pose_stamped_packer("world")

        def per_publish() -> float:
            t0 = time.thread_time()
            for i in range(messages):
                pub.publish(pack(i, 0, (0.1, 0.2, 0.3), (1.0, 0.0, 0.0, 0.0)))
                if i % 10 == 9:
                    time.sleep(0.001)
            return (time.thread_time() - t0) / messages * 1e6

        alone = per_publish()
        tracker = subprocess.Popen(
            ["tracker", "--ros-args", "-p", f"task:={task}"],
            env=_domain_env(domain),
            stdout=subprocess.DEVNULL,
            stderr=subprocess.DEVNULL,
        )
        try:
            deadline = time.monotonic() + 30
            while pub.get_subscription_count() < 1 and time.monotonic() < deadline:
                time.sleep(0.05)
            if pub.get_subscription_count() < 1:
                raise RuntimeError("the tracker did not subscribe within 30 s")
            time.sleep(1.0)
            subscribed = per_publish()
        finally:
            tracker.send_signal(signal.SIGINT)
            tracker.wait(10)
            node.destroy_node()
        return alone, subscribed


def _take_poses(domain: int, raw: bool, messages: int, result: Any, own_loop: bool) -> None:
    """A subscriber process: its CPU (us) per pose taken, from the second pose on; spun as
    the nodes spin (a Python loop of `spin_once`), or `own_loop` in the executor's C++ loop
    (`spin_until_future_complete` for 0.1 s slices: not adopted, docs/benchmarks.md)."""
    import rclpy
    from geometry_msgs.msg import PoseStamped
    from rclpy.experimental import EventsExecutor
    from rclpy.task import Future

    from taspl_sim.nodes.common import LOCKSTEP_QOS
    from taspl_sim.nodes.pose_cdr import read_pose_stamped

    with _ros_context(domain) as ctx:
        node = rclpy.create_node("bench_taker", context=ctx)
        taken: list[float] = []

        def take(msg: Any) -> None:
            if raw:
                read_pose_stamped(msg)
            else:
                msg.header.stamp.sec, msg.pose.position.x, msg.pose.orientation.w  # noqa: B018
            taken.append(time.process_time())

        node.create_subscription(PoseStamped, "/bench/pose", take, LOCKSTEP_QOS, raw=raw)
        executor = EventsExecutor(context=ctx)
        executor.add_node(node)
        deadline = time.monotonic() + 60
        while len(taken) < messages and time.monotonic() < deadline:
            if own_loop:
                executor.spin_until_future_complete(Future(), timeout_sec=0.1)
            else:
                executor.spin_once(timeout_sec=0.1)
        result.put((taken[-1] - taken[0]) / (len(taken) - 1) * 1e6 if len(taken) > 1 else None)
        node.destroy_node()


def take_cost(messages: int) -> dict[str, float]:
    """CPU (us) a subscriber process spends per packed pose it takes: rclpy's message object
    against the bytes (a raw subscription, read with pose_cdr), and the bytes in the
    executor's own loop, the sim's QoS, bursts of 10; each kind twice, in an order and then its
    reverse (the mean), so a machine's drift weighs on every kind alike."""
    import multiprocessing

    import rclpy
    from geometry_msgs.msg import PoseStamped

    from taspl_sim.nodes.common import LOCKSTEP_QOS
    from taspl_sim.nodes.pose_cdr import pose_stamped_packer

    spawn = multiprocessing.get_context("spawn")
    domain = random.randint(150, 230)
    kinds = ("message", "bytes", "bytes, own loop")
    runs: dict[str, list[float]] = {kind: [] for kind in kinds}
    with _ros_context(domain) as ctx:
        node = rclpy.create_node("bench_publisher", context=ctx)
        pub = node.create_publisher(PoseStamped, "/bench/pose", LOCKSTEP_QOS)
        pack = pose_stamped_packer("world")
        for kind in (*kinds, *reversed(kinds)):
            result = spawn.Queue()
            args = (domain, kind != "message", messages, result, kind == "bytes, own loop")
            taker = spawn.Process(target=_take_poses, args=args)
            taker.start()
            deadline = time.monotonic() + 30
            while pub.get_subscription_count() < 1 and time.monotonic() < deadline:
                time.sleep(0.05)
            time.sleep(1.0)
            for i in range(messages):
                pub.publish(pack(i, 0, (0.1, 0.2, 0.3), (1.0, 0.0, 0.0, 0.0)))
                if i % 10 == 9:
                    time.sleep(0.001)
            if (cost := result.get(timeout=60)) is None:
                raise RuntimeError(f"the subscriber took fewer than 2 of {messages} poses")
            runs[kind].append(cost)
            taker.join(10)
            while pub.get_subscription_count() > 0 and time.monotonic() < deadline + 30:
                time.sleep(0.05)
        node.destroy_node()
    return {kind: sum(costs) / len(costs) for kind, costs in runs.items()}


def one_process_cost(messages: int) -> float:
    """CPU (us) of one packed pose published and taken (as bytes, read with pose_cdr) by two
    nodes in one process on one events executor, both sides: what composing the graph's
    nodes in one Python process would pay a pose, against a publish and a take in two."""
    import rclpy
    from geometry_msgs.msg import PoseStamped
    from rclpy.experimental import EventsExecutor

    from taspl_sim.nodes.common import LOCKSTEP_QOS
    from taspl_sim.nodes.pose_cdr import pose_stamped_packer, read_pose_stamped

    with _ros_context(random.randint(150, 230)) as ctx:
        publisher = rclpy.create_node("bench_publisher", context=ctx)
        taker = rclpy.create_node("bench_taker", context=ctx)
        pub = publisher.create_publisher(PoseStamped, "/bench/pose", LOCKSTEP_QOS)
        taken = [0]

        def take(data: bytes) -> None:
            read_pose_stamped(data)
            taken[0] += 1

        taker.create_subscription(PoseStamped, "/bench/pose", take, LOCKSTEP_QOS, raw=True)
        executor = EventsExecutor(context=ctx)
        executor.add_node(publisher)
        executor.add_node(taker)
        pack = pose_stamped_packer("world")
        deadline = time.monotonic() + 30
        while pub.get_subscription_count() < 1 and time.monotonic() < deadline:
            executor.spin_once(timeout_sec=0.05)
        if pub.get_subscription_count() < 1:
            raise RuntimeError("the taker did not subscribe within 30 s")
        t0 = time.process_time()
        for i in range(messages):
            pub.publish(pack(i, 0, (0.1, 0.2, 0.3), (1.0, 0.0, 0.0, 0.0)))
            if i % 10 == 9 or i == messages - 1:  # a burst of 10, then all taken, as in lockstep
                while taken[0] < i + 1 and time.monotonic() < deadline + 60:
                    executor.spin_once(timeout_sec=0.01)
        cost = (time.process_time() - t0) / messages * 1e6
        executor.shutdown()
        for node in (publisher, taker):
            node.destroy_node()
    if taken[0] < messages:
        raise RuntimeError(f"the taker took {taken[0]} of {messages} poses")
    return cost


def _period(task: str, raw: float) -> tuple[int, float]:
    """Messages the sim publishes per control period in lockstep (poses of every tracked body
    at the mocap rate, joint states, true state, clock) and that period's physics in us."""
    from taspl_sim.nodes.common import defaults

    world = TaskWorld(make_task(task, "nominal"))
    period_s = world.substeps * world.model.opt.timestep
    poses = round(defaults("sim")["mocap_rate_hz"] * period_s) * len(world.task.tracked_bodies)
    return poses + 3, world.substeps / raw * 1e6


def _overrides(task: str) -> list:
    from rclpy.parameter import Parameter

    return [Parameter("task", Parameter.Type.STRING, task)]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=50_000, help="mj_step calls per raw rate")
    parser.add_argument("--ticks", type=int, default=1000, help="control ticks per loop run")
    args = parser.parse_args()
    print("| scene | raw mj_step/s |\n|---|---|")
    raw = {}
    for task, variants in VARIANTS.items():
        for v in variants:
            raw[task, v] = raw_rate(task, v, args.steps)
            print(f"| {task} {v} | {raw[task, v]:,.0f} |")
    print(
        "\n| task | loop ticks/s | sim node mj_step/s (wall) | (thread CPU) | alone (thread CPU) "
        "| raw mj_step/s | overhead wall | CPU | alone |"
    )
    print("|---|---|---|---|---|---|---|---|---|")
    for task in VARIANTS:
        rate, stats = lockstep_loop(task, args.ticks)
        wall, cpu = (float(x) for x in re.findall(r"([\d.]+) mj_step/s", stats))
        alone = isolated_node_rate(task, max(100, args.ticks // 2))
        base = raw_rate(task, "nominal", args.steps)
        print(
            f"| {task} | {rate:.0f} | {wall:,.0f} | {cpu:,.0f} | {alone:,.0f} | {base:,.0f} | "
            f"{base / wall:.2f}x | {base / cpu:.2f}x | {base / alone:.2f}x |"
        )
    print(
        "\n| task | pose publish, nobody subscribed (us) | tracker subscribed (us) "
        "| physics a period (us) = the 2x budget for the rest | messages a period | "
        "their publishes (us) |"
    )
    print("|---|---|---|---|---|---|")
    subscribed = {}
    for task in VARIANTS:
        alone, subscribed[task] = publish_cost(task, 20 * args.ticks)
        n, physics = _period(task, raw[task, "nominal"])
        print(
            f"| {task} | {alone:.1f} | {subscribed[task]:.1f} | {physics:.0f} | {n} "
            f"| {n * subscribed[task]:.0f} |"
        )
    cost = take_cost(10 * args.ticks)
    print("\n| a pose taken by a subscriber | CPU us |\n|---|---|")
    print(f"| as rclpy's message object | {cost['message']:.1f} |")
    print(f"| as bytes, read_pose_stamped (the tracker) | {cost['bytes']:.1f} |")
    print(f"| as bytes, the executor's own loop | {cost['bytes, own loop']:.1f} |")
    two = subscribed["car_balance"] + cost["bytes"]  # publisher thread + taker process CPU
    print("\n| a pose published and taken as bytes, both sides | CPU us |\n|---|---|")
    print(
        f"| two processes (the car's publish with the tracker subscribed, plus the take) | {two:.1f} |"
    )
    one = sorted(one_process_cost(10 * args.ticks) for _ in range(3))
    print(
        f"| one process, two nodes on one executor (median of 3; range) | {one[1]:.1f} "
        f"({one[0]:.1f}-{one[2]:.1f}) |"
    )


if __name__ == "__main__":
    main()
