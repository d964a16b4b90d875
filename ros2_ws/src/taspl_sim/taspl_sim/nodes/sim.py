"""sim: the MuJoCo task world on ROS 2.

Lockstep mode advances exactly one control period per joint command on
/forward_position_controller/commands, publishing the mocap poses of every
mocap instant of that period (100 Hz of simulated time), then the joint
states, the true state and /clock at its end; all reliable and
transient-local, so the loop is deterministic and nothing is dropped.
Real-time mode steps with the wall clock (times `real_time_factor`) and
publishes with sensor-data QoS. Stamps are simulated time in both modes.

A command of the wrong length, with NaN/inf, beyond the joint limits or
implying a joint speed over the URDF limits (the real driver's command guard,
`TaskWorld.command_is_valid`), or any while a node not in `trusted_publishers`
publishes on the command topic, is rejected: one log line per run of refusals,
a count on ~/rejected_commands; the arm holds (in lockstep the world waits).
"""

from __future__ import annotations

import sys
import time
from typing import Any

import numpy as np
from geometry_msgs.msg import PoseStamped
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from rosgraph_msgs.msg import Clock as ClockMsg
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray

from taspl_core.nodes.node_main import YamlParameters, spin_node
from taspl_core.nodes.trusted_topic import TrustedTopic
from taspl_core.robot import JOINT_NAMES
from taspl_msgs.msg import TaskState
from taspl_msgs.srv import ResetEpisode, SetVariant
from taspl_sim.nodes.common import (
    COMMAND_QOS,
    LOCKSTEP_QOS,
    SENSOR_QOS,
    EpisodeClock,
    HandlingStats,
    Rejections,
    declare,
    stamp,
    task_state,
)
from taspl_sim.nodes.pose_cdr import pose_stamped_packer
from taspl_sim.nodes.viewer import Viewer
from taspl_sim.tasks.registry import VARIANTS, make_task
from taspl_sim.tasks.world import TaskWorld
from taspl_sim.tracking import pose_topic

PARAMETERS = {
    "task": "car_balance or object_pulling",
    "variant": "the task's variant (nominal, push, pivot_moved, long_string)",
    "mode": "lockstep (one control period per joint command) or realtime (wall clock)",
    "real_time_factor": "realtime mode: simulated seconds per wall-clock second",
    "control_period_s": "simulated seconds advanced per joint command in lockstep",
    "mocap_rate_hz": "rate of the mocap poses and joint states, in simulated time",
    "mocap_namespace": "poses go to <namespace>/<body>/pose",
    "seed": "seed of the first episode's randomised start",
    "reset_gap_s": "simulated time skipped at a reset (trackers restart their filters)",
    "episode_s": "episode length in simulated seconds; 0 keeps the task's own",
    "viewer": "open the MuJoCo viewer when a display exists",
    "viewer_overlay": "draw o_des, the last correction, the puck's path and the status in it",
    "command_topic": "joint position commands (Float64MultiArray, one per joint)",
    "trusted_publishers": "nodes whose joint commands move the arm ('*': any); while "
    "another publishes on command_topic, every command is refused and the arm holds",
    "idle_republish_s": "lockstep: re-send the latest joint states and /clock after this many "
    "wall seconds without a command (for late volatile subscribers); 0 = never",
}


class Sim(Node):
    """ROS wiring around TaskWorld (see the module docstring)."""

    def __init__(self, **node_kwargs: Any) -> None:
        """`node_kwargs` go to rclpy's Node (a context, parameter overrides: benchmarks)."""
        super().__init__("sim", **node_kwargs)
        p = declare(self, "sim", PARAMETERS)
        if p["mode"] not in ("lockstep", "realtime"):
            raise ValueError(f"mode must be lockstep or realtime, not {p['mode']!r}")
        self.p = p
        self.lockstep = p["mode"] == "lockstep"
        self.rng = np.random.default_rng(int(p["seed"]))
        self.rejections = Rejections(self, "~/rejected_commands", "joint command; the arm holds")
        self.handling = HandlingStats()
        self.viewer = Viewer(self, p["viewer_overlay"]) if p["viewer"] else None
        qos = LOCKSTEP_QOS if self.lockstep else SENSOR_QOS
        self._build(p["task"], p["variant"])
        self._switch_to = ""  # a mid-episode variant switch due at the end of this period
        self.clock = EpisodeClock(self.world.control_period, p["reset_gap_s"])
        self.joint_pub = self.create_publisher(JointState, "/joint_states", qos)
        self.clock_pub = self.create_publisher(ClockMsg, "/clock", qos)
        self.truth_pub = self.create_publisher(TaskState, "~/true_state", qos)
        self.pose_pubs = {
            b: self.create_publisher(PoseStamped, pose_topic(p["mocap_namespace"], b), qos)
            for b in self.world.task.tracked_bodies
        }
        self._pack_pose = pose_stamped_packer("world")
        self._joint_msg = JointState(name=list(JOINT_NAMES))
        topic, trusted = p["command_topic"], p["trusted_publishers"]
        self._trusted = TrustedTopic(self, topic, trusted, self._on_command, self.rejections.reject)
        self.create_subscription(Float64MultiArray, topic, self._trusted.offer, COMMAND_QOS)
        self.create_service(ResetEpisode, "~/reset", self._on_reset)
        self.create_service(SetVariant, "~/set_variant", self._on_set_variant)
        self._reset(-1)
        steady = Clock(clock_type=ClockType.STEADY_TIME)
        if not self.lockstep:
            period = 1.0 / p["mocap_rate_hz"] / p["real_time_factor"]
            self.create_timer(period, self._on_realtime, clock=steady)
        if self.lockstep and p["idle_republish_s"] > 0:
            self._last_command = time.monotonic()
            self.create_timer(p["idle_republish_s"], self._on_idle, clock=steady)
        self.get_logger().info(
            f"sim {self.world.task.name} ({self.world.task.variant}) in {p['mode']} mode: "
            f"{self.world.substeps} x {self.world.model.opt.timestep * 1e3:g} ms per period, "
            f"mocap {sorted(self.pose_pubs)} under {p['mocap_namespace']}"
        )

    def _build(self, task: str, variant: str, keep_state: bool = False) -> None:
        kwargs = {"episode_seconds": self.p["episode_s"]} if self.p["episode_s"] > 0 else {}
        new, period = make_task(task, variant, **kwargs), self.p["control_period_s"]
        self.world = self.world.switched(new) if keep_state else TaskWorld(new, period)
        if self.viewer is not None:
            self.viewer.open(self.world)
        dt = self.world.model.opt.timestep
        self.mocap_every = max(1, round(1.0 / (self.p["mocap_rate_hz"] * dt)))

    def now_ns(self) -> int:
        return self.clock.now_ns(self.world.time)

    def _reset(self, seed: int) -> np.ndarray:
        """A new episode; the clock runs on over a gap and lands on a control tick."""
        rng = self.rng if seed < 0 else np.random.default_rng(seed)
        self.clock.next_episode(self.world.time)
        s = self.world.reset(rng)
        self.substep = 0
        if not self.lockstep:
            self._wall0, self._sim0 = time.monotonic(), self.world.time
        self._publish_samples()
        self._publish_period_end(s)
        return s

    def _on_command(self, msg: Float64MultiArray) -> None:
        q = np.asarray(msg.data, dtype=float)
        now = None if self.lockstep else self._sim_time_due()
        if (why := self.world.command_is_valid(q, now)) is not None:
            return self.rejections.reject(why)
        self.rejections.accepted()
        self.world.apply(q, now)
        if self.lockstep:
            self._last_command = time.monotonic()
            with self.handling.timing():
                self.world.advance(every=self._publish_poses, phase=self._mocap_due)
                self._after_advance()
                self._publish_joints()
                self._publish_period_end(self.world.state())

    def _on_idle(self) -> None:
        """Waiting for a command: repeat the joint states and clock (same stamp) for a late
        volatile controller; not poses or states (a duplicate TaskState is a new tick)."""
        if time.monotonic() - self._last_command >= self.p["idle_republish_s"]:
            self._publish_joints()
            self.clock_pub.publish(ClockMsg(clock=stamp(self.now_ns())))

    def _mocap_due(self) -> bool:
        self.substep += 1
        return self.substep % self.mocap_every == 0

    def _sim_time_due(self) -> float:
        """Real time: the simulated time now, between the physics' 10 ms advances."""
        return self._sim0 + (time.monotonic() - self._wall0) * self.p["real_time_factor"]

    def _on_realtime(self) -> None:
        due = self._sim_time_due()
        dt = self.world.model.opt.timestep
        steps = min(int((due - self.world.time) / dt), 10 * self.mocap_every)
        if steps <= 0:
            return
        self.world.advance(steps, every=self._publish_samples, phase=self._mocap_due)
        self._after_advance()
        self._publish_period_end(self.world.state())

    def _after_advance(self) -> None:
        """Never let a diverged simulation run on (reset it, say so); a variant switch asked
        for mid-episode lands here, so the period's end is published from the new world."""
        if self.world.diverged:
            self.get_logger().error("the simulation diverged; resetting the episode")
            self._reset(-1)
        elif self._switch_to:
            self._build(self.world.task.name, self._switch_to, keep_state=True)
            self._switch_to = ""

    def _publish_samples(self) -> None:
        self._publish_joints()
        self._publish_poses()

    def _publish_joints(self) -> None:
        msg, w = self._joint_msg, self.world
        msg.header.stamp = stamp(self.now_ns())
        msg.position, msg.velocity = w.joint_positions().tolist(), w.joint_velocities().tolist()
        self.joint_pub.publish(msg)

    def _publish_poses(self) -> None:
        sec, nanosec = divmod(self.now_ns(), 1_000_000_000)
        for body, pub in self.pose_pubs.items():
            b = self.world.data.body(body)
            pub.publish(self._pack_pose(sec, nanosec, b.xpos, b.xquat))
        if self.viewer is not None:
            self.viewer.sync()

    def _publish_period_end(self, s: np.ndarray) -> None:
        self.truth_pub.publish(task_state(self.world.task.spec, s, self.now_ns()))
        self.clock_pub.publish(ClockMsg(clock=stamp(self.now_ns())))

    def _on_reset(self, req: ResetEpisode.Request, res: ResetEpisode.Response):
        s = self._reset(int(req.seed))
        res.success, res.message = True, f"reset at t={self.now_ns() * 1e-9:.3f} s"
        res.state = task_state(self.world.task.spec, s, self.now_ns())
        return res

    def _on_set_variant(self, req: SetVariant.Request, res: SetVariant.Response):
        task, keep = self.world.task.name, req.keep_state
        res.success = req.variant in VARIANTS[task]
        if not res.success:
            res.message = f"{task} has no variant {req.variant!r}; choose from {VARIANTS[task]}"
            return res
        self._switch_to = req.variant if keep else ""  # kept: at the period's end (_after_advance)
        if not keep:
            self.clock.new_world(self.world.time)
            self._build(task, req.variant)
            self._reset(-1)
        res.message = f"{task} now in variant {req.variant}{' mid-episode' if keep else ''}"
        return res

    def close(self) -> None:
        """On shutdown (spin_node calls it): say how fast lockstep ran, close the viewer."""
        if self.lockstep:
            print(self.handling.line(self.world.substeps), flush=True)
        if self.viewer is not None:
            self.viewer.close()


def main(argv: list[str] | None = None) -> None:
    sys.exit(spin_node(Sim, "sim", __doc__, argv, (YamlParameters("taspl_sim", PARAMETERS),)))
