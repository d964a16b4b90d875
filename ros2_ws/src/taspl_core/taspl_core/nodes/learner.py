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
from rcl_interfaces.msg import ParameterDescriptor
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy, qos_profile_sensor_data
from std_srvs.srv import Trigger

from taspl_core.agent import MODES, AgentConfig, PilotingAgent, agent_config_from, check_mode
from taspl_core.episodes import Episode, EpisodeLog
from taspl_core.nodes.runner import spin_node
from taspl_core.tasks import make_task, task_names
from taspl_msgs.msg import Correction, LearnerStatus, StepCommand, TaskState
from taspl_msgs.srv import ModelIO, ResetEpisode, SetMode

RELIABLE = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE)
LATCHED = QoSProfile(
    depth=100, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL
)
"""Lockstep states: one published before this node's subscription matched the tracker is
still delivered, or the loop would wait for it forever. (Corrections stay volatile, so
every teacher can connect; a late one only costs teacher_timeout.)"""
THROTTLE_S = 2.0
MAX_PENDING_CORRECTIONS = 200
RESET_RETRY_S = 3.0
MATCH_POLL_S = 0.05


def _stamp_key(stamp) -> tuple[int, int]:
    return (stamp.sec, stamp.nanosec)


class Learner(Node):
    def __init__(self) -> None:
        super().__init__("learner")
        p = self._declare_parameters()
        # Timeouts and retries run on wall time: with use_sim_time, a lockstep world that waits
        # for this node stops the ROS clock, and timers on it would never fire.
        self._wall = Clock(clock_type=ClockType.STEADY_TIME)
        self.task = make_task(p["task"], p["variant"])
        spec = self.task.spec
        self.metric = getattr(self.task, "episode_metric", None)
        self.lockstep = p["lockstep"]
        self.wait_for_teacher = p["wait_for_teacher"]
        self.wait_for_recorder = p["wait_for_recorder"]
        self.teacher_timeout = p["teacher_timeout"]
        self.correction_max_age = p["correction_max_age"]
        self.control_period = 1.0 / p["control_rate"]
        seconds = p["episode_seconds"] or self.task.episode_seconds
        self.max_steps = max(1, round(seconds / self.control_period))
        self.max_episodes = p["max_episodes"]
        self.explore_steps = p["explore_steps"]
        self.explore_fit_updates = p["explore_fit_updates"]
        self.target_mode = check_mode(p["mode"])
        self.seed = p["seed"]
        self.checkpoint_dir = Path(p["checkpoint_dir"])
        self.reset_dynamics_on_relearn = p["reset_dynamics_on_relearn"]
        self.episode_log = EpisodeLog(self.checkpoint_dir / "episodes.csv")

        self.agent = PilotingAgent(
            spec,
            self._per_dim(p, "state_scale"),
            self._per_dim(p, "delta_scale"),
            agent_config_from(p),
            seed=self.seed,
            mode="explore" if self.explore_steps > 0 else self.target_mode,
        )
        if p["load"]:
            loaded = self.agent.load(self.checkpoint_dir, p["load_which"])
            self.get_logger().info(f"loaded {', '.join(str(x) for x in loaded)}")

        self.rejected = 0
        self.episode_number = 0
        self.episode: Episode | None = None
        self.resetting = False
        self._reset_future = None
        self._reset_retry = None
        self._held: TaskState | None = None
        self._episode_start = (0, 0)
        self.pending: TaskState | None = None
        self._pending_timer = None
        self._corrections: dict[tuple[int, int], Correction] = {}
        self._fresh: tuple[Correction, float] | None = None
        self._names = list(spec.state_names)

        state_qos = LATCHED if self.lockstep else qos_profile_sensor_data
        self.create_subscription(TaskState, "/taspl/state", self._on_state, state_qos)
        self.correction_sub = self.create_subscription(
            Correction, "/taspl/correction", self._on_correction, RELIABLE
        )
        self.step_pub = self.create_publisher(StepCommand, "/taspl/step", RELIABLE)
        self.applied_pub = self.create_publisher(Correction, "/taspl/correction_applied", RELIABLE)
        self.desired_pub = self.create_publisher(TaskState, "/taspl/desired", RELIABLE)
        self.status_pub = self.create_publisher(LearnerStatus, "/taspl/status", RELIABLE)
        self.create_service(SetMode, "~/set_mode", self._on_set_mode)
        self.create_service(ModelIO, "~/save_models", self._on_save)
        self.create_service(ModelIO, "~/load_models", self._on_load)
        self.create_service(Trigger, "~/next_episode", self._on_next_episode)
        self.reset_client = (
            self.create_client(ResetEpisode, p["reset_service"]) if p["reset_service"] else None
        )
        self.get_logger().info(
            f"learner ready: task {spec.name}, mode {self.agent.mode}"
            f"{f' for {self.explore_steps} steps, then {self.target_mode}' if self.explore_steps else ''}"
            f", {'lockstep' if self.lockstep else 'real time'}"
        )
        self._start_timer = None
        if self.lockstep and self.reset_client is not None:
            self.resetting = True  # hold the simulator's start-up state: the reset comes first
            self._waited = 0
            self._start_timer = self.create_timer(
                MATCH_POLL_S, self._start_when_matched, clock=self._wall
            )
        else:
            self._request_reset()

    def _start_when_matched(self) -> None:
        """Lockstep with a simulator to reset: start the first episode only once the controller
        reads /taspl/step (and, when waiting for them, a teacher writes /taspl/correction and
        the recorder reads every topic of this node). A step published before its reader
        matched would be lost: the loop would wait forever, or the bag would miss it.
        (Without a reset service a person starts each episode with ~/next_episode.)"""
        missing = []
        step_readers = 1 + self.wait_for_recorder
        if self.step_pub.get_subscription_count() < step_readers:
            who = "the controller and the recorder" if self.wait_for_recorder else "the controller"
            missing.append(f"{who} reading /taspl/step")
        if self.wait_for_recorder:
            missing += [
                f"the recorder reading {pub.topic_name}"
                for pub in (self.desired_pub, self.status_pub, self.applied_pub)
                if pub.get_subscription_count() == 0
            ]
        if self.wait_for_teacher and self.correction_sub.get_publisher_count() == 0:
            missing.append("a teacher writing /taspl/correction")
        if missing:
            self._waited += 1
            if self._waited % round(5.0 / MATCH_POLL_S) == 0:
                self.get_logger().warning(f"waiting for {' and '.join(missing)}")
            return
        self.destroy_timer(self._start_timer)
        self._start_timer = None
        self._request_reset()

    def _declare_parameters(self) -> dict:
        defaults = AgentConfig()
        spec = {
            "task": ("car_balance", f"the task: {', '.join(task_names())}"),
            "variant": ("nominal", "the task variant the robot is in (the IIDM's n(s) may use it)"),
            "state_scale": ([1.0], "per state dim: the inputs of pi_o and f are s / state_scale"),
            "delta_scale": ([1.0], "per state dim: f predicts (s' - s) / delta_scale"),
            "mode": ("teach", f"mode after the explore phase: {', '.join(MODES)}"),
            "explore_steps": (500, "N_e: random steps that seed f before `mode` starts (0: none)"),
            "explore_fit_updates": (1000, "extra f updates on E when the explore phase ends"),
            "lockstep": (True, "the simulator advances one control period per command"),
            "wait_for_teacher": (
                False,
                "lockstep: wait for the Correction stamped like each state",
            ),
            "wait_for_recorder": (
                False,
                "lockstep: start only once a recorder reads this node's topics (none is lost)",
            ),
            "teacher_timeout": (0.5, "seconds to wait for that Correction before acting without"),
            "correction_max_age": (0.2, "real time: seconds a correction stays fresh"),
            "control_rate": (20.0, "Hz; sets the steps per episode"),
            "episode_seconds": (0.0, "episode length in seconds (0: the task's own)"),
            "max_episodes": (0, "stop the node after this many episodes (0: never)"),
            "seed": (0, "seeds the agent and the simulator resets"),
            "checkpoint_dir": ("checkpoints", "folder of policy.pt, dynamics.pt and episodes.csv"),
            "load": (False, "load the models from checkpoint_dir at start"),
            "load_which": ("both", "which models to load: policy, dynamics or both"),
            "reset_service": ("/sim/reset", "ResetEpisode service of the simulator ('' : none)"),
            "reset_dynamics_on_relearn": (
                False,
                "relearn_dynamics starts f from scratch instead of from the current model",
            ),
            "policy_layers": (list(defaults.policy.layers), "hidden layer sizes of pi_o"),
            "policy_lr": (defaults.policy.lr, "learning rate of pi_o"),
            "policy_batch": (defaults.policy.batch, "batch size of pi_o updates"),
            "fdm_layers": (list(defaults.fdm.layers), "hidden layer sizes of f"),
            "fdm_lr": (defaults.fdm.lr, "learning rate of f"),
            "fdm_batch": (defaults.fdm.batch, "batch size of f updates"),
            "t_update": (defaults.t_update, "T: steps between batch updates of pi_o"),
            "policy_batch_updates": (defaults.policy_batch_updates, "pi_o updates per batch"),
            "fdm_updates_per_step": (defaults.fdm_updates_per_step, "f updates per step"),
            "online_fdm_in_teach": (defaults.online_fdm_in_teach, "f keeps learning in teach"),
            "buffer_demo": (defaults.buffer_demo, "capacity of D"),
            "buffer_experience": (defaults.buffer_experience, "capacity of E"),
        }
        return {
            name: self.declare_parameter(name, default, ParameterDescriptor(description=text)).value
            for name, (default, text) in spec.items()
        }

    def _per_dim(self, p: dict, name: str) -> tuple[float, ...]:
        values = tuple(float(v) for v in p[name])
        if len(values) != self.task.spec.state_dim or not all(v > 0 for v in values):
            raise ValueError(
                f"{name} needs {self.task.spec.state_dim} positive values for "
                f"{list(self.task.spec.state_names)}, got {list(values)}"
            )
        return values

    def _reject(self, what: str) -> None:
        self.rejected += 1
        self.get_logger().warning(f"rejected {what}", throttle_duration_sec=THROTTLE_S)

    def _valid_state(self, msg: TaskState) -> np.ndarray | None:
        s = np.asarray(msg.s, dtype=float)
        spec = self.agent.spec
        if s.shape != (spec.state_dim,):
            self._reject(f"TaskState with {s.size} values; {spec.name} has {spec.state_dim}")
            return None
        if not np.all(np.isfinite(s)):
            self._reject("TaskState with NaN/inf")
            return None
        if msg.names and list(msg.names) != self._names:
            self._reject(f"TaskState named {list(msg.names)}; expected {self._names}")
            return None
        if len(msg.observed) and tuple(msg.observed) != spec.observed:
            self._reject(
                f"TaskState observing {list(msg.observed)}; expected {list(spec.observed)}"
            )
            return None
        return s

    def _valid_correction(self, msg: Correction) -> np.ndarray | None:
        h = np.asarray(msg.h, dtype=np.int64)
        if h.shape != (self.agent.spec.obs_dim,) or not np.all(np.isin(h, (-1, 0, 1))):
            self._reject(
                f"Correction h={list(h)} from {msg.source!r}: needs "
                f"{self.agent.spec.obs_dim} values in -1, 0, +1"
            )
            return None
        return h

    def _on_correction(self, msg: Correction) -> None:
        h = self._valid_correction(msg)
        if h is None:
            return
        if self.wait_for_teacher:
            self._corrections[_stamp_key(msg.header.stamp)] = msg
            while len(self._corrections) > MAX_PENDING_CORRECTIONS:
                self._corrections.pop(next(iter(self._corrections)))
            if (
                self.pending is not None
                and _stamp_key(self.pending.header.stamp) in self._corrections
            ):
                self._act_on_pending()
        elif h.any():
            self._fresh = (msg, self._now())

    def _now(self) -> float:
        return self.get_clock().now().nanoseconds * 1e-9

    def _on_state(self, msg: TaskState) -> None:
        s = self._valid_state(msg)
        if s is None:
            return
        if self.resetting:
            self._held = msg
            return
        if _stamp_key(msg.header.stamp) < self._episode_start:
            return  # from before the reset
        if self.wait_for_teacher:
            self.pending = msg
            if _stamp_key(msg.header.stamp) in self._corrections:
                self._act_on_pending()
            else:
                self._cancel_pending_timer()
                self._pending_timer = self.create_timer(
                    self.teacher_timeout, self._teacher_late, clock=self._wall
                )
            return
        correction = None
        if self._fresh is not None and self._now() - self._fresh[1] <= self.correction_max_age:
            correction = self._fresh[0]
        self._fresh = None
        self._tick(msg, s, correction)

    def _cancel_pending_timer(self) -> None:
        if self._pending_timer is not None:
            self.destroy_timer(self._pending_timer)
            self._pending_timer = None

    def _teacher_late(self) -> None:
        self._cancel_pending_timer()
        if self.pending is not None:
            msg, self.pending = self.pending, None
            self.get_logger().warning(
                f"no correction within {self.teacher_timeout}s; acting without feedback",
                throttle_duration_sec=THROTTLE_S,
            )
            self._tick(msg, np.asarray(msg.s, dtype=float), None)

    def _act_on_pending(self) -> None:
        self._cancel_pending_timer()
        msg, self.pending = self.pending, None
        correction = self._corrections.pop(_stamp_key(msg.header.stamp))
        self._tick(msg, np.asarray(msg.s, dtype=float), correction)

    def _tick(self, msg: TaskState, s: np.ndarray, correction: Correction | None) -> None:
        if self.episode is None:
            self._begin_episode()
        if self.episode.observe(s):
            self._end_episode()
            return
        if self.agent.mode == "explore" and self.agent.steps >= self.explore_steps > 0:
            self._leave_explore()
        h = None if correction is None else np.asarray(correction.h, dtype=float)
        decision = self.agent.act(s, h)
        self.episode.act(s, decision.corrected)
        if decision.corrected:
            self.applied_pub.publish(
                Correction(header=msg.header, h=list(correction.h), source=correction.source)
            )
        delta = self.task.actions[decision.action]
        cmd = StepCommand(header=msg.header, action=decision.action)
        cmd.delta.x, cmd.delta.y, cmd.delta.z = (float(v) for v in delta)
        self.step_pub.publish(cmd)
        observed = [self._names[i] for i in self.agent.spec.observed]
        self.desired_pub.publish(
            TaskState(
                header=msg.header,
                s=[float(v) for v in decision.o_des],
                names=observed,
                observed=list(range(len(observed))),
            )
        )
        self.agent.learn()
        self._publish_status(msg.header)

    def _leave_explore(self) -> None:
        for _ in range(self.explore_fit_updates):
            self.agent.fit_dynamics_step()
        self.agent.set_mode(self.target_mode)
        self.get_logger().info(
            f"explored {self.agent.steps} steps (f loss {self.agent.fdm_loss:.4g}); "
            f"now {self.target_mode}"
        )

    def _begin_episode(self) -> None:
        self.episode = Episode(
            self.episode_number,
            self.agent.mode,
            self.max_steps,
            self.task.reward,
            self.task.success,
            self.metric,
        )

    def _end_episode(self) -> None:
        record = self.episode.record()
        self.episode_log.append(record)
        self.agent.end_episode()
        self.agent.save(self.checkpoint_dir)
        self.get_logger().info(
            f"episode {record.episode} ({record.mode}): return {record.episode_return:.1f}, "
            f"{record.steps} steps, feedback rate {record.feedback_rate:.3f}"
            f"{', goal reached' if record.success else ''}"
        )
        self._publish_status(None)
        self.episode = None
        self.episode_number += 1
        if self.max_episodes and self.episode_number >= self.max_episodes:
            self.get_logger().info(f"{self.max_episodes} episodes done; stopping")
            raise SystemExit(0)
        self._request_reset()

    def _request_reset(self) -> None:
        """Start the next episode: reset the simulator, or wait for ~/next_episode."""
        self.resetting = True
        self._held = None
        self._cancel_pending_timer()
        self.pending = None
        if self.reset_client is None:
            self.get_logger().info(f"call ~/next_episode to start episode {self.episode_number}")
            return
        if not self.reset_client.wait_for_service(timeout_sec=10.0):
            self.get_logger().error(f"no reset service {self.reset_client.srv_name}; stopping")
            raise SystemExit(1)
        self._send_reset()

    def _send_reset(self) -> None:
        """Ask for the reset; ask again if no reply comes (a reply sent before the
        server matched this client's reader is lost, a known DDS start-up race)."""
        self._cancel_reset_retry()
        request = ResetEpisode.Request(seed=self.seed * 100_003 + self.episode_number)
        self._reset_future = self.reset_client.call_async(request)
        self._reset_future.add_done_callback(self._reset_done)
        self._reset_retry = self.create_timer(RESET_RETRY_S, self._reset_late, clock=self._wall)

    def _reset_late(self) -> None:
        if self.resetting and self._reset_future is not None and not self._reset_future.done():
            self.reset_client.remove_pending_request(self._reset_future)
            self.get_logger().warning(f"no reply from {self.reset_client.srv_name}; asking again")
            self._send_reset()
        else:
            self._cancel_reset_retry()

    def _cancel_reset_retry(self) -> None:
        if self._reset_retry is not None:
            self.destroy_timer(self._reset_retry)
            self._reset_retry = None

    def _reset_done(self, future) -> None:
        if future is not self._reset_future or future.cancelled():
            return
        self._cancel_reset_retry()
        response = future.result()
        if not response.success:
            self.get_logger().error(f"reset failed: {response.message}")
            raise SystemExit(1)
        self._start_after(_stamp_key(response.state.header.stamp))

    def _start_after(self, stamp: tuple[int, int]) -> None:
        """Accept states from `stamp` on; one that raced ahead of the reply is not lost."""
        self.resetting = False
        self._episode_start = stamp
        held, self._held = self._held, None
        if held is not None:
            self._on_state(held)

    def _publish_status(self, header) -> None:
        status = LearnerStatus(
            mode=self.agent.mode,
            episode=self.episode_number,
            step=self.agent.steps,
            episode_return=self.episode.episode_return if self.episode else 0.0,
            feedback_rate=self.episode.feedback_rate if self.episode else 0.0,
            fdm_loss=self.agent.fdm_loss,
            policy_loss=self.agent.policy_loss,
            rejected=self.rejected,
        )
        if header is not None:
            status.header = header
        self.status_pub.publish(status)

    def _on_set_mode(self, request: SetMode.Request, response: SetMode.Response):
        try:
            mode = check_mode(request.mode)
        except ValueError as exc:
            response.success, response.message = False, str(exc)
            return response
        if mode == "relearn_dynamics" and self.reset_dynamics_on_relearn:
            self.agent.reset_dynamics()
        self.agent.set_mode(mode)
        self.target_mode = mode
        self.explore_steps = 0
        response.success, response.message = True, f"mode {mode}"
        self.get_logger().info(response.message)
        return response

    def _on_save(self, request: ModelIO.Request, response: ModelIO.Response):
        try:
            paths = self.agent.save(
                Path(request.path or self.checkpoint_dir), request.which or "both"
            )
        except (OSError, ValueError) as exc:
            response.success, response.message = False, f"save failed: {exc}"
            return response
        response.success, response.message = True, "saved " + ", ".join(str(x) for x in paths)
        return response

    def _on_load(self, request: ModelIO.Request, response: ModelIO.Response):
        try:
            paths = self.agent.load(
                Path(request.path or self.checkpoint_dir), request.which or "both"
            )
        except Exception as exc:  # a corrupt file raises whatever torch raises
            response.success = False
            response.message = f"load failed, current models kept: {exc}"
            self.get_logger().error(response.message)
            return response
        response.success, response.message = True, "loaded " + ", ".join(str(x) for x in paths)
        return response

    def _on_next_episode(self, request: Trigger.Request, response: Trigger.Response):
        self._start_after((0, 0))
        response.success, response.message = True, f"episode {self.episode_number} starts"
        return response

    def close(self) -> None:
        saved = self.agent.save(self.checkpoint_dir)
        self.get_logger().info(f"saved {', '.join(str(x) for x in saved)}")


def main(argv: list[str] | None = None) -> int:
    return spin_node(Learner, "learner", __doc__, argv)


if __name__ == "__main__":
    sys.exit(main())
