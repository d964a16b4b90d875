"""The sim and tracker nodes over DDS: the lockstep loop, determinism, accuracy, bad input."""

from __future__ import annotations

import time

import numpy as np
import pytest
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy, qos_profile_sensor_data
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray, UInt32

from taspl_core.robot import CartesianStepper
from taspl_msgs.msg import TaskState
from taspl_msgs.srv import ResetEpisode, SetVariant
from taspl_sim.tasks.registry import make_task
from tests.rosgraph import TRUST_ANY

pytestmark = pytest.mark.graph

LOCKSTEP = QoSProfile(
    depth=1000, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL
)
COMMANDS = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE)
"""As the cartesian_controller publishes them: reliable, volatile."""
CMD = "/forward_position_controller/commands"


class Loop:
    """The learner + cartesian_controller stand-in: one joint command per TaskState."""

    def __init__(self, graph, task: str, variant: str = "nominal") -> None:
        self.graph = graph
        self.task = make_task(task, variant)
        self.stepper = CartesianStepper(self.task.workspace, 0.05)
        self.pub = graph.publisher(Float64MultiArray, CMD, COMMANDS)

    def run(self, states: list, joints: list, actions: list[int]) -> None:
        """Reset the stepper from the joint state, then step each action after each TaskState."""
        self.graph.wait_until(lambda: bool(joints) and bool(states), 20, "first joint state/state")
        self.stepper.reset(np.array(joints[-1].position))
        for a in actions:
            n = len(states)
            self.pub.publish(
                Float64MultiArray(data=self.stepper.step(self.task.actions[a]).q.tolist())
            )
            self.graph.wait_until(lambda n=n: len(states) > n, 20, "the next TaskState")


def _spawn(graph, task: str, **extra: str):
    args = [f"task:={task}", *(f"{k}:={v}" for k, v in extra.items())]
    sim = graph.spawn(["sim", "--ros-args", *TRUST_ANY, *[x for a in args for x in ("-p", a)]])
    tracker = graph.spawn(["tracker", "--ros-args", "-p", f"task:={task}"])
    sim.wait_for_log("sim ")
    tracker.wait_for_log("tracking")
    return sim, tracker


def test_lockstep_same_seed_same_states_and_tracker_matches_truth(graph) -> None:
    _spawn(graph, "car_balance")
    loop = Loop(graph, "car_balance")
    actions = [4, 4, 4, 2, 2, 0, 0, 0, 0, 2, 2, 4, 3, 1, 2, 2, 2, 4, 4, 2]
    runs = []
    with (
        graph.subscription(TaskState, "/taspl/state", LOCKSTEP) as states,
        graph.subscription(TaskState, "/sim/true_state", LOCKSTEP) as truth,
        graph.subscription(JointState, "/joint_states", LOCKSTEP) as joints,
        graph.subscription(Clock, "/clock", LOCKSTEP) as clock,
    ):
        for _ in range(2):
            graph.wait_until(lambda: bool(states), 20, "the first state")
            res = graph.call(ResetEpisode, "/sim/reset", ResetEpisode.Request(seed=7))
            assert res.success and len(res.state.s) == 4
            graph.wait_until(
                lambda r=res: states and states[-1].header.stamp == r.state.header.stamp,
                20,
                "reset state",
            )
            start = len(states) - 1
            loop.run(states, joints, actions)
            graph.wait_until(lambda: len(truth) >= len(states), 20, "true states")
            runs.append(
                (
                    np.array([m.s for m in states[start:]]),
                    res.state.s,
                    [m.header.stamp for m in states[start:]],
                )
            )
        by_stamp = {(m.header.stamp.sec, m.header.stamp.nanosec): np.array(m.s) for m in truth}
        assert len(clock) >= 2 * len(actions)
    (a, s0a, _), (b, s0b, stamps) = runs
    assert a.shape == (len(actions) + 1, 4)
    np.testing.assert_array_equal(a, b)
    np.testing.assert_array_equal(s0a, s0b)
    assert np.ptp(a[:, 2]) > 0.05, "the commands should have tilted the track"
    est = b
    true = np.array([by_stamp[(t.sec, t.nanosec)] for t in stamps])
    np.testing.assert_allclose(est[:, [0, 2]], true[:, [0, 2]], atol=1e-6)
    # Filtered finite differences at 100 Hz lag the true velocities a little.
    assert np.max(np.abs(est[:, 1] - true[:, 1])) < 0.05
    assert np.max(np.abs(est[:, 3] - true[:, 3])) < 0.6
    assert est[0, 1] == 0.0 and est[0, 3] == 0.0


@pytest.mark.parametrize("task", ["car_balance", "object_pulling"])
def test_the_ros_loop_is_the_gymnasium_env(graph, task: str) -> None:
    """Same seed, same actions: the sim node's true states equal the env's, bit for bit."""
    import gymnasium as gym

    import taspl_sim.tasks

    _spawn(graph, task, seed="11")
    loop = Loop(graph, task)
    actions = [int(a) for a in np.random.default_rng(5).integers(len(loop.task.actions), size=25)]
    with (
        graph.subscription(TaskState, "/sim/true_state", LOCKSTEP) as truth,
        graph.subscription(JointState, "/joint_states", LOCKSTEP) as joints,
    ):
        loop.run(truth, joints, actions)
        ros = np.array([m.s for m in truth])
    env = gym.make(taspl_sim.tasks.ENV_IDS[task])
    s, _ = env.reset(seed=11)
    local = [s] + [env.step(a)[0] for a in actions]
    np.testing.assert_array_equal(ros, np.array(local))


def test_bad_commands_are_rejected_counted_and_never_applied(graph) -> None:
    sim, _ = _spawn(graph, "car_balance")
    pub = graph.publisher(Float64MultiArray, CMD, COMMANDS)
    with (
        graph.subscription(Clock, "/clock", LOCKSTEP) as clock,
        graph.subscription(UInt32, "/sim/rejected_commands") as rejected,
        graph.subscription(JointState, "/joint_states", LOCKSTEP) as joints,
    ):
        graph.wait_until(lambda: bool(clock) and bool(joints), 20, "the first clock")
        graph.wait_for_subscribers(pub)
        q = list(joints[-1].position)
        bad = [q[:6], [*q[:6], float("nan")], [*q[:6], float("inf")], [*q[:6], 3.2], [9.0] * 7]
        bad.append([q[0] + 1.0, *q[1:]])  # within the limits, but 20 rad/s for one period
        for data in bad:
            pub.publish(Float64MultiArray(data=data))
        graph.wait_until(lambda: rejected and rejected[-1].data == len(bad), 20, "6 rejections")

        def times() -> set[int]:
            return {c.clock.sec * 1_000_000_000 + c.clock.nanosec for c in clock}

        assert times() == {0}, "a rejected command advanced the simulation"
        pub.publish(Float64MultiArray(data=q))
        graph.wait_until(lambda: len(times()) == 2, 20, "a good command to advance")
    assert times() == {0, 50_000_000}
    assert sim.log().count("rejected joint command") == 1  # one line for a run of refusals
    assert sim.alive()


def _max_speed(joints: list) -> np.ndarray:
    """Each joint's fastest motion between successive /joint_states, rad/s of sim time."""
    t = np.array([m.header.stamp.sec + 1e-9 * m.header.stamp.nanosec for m in joints])
    q = np.array([m.position for m in joints])
    keep = np.diff(t) > 0
    return (np.abs(np.diff(q, axis=0))[keep] / np.diff(t)[keep, None]).max(axis=0)


def test_a_stray_publisher_moves_no_joint_faster_than_its_limit(graph) -> None:
    """Real time, as a second script on the domain would: A1 one radian off, at 100 Hz,
    then a ramp at 5 rad/s; the sim's command guard refuses both and the arm holds."""
    from taspl_core.robot import IiwaKinematics

    sim = graph.spawn(["sim", "--ros-args", *TRUST_ANY, "-p", "mode:=realtime"])
    sim.wait_for_log("realtime mode")
    pub = graph.publisher(Float64MultiArray, CMD, COMMANDS)
    with (
        graph.subscription(JointState, "/joint_states", qos_profile_sensor_data) as joints,
        graph.subscription(UInt32, "/sim/rejected_commands") as rejected,
    ):
        graph.wait_until(lambda: len(joints) > 2, 20, "joint states")
        graph.wait_for_subscribers(pub)
        q0 = np.array(joints[-1].position)
        for k in range(100):  # 1 s at 100 Hz
            offset = 1.0 if k < 50 else 0.05 * (k - 49)
            pub.publish(Float64MultiArray(data=[q0[0] + offset, *q0[1:]]))
            time.sleep(0.01)
        graph.wait_until(lambda: rejected and rejected[-1].data >= 90, 10, "the refusals")
        time.sleep(0.3)
        seen = list(joints)
    limits = IiwaKinematics().speed_limits
    assert np.all(_max_speed(seen) <= limits), np.degrees(_max_speed(seen))
    # Held, but for one command within a period's budget (the ramp's first): < 0.1 rad of the
    # 1 rad jump and the 2.5 rad ramp asked for.
    assert abs(seen[-1].position[0] - q0[0]) < 0.1
    assert sim.log().count("rejected joint command") == 2 and sim.alive()  # a run each


def test_a_late_volatile_subscriber_still_gets_joint_states(graph) -> None:
    """A controller that joins after the sim, with sensor-data QoS, can start the loop."""
    sim = graph.spawn(["sim", "--ros-args", "-p", "idle_republish_s:=0.5"])
    sim.wait_for_log("sim ")
    time.sleep(1.0)
    with graph.subscription(JointState, "/joint_states", qos_profile_sensor_data) as joints:
        graph.wait_until(lambda: bool(joints), 10, "a repeated joint state")
    assert list(joints[0].name) == [f"lbr_A{i}" for i in range(1, 8)]
    assert joints[0].header.stamp.sec == 0 and joints[0].header.stamp.nanosec == 0


def test_object_pulling_lockstep_and_variant_switch(graph) -> None:
    _spawn(graph, "object_pulling")
    loop = Loop(graph, "object_pulling")
    with (
        graph.subscription(TaskState, "/taspl/state", LOCKSTEP) as states,
        graph.subscription(JointState, "/joint_states", LOCKSTEP) as joints,
    ):
        loop.run(states, joints, [10] * 10)
        first = np.array([m.s for m in states])
        assert first.shape[1] == 4 and list(states[0].names) == ["x_p", "y_p", "d", "phi"]
        assert list(states[0].observed) == [0, 1]
        assert np.linalg.norm(first[-1, :2] - first[0, :2]) > 0.01, (
            "the string should drag the puck"
        )
        res = graph.call(SetVariant, "/sim/set_variant", SetVariant.Request(variant="long_string"))
        assert res.success, res.message
        graph.wait_until(lambda: states[-1].s[2] > 0.25, 20, "the longer string's start")
        bad = graph.call(SetVariant, "/sim/set_variant", SetVariant.Request(variant="push"))
        assert not bad.success and "long_string" in bad.message
        # mid-episode (keep_state): no reset, the clock one period on, the puck where it was,
        # the tool moved in to where the shorter string is just taut
        loop.run(states, joints, [10] * 15)
        before = np.array(states[-1].s)
        nominal = SetVariant.Request(variant="nominal", keep_state=True)
        kept = graph.call(SetVariant, "/sim/set_variant", nominal)
        assert kept.success and "mid-episode" in kept.message, kept.message
        loop.run(states, joints, [10])  # the switch lands at the end of this period
        loop.run(states, joints, [10])  # from the moved arm's joints; mocap sees the new world
        after = np.array(states[-1].s)
        stamps = [m.header.stamp.sec + m.header.stamp.nanosec * 1e-9 for m in states[-3:]]
        assert np.diff(stamps) == pytest.approx([0.05, 0.05], abs=1e-6)
        assert before[2] > 0.3 and np.linalg.norm(after[:2] - before[:2]) < 0.03
        assert after[2] == pytest.approx(make_task("object_pulling").geometry.reach, abs=0.01)


def test_realtime_mode_follows_the_wall_clock(graph) -> None:
    graph.spawn(["sim", "--ros-args", "-p", "mode:=realtime", "-p", "real_time_factor:=2.0"])
    with graph.subscription(Clock, "/clock", qos_profile_sensor_data) as clock:
        graph.wait_until(lambda: len(clock) > 5, 20, "clock ticks")
        t0, n0 = time.monotonic(), clock[-1].clock
        time.sleep(1.5)
        t1, n1 = time.monotonic(), clock[-1].clock
    sim_dt = (n1.sec - n0.sec) + (n1.nanosec - n0.nanosec) * 1e-9
    assert sim_dt / (t1 - t0) == pytest.approx(2.0, rel=0.25)


def test_tracker_pairs_vrpn_stamped_bodies_and_reports_drops_and_missing_bodies(graph) -> None:
    """As vrpn_mocap without use_vrpn_timestamps: each body stamped by its own clock 0.6 ms
    apart, best effort. Every control period gets its state; when the car's stream stops,
    the log says so once, and /diagnostics counts the lost frames."""
    from builtin_interfaces.msg import Time
    from diagnostic_msgs.msg import DiagnosticArray
    from geometry_msgs.msg import PoseStamped

    tracker = graph.spawn(
        ["tracker", "--ros-args", "-p", "reliable:=false", "-p", "status_period_s:=0.2"]
    )
    tracker.wait_for_log("tracking")
    pubs = {
        b: graph.publisher(PoseStamped, f"/mocap/{b}/pose", qos_profile_sensor_data)
        for b in ("track", "car")
    }
    for pub in pubs.values():
        graph.wait_for_subscribers(pub)

    def pose(t_ns: int) -> PoseStamped:
        msg = PoseStamped()
        msg.header.stamp = Time(sec=t_ns // 1_000_000_000, nanosec=t_ns % 1_000_000_000)
        msg.pose.position.z, msg.pose.orientation.w = 0.5, 1.0
        return msg

    with (
        graph.subscription(TaskState, "/taspl/state", qos_profile_sensor_data) as states,
        graph.subscription(DiagnosticArray, "/diagnostics") as diags,
    ):
        # Warm up until a state comes: best effort loses a body's first poses while the
        # tracker's subscriptions still match, which it rightly reports as missing.
        deadline = time.monotonic() + 10.0
        while not states and time.monotonic() < deadline:
            t = time.time_ns()
            pubs["track"].publish(pose(t))
            pubs["car"].publish(pose(t + 600_000))
            time.sleep(0.01)
        assert states, "no state from the warm-up poses"
        time.sleep(0.3)
        warm_log = len(tracker.log())
        t0 = time.time_ns()
        for k in range(150):  # 1.5 s at 100 Hz; the car's stream stops for 0.5 s in the middle
            t = t0 + k * 10_000_000
            pubs["track"].publish(pose(t))
            if not 60 <= k < 110:
                pubs["car"].publish(pose(t + 600_000))
            time.sleep(0.01)
        time.sleep(0.5)

        def status() -> dict[str, str]:
            for msg in reversed(diags):
                for s in msg.status:
                    if s.name == "tracker":
                        return {kv.key: kv.value for kv in s.values}
            return {}

        graph.wait_until(lambda: int(status().get("dropped_frames", 0)) >= 45, 10, "drops")
    assert len(states) >= 12, len(states)  # 1 s with both bodies: 20 states at 50 ms, best effort
    # 100 frames had both bodies; best effort on a loaded 2-core machine loses up to a third
    # of them (69 seen once in CI). Unpaired bodies (0.6 ms apart) would count none.
    assert int(status()["frames"]) >= 60
    log = tracker.log()[warm_log:]
    assert log.count("no poses of 'car'") == 1 and log.count("poses of 'car' again") == 1, log


def test_the_tracker_refuses_bad_poses_and_counts_them(graph) -> None:
    """A pose with NaN, one with no rotation, bytes cut short and bytes no reader can read
    are each refused, counted on ~/rejected_poses and said (once per run of refusals: a
    good pose ends a run)."""
    from geometry_msgs.msg import PoseStamped
    from rclpy.serialization import serialize_message

    tracker = graph.spawn(["tracker", "--ros-args", "-p", "reliable:=false"])
    tracker.wait_for_log("tracking")
    pub = graph.publisher(PoseStamped, "/mocap/car/pose", qos_profile_sensor_data)
    graph.wait_for_subscribers(pub)

    def pose(x: float, w: float) -> PoseStamped:
        msg = PoseStamped()
        msg.header.stamp.sec = 1
        msg.pose.position.x, msg.pose.orientation.w = x, w
        return msg

    good = pose(0.1, 1.0)
    bad = [
        pose(float("nan"), 1.0),
        pose(0.1, 0.0),
        serialize_message(good)[:30],
        b"\x00\x07\x00\x00" + bytes(8),  # XCDR2, which rclpy reads for the tracker: garbled
    ]
    with graph.subscription(UInt32, "/tracker/rejected_poses") as counts:
        for msg in bad:
            before = len(counts)
            for _ in range(50):  # best effort: again until the tracker has refused it
                pub.publish(msg)
                pub.publish(good)
                time.sleep(0.05)
                if len(counts) > before:
                    break
            assert len(counts) > before, f"{msg!r} was not refused"
    first = counts[0].data  # a count published before the subscription matched is lost
    assert [c.data for c in counts] == list(range(first, first + len(counts)))
    tracker.wait_for_log("car: NaN/inf or no rotation")
    tracker.wait_for_log("car: a PoseStamped cut short")
    tracker.wait_for_log("car: an unreadable PoseStamped")


def test_the_tracker_says_where_the_robot_base_is(graph) -> None:
    """base_in_mocap goes to /tf_static (mocap world -> lbr_link_0) where tf2_msgs exists (a
    Jazzy install); the pip set-up has none, and the tracker says so in one line."""
    args = ["tracker", "--ros-args", "-p", "base_in_mocap:=[0.8, -0.2, 0.0, 1.0, 0.0, 0.0, 0.0]"]
    try:
        from tf2_msgs.msg import TFMessage
    except ImportError:
        tracker = graph.spawn(args)
        tracker.wait_for_log("tf2_msgs is not installed: the base transform is not on /tf_static")
        return
    static = QoSProfile(depth=1, durability=DurabilityPolicy.TRANSIENT_LOCAL)
    with graph.subscription(TFMessage, "/tf_static", static) as tf:
        graph.spawn(args).wait_for_log("tracking")
        graph.wait_until(lambda: bool(tf), 20, "/tf_static")
    t = tf[-1].transforms[0]
    assert (t.header.frame_id, t.child_frame_id) == ("world", "lbr_link_0")
    assert (t.transform.translation.x, t.transform.translation.y) == (0.8, -0.2)
