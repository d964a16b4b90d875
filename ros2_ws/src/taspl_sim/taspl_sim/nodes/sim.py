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
`TaskWorld.command_is_valid`), or any command while a node not in
`trusted_publishers` publishes on the command topic, is rejected: one log line per run of refusals, a
counter on ~/rejected_commands, and it is never applied: the arm holds (in
lockstep the world does not advance).
"""

from __future__ import annotations

import os
import sys
import time
from typing import Any

import numpy as np
from builtin_interfaces.msg import Time
from geometry_msgs.msg import PoseStamped
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from rosgraph_msgs.msg import Clock as ClockMsg
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray, Header, Int32, UInt32

from taspl_core.nodes.node_main import spin_node
from taspl_core.nodes.trusted_topic import TrustedTopic
from taspl_core.robot import JOINT_NAMES
from taspl_msgs.msg import TaskState
from taspl_msgs.srv import ResetEpisode, SetVariant
from taspl_sim.nodes.common import COMMAND_QOS, LOCKSTEP_QOS, SENSOR_QOS, declare, stamp
from taspl_sim.nodes.pose_cdr import pose_stamped_packer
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
        self.rejected = 0
        self._accepted_since_rejection = True
        self.handled = 0
        self.handling_s = 0.0
        self.handling_cpu_s = 0.0
        self.offset_ns = 0
        self.started = False
        self.viewer = None
        self._viewer_keys = None
        qos = LOCKSTEP_QOS if self.lockstep else SENSOR_QOS
        self._build(p["task"], p["variant"])
        self.joint_pub = self.create_publisher(JointState, "/joint_states", qos)
        self.clock_pub = self.create_publisher(ClockMsg, "/clock", qos)
        self.truth_pub = self.create_publisher(TaskState, "~/true_state", qos)
        self.rejected_pub = self.create_publisher(UInt32, "~/rejected_commands", 10)
        self.pose_pubs = {
            b: self.create_publisher(PoseStamped, pose_topic(p["mocap_namespace"], b), qos)
            for b in self.world.task.tracked_bodies
        }
        self._pack_pose = pose_stamped_packer("world")
        self._joint_msg = JointState(name=list(JOINT_NAMES))
        self._trusted = TrustedTopic(
            self, p["command_topic"], p["trusted_publishers"], self._on_command, self._reject
        )
        self.create_subscription(
            Float64MultiArray, p["command_topic"], self._trusted.offer, COMMAND_QOS
        )
        self.create_service(ResetEpisode, "~/reset", self._on_reset)
        self.create_service(SetVariant, "~/set_variant", self._on_set_variant)
        self._reset(-1)
        if not self.lockstep:
            period = 1.0 / p["mocap_rate_hz"] / p["real_time_factor"]
            self._wall0 = time.monotonic()
            self._sim0 = self.world.time
            steady = Clock(clock_type=ClockType.STEADY_TIME)
            self.create_timer(period, self._on_realtime, clock=steady)
        if self.lockstep and p["idle_republish_s"] > 0:
            self._last_command = time.monotonic()
            steady = Clock(clock_type=ClockType.STEADY_TIME)
            self.create_timer(p["idle_republish_s"], self._on_idle, clock=steady)
        if p["viewer"]:
            self._open_viewer()
        self.get_logger().info(
            f"sim {self.world.task.name} ({self.world.task.variant}) in {p['mode']} mode: "
            f"{self.world.substeps} x {self.world.model.opt.timestep * 1e3:g} ms per period, "
            f"mocap {sorted(self.pose_pubs)} under {p['mocap_namespace']}"
        )

    def _build(self, task: str, variant: str) -> None:
        kwargs = {"episode_seconds": self.p["episode_s"]} if self.p["episode_s"] > 0 else {}
        self.world = TaskWorld(make_task(task, variant, **kwargs), self.p["control_period_s"])
        dt = self.world.model.opt.timestep
        self.mocap_every = max(1, round(1.0 / (self.p["mocap_rate_hz"] * dt)))
        self.substep = 0

    def now_ns(self) -> int:
        return self.offset_ns + round(self.world.time * 1e9)

    def _reset(self, seed: int) -> np.ndarray:
        """A new episode; the clock runs on over a gap and lands on a control tick."""
        rng = self.rng if seed < 0 else np.random.default_rng(seed)
        if self.started:
            period_ns = round(self.world.control_period * 1e9)
            end = self.now_ns() + round(self.p["reset_gap_s"] * 1e9)
            self.offset_ns = -(-end // period_ns) * period_ns
        self.started = True
        s = self.world.reset(rng)
        self.substep = 0
        if not self.lockstep:
            self._wall0, self._sim0 = time.monotonic(), self.world.time
        self._publish_samples()
        self._publish_period_end(s)
        return s

    def _on_command(self, msg: Float64MultiArray) -> None:
        q = np.asarray(msg.data, dtype=float)
        now = None if self.lockstep else self.world.time
        if (why := self.world.command_is_valid(q, now)) is not None:
            return self._reject(why)
        self._accepted_since_rejection = True
        self.world.apply(q, now)
        if self.lockstep:
            self._last_command = time.monotonic()
            t0, c0 = time.perf_counter(), time.thread_time()
            self.world.advance(every=self._publish_poses, phase=self._mocap_due)
            self._check_physics()
            self._publish_joints()
            self._publish_period_end(self.world.state())
            self.handling_s += time.perf_counter() - t0
            self.handling_cpu_s += time.thread_time() - c0
            self.handled += 1

    def _reject(self, why: str) -> None:
        """A joint command not applied: counted, published, one log line per run."""
        self.rejected += 1
        if self._accepted_since_rejection:
            self.get_logger().warn(
                f"rejected joint command ({why}); the arm holds; {self.rejected} rejected so far"
            )
        self._accepted_since_rejection = False
        self.rejected_pub.publish(UInt32(data=self.rejected))

    def _on_idle(self) -> None:
        """Waiting for a command: repeat the latest joint states and clock (same stamp), so a
        controller that joined late with volatile QoS can start the loop. Poses and states are
        not repeated: a duplicate TaskState would read as a new tick."""
        if time.monotonic() - self._last_command >= self.p["idle_republish_s"]:
            self._publish_joints()
            self.clock_pub.publish(ClockMsg(clock=stamp(self.now_ns())))

    def _mocap_due(self) -> bool:
        self.substep += 1
        return self.substep % self.mocap_every == 0

    def _on_realtime(self) -> None:
        due = self._sim0 + (time.monotonic() - self._wall0) * self.p["real_time_factor"]
        dt = self.world.model.opt.timestep
        steps = min(int((due - self.world.time) / dt), 10 * self.mocap_every)
        if steps <= 0:
            return
        self.world.advance(steps, every=self._publish_samples, phase=self._mocap_due)
        self._check_physics()
        self._publish_period_end(self.world.state())

    def _check_physics(self) -> None:
        """Never let a diverged simulation run on: reset it, say so."""
        if np.all(np.isfinite(self.world.data.qpos)) and np.all(np.isfinite(self.world.data.qvel)):
            return
        self.get_logger().error("the simulation diverged; resetting the episode")
        self._reset(-1)

    def _publish_samples(self) -> None:
        self._publish_joints()
        self._publish_poses()

    def _publish_joints(self) -> None:
        msg = self._joint_msg
        msg.header.stamp = stamp(self.now_ns())
        msg.position = self.world.joint_positions().tolist()
        msg.velocity = self.world.joint_velocities().tolist()
        self.joint_pub.publish(msg)

    def _publish_poses(self) -> None:
        sec, nanosec = divmod(self.now_ns(), 1_000_000_000)
        d = self.world.data
        for body, pub in self.pose_pubs.items():
            b = d.body(body)
            pub.publish(self._pack_pose(sec, nanosec, b.xpos, b.xquat))
        if self.viewer is not None and self.viewer.is_running():
            self.viewer.sync()

    def _publish_period_end(self, s: np.ndarray) -> None:
        now = stamp(self.now_ns())
        spec = self.world.task.spec
        self.truth_pub.publish(
            TaskState(
                header=_header(now, "world"),
                s=s.tolist(),
                names=list(spec.state_names),
                observed=list(spec.observed),
            )
        )
        self.clock_pub.publish(ClockMsg(clock=now))

    def _on_reset(self, req: ResetEpisode.Request, res: ResetEpisode.Response):
        s = self._reset(int(req.seed))
        spec = self.world.task.spec
        res.success, res.message = True, f"reset at t={self.now_ns() * 1e-9:.3f} s"
        res.state = TaskState(
            header=_header(stamp(self.now_ns()), "world"),
            s=s.tolist(),
            names=list(spec.state_names),
            observed=list(spec.observed),
        )
        return res

    def _on_set_variant(self, req: SetVariant.Request, res: SetVariant.Response):
        task = self.world.task.name
        if req.variant not in VARIANTS[task]:
            res.success = False
            res.message = f"{task} has no variant {req.variant!r}; choose from {VARIANTS[task]}"
            return res
        self.offset_ns = self.now_ns()
        self._build(task, req.variant)
        self._reset(-1)
        if self.viewer is not None:
            self.viewer.close()
            self._open_viewer()
        res.success, res.message = True, f"{task} now in variant {req.variant}"
        return res

    def close(self) -> None:
        """On shutdown (spin_node calls it): say how fast lockstep ran, close the viewer."""
        if self.lockstep:
            print(self.stats(), flush=True)
        if self.viewer is not None:
            self.viewer.close()

    def stats(self) -> str:
        """How fast the node steps while it works: physics plus publishing, per command."""
        if not self.handled:
            return "lockstep stats: no commands handled"
        steps = self.handled * self.world.substeps
        return (
            f"lockstep stats: {self.handled} periods, {self.handling_s / self.handled * 1e3:.3f} ms "
            f"per period, {steps / self.handling_s:.0f} mj_step/s while handling commands "
            f"(wall), {steps / self.handling_cpu_s:.0f} mj_step/s (thread CPU)"
        )

    def _open_viewer(self) -> None:
        if not os.environ.get("DISPLAY") and not os.environ.get("WAYLAND_DISPLAY"):
            self.get_logger().warn("viewer requested but there is no display; running headless")
            return
        import mujoco.viewer

        # Keys pressed in the viewer window go to the keyboard teacher (taspl_teleop).
        if self._viewer_keys is None:
            self._viewer_keys = self.create_publisher(Int32, "/taspl/viewer_key", 10)
        self.viewer = mujoco.viewer.launch_passive(
            self.world.model,
            self.world.data,
            key_callback=lambda key: self._viewer_keys.publish(Int32(data=int(key))),
        )


def _header(now: Time, frame_id: str) -> Header:
    return Header(stamp=now, frame_id=frame_id)


def main(argv: list[str] | None = None) -> None:
    sys.exit(spin_node(Sim, "sim", __doc__, argv))
