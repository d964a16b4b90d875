"""learner: the PILOTING agent on ROS: TaskState + Correction in, StepCommand out.

Each TaskState on /taspl/state is one control tick. In lockstep the learner
waits (up to teacher_timeout) for the teacher's Correction stamped like that
state; in real time it uses the freshest correction no older than
correction_max_age, once. It publishes the chosen step on /taspl/step, the
desired observation on /taspl/desired and its LearnerStatus on /taspl/status,
updating pi_o only once the step is sent (PilotingAgent.act, then learn);
ends episodes by time or goal and resets the simulator through its service
(on a real robot: call ~/next_episode); logs every episode to
<checkpoint_dir>/episodes.csv and saves pi_o and f there.

Services: ~/set_mode (taspl_msgs/SetMode), ~/save_models and ~/load_models
(taspl_msgs/ModelIO), ~/next_episode (std_srvs/Trigger).
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from std_srvs.srv import Trigger

from taspl_core.method import learner_session as session
from taspl_core.method.settings import AgentConfig, from_flat
from taspl_core.nodes import qos
from taspl_core.nodes.episode_reset import ResetRequester
from taspl_core.nodes.node_main import declare_settings, spin_node
from taspl_core.robot.task_registry import make_task
from taspl_msgs.msg import Correction, LearnerStatus, StepCommand, TaskState
from taspl_msgs.srv import ModelIO, ResetEpisode, SetMode

RELIABLE, LATCHED = qos.RELIABLE, qos.LOCKSTEP
"""Lockstep states: one published before this node's subscription matched the tracker is
still delivered, or the loop would wait for it forever. (Corrections stay volatile, so
every teacher can connect; a late one only costs teacher_timeout.)"""
THROTTLE_S = 2.0


def _stamp_key(stamp) -> tuple[int, int]:
    return (stamp.sec, stamp.nanosec)


class Learner(Node):
    def __init__(self) -> None:
        super().__init__("learner")
        p = declare_settings(self, session.LearnerSettings(), AgentConfig())
        self.cfg = cfg = from_flat(session.LearnerSettings(), p)
        # Timeouts and retries run on wall time: with use_sim_time, a lockstep world that waits
        # for this node stops the ROS clock, and timers on it would never fire.
        self._wall = Clock(clock_type=ClockType.STEADY_TIME)
        self.task = make_task(cfg.task, cfg.variant)
        spec = self.spec = self.task.spec
        self.agent = session.agent_from_parameters(spec, p, cfg.seed, cfg.mode)
        if cfg.load:
            loaded = self.agent.load(Path(cfg.checkpoint_dir), cfg.load_which)
            self.get_logger().info(f"loaded {', '.join(str(x) for x in loaded)}")
        self.session = session.LearnerSession(self.agent, self.task, cfg, self.get_logger().info)
        self.rejected = 0
        self.gate = session.EpisodeGate()
        self._pending_timer = None
        self._pairing = session.LockstepPairing()
        self._fresh = session.FreshCorrection(cfg.correction_max_age)

        state_qos = LATCHED if cfg.lockstep else qos.SENSOR
        self.create_subscription(TaskState, "/taspl/state", self._on_state, state_qos)
        self.correction_sub = self.create_subscription(
            Correction, "/taspl/correction", self._on_correction, RELIABLE
        )
        self.step_pub = self.create_publisher(StepCommand, "/taspl/step", RELIABLE)
        self.applied_pub = self.create_publisher(Correction, "/taspl/correction_applied", RELIABLE)
        self.desired_pub = self.create_publisher(TaskState, "/taspl/desired", RELIABLE)
        self.status_pub = self.create_publisher(LearnerStatus, "/taspl/status", RELIABLE)
        self._recorded = (self.desired_pub, self.status_pub, self.applied_pub)
        self.create_service(SetMode, "~/set_mode", self._on_set_mode)
        self.create_service(ModelIO, "~/save_models", self._on_save)
        self.create_service(ModelIO, "~/load_models", self._on_load)
        self.create_service(Trigger, "~/next_episode", self._on_next_episode)
        self.reset = None
        if cfg.reset_service:
            self.reset = ResetRequester(self, cfg.reset_service, self._wall, self._reset_done)
        explore = self.agent.mode == "explore"
        self.get_logger().info(
            f"learner ready: task {spec.name}, mode {self.agent.mode}"
            f"{f' for {self.agent.cfg.explore_steps} steps, then {cfg.mode}' if explore else ''}"
            f", {'lockstep' if cfg.lockstep else 'real time'}"
        )
        if cfg.lockstep and self.reset is not None:
            self.gate.close()  # hold the simulator's start-up state: the reset comes first
            self.reset.when_matched(self._missing, self._request_reset)
        else:
            self._request_reset()

    def _missing(self) -> list[str]:
        """Lockstep start-up: who must match before the first episode (the controller
        reading /taspl/step; with them waited for, a teacher and the recorder)."""
        unread = [p.topic_name for p in self._recorded if p.get_subscription_count() == 0]
        readers = self.step_pub.get_subscription_count()
        teachers = self.correction_sub.get_publisher_count()
        return session.missing_peers(self.cfg, readers, unread, teachers)

    def _reject(self, what: str) -> None:
        self.rejected += 1
        self.get_logger().warning(f"rejected {what}", throttle_duration_sec=THROTTLE_S)

    def _on_correction(self, msg: Correction) -> None:
        h = np.asarray(msg.h, dtype=np.int64)
        if error := session.correction_error(self.spec, h, msg.source):
            return self._reject(error)
        if not self.cfg.wait_for_teacher:
            return self._fresh.offer(msg, self._now()) if h.any() else None
        if paired := self._pairing.correction(_stamp_key(msg.header.stamp), msg):
            self._tick(*paired)

    def _now(self) -> float:
        return self.get_clock().now().nanoseconds * 1e-9

    def _on_state(self, msg: TaskState) -> None:
        s = np.asarray(msg.s, dtype=float)
        if error := session.state_error(self.spec, s, msg.names, msg.observed):
            return self._reject(error)
        if not self.gate.admit(_stamp_key(msg.header.stamp), msg):
            return
        if not self.cfg.wait_for_teacher:
            return self._tick(msg, self._fresh.take(self._now()))
        self._cancel_pending_timer()
        if paired := self._pairing.state(_stamp_key(msg.header.stamp), msg):
            return self._tick(*paired)
        self._pending_timer = self.create_timer(
            self.cfg.teacher_timeout, self._teacher_late, clock=self._wall
        )

    def _cancel_pending_timer(self) -> None:
        if self._pending_timer is not None:
            self.destroy_timer(self._pending_timer)
            self._pending_timer = None

    def _teacher_late(self) -> None:
        self._cancel_pending_timer()
        if (msg := self._pairing.give_up()) is not None:
            self.get_logger().warning(
                f"no correction within {self.cfg.teacher_timeout}s; acting without feedback",
                throttle_duration_sec=THROTTLE_S,
            )
            self._tick(msg, None)

    def _tick(self, msg: TaskState, correction: Correction | None) -> None:
        self._cancel_pending_timer()
        h = None if correction is None else np.asarray(correction.h, dtype=float)
        decision = self.session.tick(np.asarray(msg.s, dtype=float), h)
        if decision is None:
            return self._end_episode()
        if decision.corrected:
            self.applied_pub.publish(
                Correction(header=msg.header, h=list(correction.h), source=correction.source)
            )
        cmd = StepCommand(header=msg.header, action=decision.action)
        cmd.delta.x, cmd.delta.y, cmd.delta.z = (
            float(v) for v in self.task.actions[decision.action]
        )
        self.step_pub.publish(cmd)
        names = [self.spec.state_names[i] for i in self.spec.observed]
        o_des = [float(v) for v in decision.o_des]
        self.desired_pub.publish(
            TaskState(header=msg.header, s=o_des, names=names, observed=list(range(len(names))))
        )
        self.agent.learn()
        self._publish_status(msg.header)

    def _end_episode(self) -> None:
        self.get_logger().info(session.summary(self.session.end()))
        self._publish_status(None)
        if self.session.finished:
            self.get_logger().info(f"{self.cfg.max_episodes} episodes done; stopping")
            raise SystemExit(0)
        self._request_reset()

    def _request_reset(self) -> None:
        """Start the next episode: reset the simulator, or wait for ~/next_episode."""
        self.gate.close()
        self._cancel_pending_timer()
        self._pairing.give_up()
        if self.reset is None:
            self.get_logger().info(f"call ~/next_episode to start episode {self.session.number}")
            return
        self.reset.request(self.cfg.seed * 100_003 + self.session.number)

    def _reset_done(self, response: ResetEpisode.Response) -> None:
        if not response.success:
            self.get_logger().error(f"reset failed: {response.message}")
            raise SystemExit(1)
        self._start_after(_stamp_key(response.state.header.stamp))

    def _start_after(self, stamp: tuple[int, int]) -> None:
        if (held := self.gate.open(stamp)) is not None:
            self._on_state(held)

    def _publish_status(self, header) -> None:
        status = LearnerStatus(**self.session.status(self.rejected))
        if header is not None:
            status.header = header
        self.status_pub.publish(status)

    def _on_set_mode(self, request: SetMode.Request, response: SetMode.Response):
        response.success, response.message = self.session.set_mode(request.mode)
        if response.success:
            self.get_logger().info(response.message)
        else:  # rclpy's loggers want one severity per call site
            self.get_logger().warning(response.message)
        return response

    def _on_save(self, request: ModelIO.Request, response: ModelIO.Response):
        where = Path(request.path or self.cfg.checkpoint_dir)
        response.success, response.message = session.save_models(self.agent, where, request.which)
        return response

    def _on_load(self, request: ModelIO.Request, response: ModelIO.Response):
        where = Path(request.path or self.cfg.checkpoint_dir)
        response.success, response.message = session.load_models(self.agent, where, request.which)
        if not response.success:
            self.get_logger().error(response.message)
        return response

    def _on_next_episode(self, request: Trigger.Request, response: Trigger.Response):
        self._start_after((0, 0))
        response.success, response.message = True, f"episode {self.session.number} starts"
        return response

    def close(self) -> None:
        saved = self.agent.save(Path(self.cfg.checkpoint_dir))
        self.get_logger().info(f"saved {', '.join(str(x) for x in saved)}")


def main(argv: list[str] | None = None) -> int:
    settings = (session.LearnerSettings(), AgentConfig())
    return spin_node(Learner, "learner", __doc__, argv, settings)


if __name__ == "__main__":
    sys.exit(main())
