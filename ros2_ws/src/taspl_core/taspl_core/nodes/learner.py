"""learner: the PILOTING agent on ROS: TaskState + Correction in, StepCommand out.

Each TaskState on /taspl/state is one control tick, acted on with the teacher's
Correction stamped like it (lockstep; up to teacher_timeout) or the freshest one
(real time). Publishes the step on /taspl/step, o_des on /taspl/desired, LearnerStatus
on /taspl/status and, for a viewer, f's prediction and the paths of o (learner_views),
then updates pi_o (PilotingAgent.act, then learn).
Episodes end by time or goal; each is logged to <checkpoint_dir>/episodes.csv
and the models saved there (as new versions: a loaded file is never written).

Services: ~/set_mode (taspl_msgs/SetMode), ~/save_models and ~/load_models
(taspl_msgs/ModelIO), ~/pause (std_srvs/SetBool: hold the robot and the learning),
~/end_episode (std_srvs/Trigger: end it now), ~/next_episode (std_srvs/Trigger, where no
reset_service).
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from std_msgs.msg import Header

from taspl_core.graph.learner_setup import learner_spec
from taspl_core.method import learner_session as session
from taspl_core.method.settings import AgentConfig, from_flat
from taspl_core.nodes import qos
from taspl_core.nodes.episode_reset import EpisodeStarter
from taspl_core.nodes.learner_services import SessionServices
from taspl_core.nodes.learner_views import LearnerViews
from taspl_core.nodes.node_main import declare_settings, spin_node
from taspl_core.robot.steps import step_command
from taspl_core.robot.task_registry import make_task
from taspl_msgs.msg import Correction, LearnerStatus, StepCommand, TaskState
from taspl_msgs.srv import ModelIO

THROTTLE_S = 2.0


class Learner(Node):
    def __init__(self) -> None:
        super().__init__("learner")
        p = declare_settings(self, session.LearnerSettings(), AgentConfig())
        self.cfg = cfg = from_flat(session.LearnerSettings(), p)
        # Timeouts and retries run on wall time: with use_sim_time, a lockstep world that waits
        # for this node stops the ROS clock, and timers on it would never fire.
        self._wall = Clock(clock_type=ClockType.STEADY_TIME)
        self.task = make_task(cfg.task, cfg.variant)
        spec = self.spec = learner_spec(self.task, p)
        self.agent = session.agent_from_parameters(spec, p, cfg.seed, cfg.mode)
        if cfg.load:
            ok, message = session.load_models(self.agent, Path(cfg.checkpoint_dir), cfg.load_which)
            if not ok:
                self.get_logger().error(f"not starting: {message}")
                raise SystemExit(1)
            self.get_logger().info(message)
        self.session = session.LearnerSession(self.agent, self.task, cfg, self.get_logger().info)
        self.rejected = 0
        self._late = self.create_timer(cfg.teacher_timeout, self._teacher_late, clock=self._wall)
        self._late.cancel()  # armed while a lockstep state waits for its correction
        self._match = session.CorrectionMatch(cfg)

        # Lockstep states are TRANSIENT_LOCAL (one published before this node matched is still
        # delivered); corrections stay volatile, so every teacher can connect.
        state_qos = qos.LOCKSTEP if cfg.lockstep else qos.SENSOR
        self.create_subscription(TaskState, "/taspl/state", self._on_state, state_qos)
        self.correction_sub = self.create_subscription(
            Correction, "/taspl/correction", self._on_correction, qos.RELIABLE
        )
        self.step_pub = self.create_publisher(StepCommand, "/taspl/step", qos.RELIABLE)
        applied = "/taspl/correction_applied"
        self.applied_pub = self.create_publisher(Correction, applied, qos.RELIABLE)
        self.status_pub = self.create_publisher(LearnerStatus, "/taspl/status", qos.RELIABLE)
        self.views = LearnerViews(self, self.task)
        self._recorded = (*self.views.per_tick, self.status_pub, self.applied_pub)
        self.session_services = SessionServices(self)
        self.starter = EpisodeStarter(self, cfg.reset_service, self._wall, self._on_state)
        ready, *warnings = self.session.describe(cfg.lockstep)
        self.get_logger().info(ready)
        for line in warnings:
            self.get_logger().warning(line)
        if cfg.lockstep:
            self.starter.start_when_matched(self._missing, self._request_reset)
        else:
            self._request_reset()

    def _missing(self) -> list[str]:
        """Lockstep start-up: who must match before the first episode, by node name."""
        recorded = [p.topic_name for p in self._recorded]
        teachers = self.correction_sub.get_publisher_count()
        return session.missing_peers(
            self.cfg, self.get_subscriptions_info_by_topic, recorded, teachers
        )

    def _reject(self, what: str) -> None:
        self.rejected += 1
        self.get_logger().warning(f"rejected {what}", throttle_duration_sec=THROTTLE_S)

    def _on_correction(self, msg: Correction) -> None:
        h = np.asarray(msg.h, dtype=np.int64)
        if error := session.correction_error(self.spec, h, msg.source):
            return self._reject(error)
        key = session.stamp_key(msg.header.stamp)
        if paired := self._match.correction(key, msg, bool(h.any()), self._now()):
            self.tick(*paired)

    def _now(self) -> float:
        return self.get_clock().now().nanoseconds * 1e-9

    def _on_state(self, msg: TaskState) -> None:
        s = np.asarray(msg.s, dtype=float)
        if error := session.state_error(self.spec, s, msg.names, msg.observed):
            return self._reject(error)
        if not self.starter.admit(msg):
            return
        if paired := self._match.state(session.stamp_key(msg.header.stamp), msg, self._now()):
            return self.tick(*paired)
        self._late.reset()

    def resume(self) -> None:
        """After a pause: act on the held state (lockstep), or wait on for its teacher."""
        if (held := self.session.release(self.cfg.lockstep)) is not None:
            self.tick(*held)
        elif self._match.stamped.waiting:
            self._late.reset()

    def _teacher_late(self) -> None:
        self._late.cancel()
        if self.session.paused:  # a paused person's teacher is not late; resume re-arms this
            return
        if (msg := self._match.give_up()) is not None:
            self.get_logger().warning(
                f"no correction within {self.cfg.teacher_timeout}s; acting without feedback",
                throttle_duration_sec=THROTTLE_S,
            )
            self.tick(msg, None)

    def tick(self, msg: TaskState, correction: Correction | None) -> None:
        self._late.cancel()
        if self.session.paused and not self.session.end_requested:
            return self.session.hold(msg, correction)
        h = None if correction is None else np.asarray(correction.h, dtype=float)
        decision = self.session.tick(np.asarray(msg.s, dtype=float), h)
        if decision is None:
            self.views.prediction(msg.header, self.session.predicted)
            return self.end_episode(msg.header)
        if decision.corrected:
            self.applied_pub.publish(
                Correction(header=msg.header, h=list(correction.h), source=correction.source)
            )
        action, delta = step_command(self.task, decision.action, self.spec.continuous)
        cmd = StepCommand(header=msg.header, action=action)
        cmd.delta.x, cmd.delta.y, cmd.delta.z = (float(v) for v in delta)
        self.step_pub.publish(cmd)  # first: the rest is not on the robot's path
        self.session.foresee()
        self.views.prediction(msg.header, self.session.predicted)
        self.views.desired(msg.header, decision.o_des)
        self.agent.learn()
        self.publish_status(msg.header)

    def end_episode(self, header: Header) -> None:
        """The status stamped like the state it ended at, not by a lagging clock: bags pair so."""
        self.get_logger().info(session.summary(self.session.end()))
        self.views.episode_path(self.session.last_path)
        self.publish_status(header)
        if self.session.finished:
            self.get_logger().info(f"{self.cfg.max_episodes} episodes done; stopping")
            raise SystemExit(0)
        self._request_reset()

    def _request_reset(self) -> None:
        self._late.cancel()
        self._match.give_up()
        number = self.session.number
        self.starter.start(number, self.cfg.seed * 100_003 + number)

    def publish_status(self, header: Header | None) -> None:
        status = LearnerStatus(**self.session.status(self.rejected))
        status.header = header or Header(stamp=self.get_clock().now().to_msg())
        self.status_pub.publish(status)
        self.views.announce(self.agent)

    def close(self) -> None:
        where = Path(self.cfg.checkpoint_dir)
        self.session_services.answer(
            ModelIO.Response(), session.save_models(self.agent, where, "both")
        )


def main(argv: list[str] | None = None) -> int:
    settings = (session.LearnerSettings(), AgentConfig())
    return spin_node(Learner, "learner", __doc__, argv, settings)


if __name__ == "__main__":
    sys.exit(main())
