"""The tracker's estimator (no ROS): agreement with MuJoCo, order independence, gaps, noise."""

from __future__ import annotations

import numpy as np
import pytest

from taspl_sim.tracking import StateEstimator, pose_topic
from tests.sim.conftest import world

PERIOD = 0.05


def _episode(task: str, ticks: int = 60, seed: int = 0):
    """Random actions; every 10 ms the poses of the tracked bodies, every 50 ms the true state."""
    w = world(task)
    w.reset(np.random.default_rng(seed))
    rng = np.random.default_rng(seed)
    samples, truth = [], {}

    def record() -> None:
        if round(w.time / w.model.opt.timestep) % 5 == 0:
            t_ns = round(w.time * 1e9)
            frame = [
                (b, t_ns, w.data.body(b).xpos.copy(), w.data.body(b).xquat.copy())
                for b in w.task.tracked_bodies
            ]
            samples.append(frame)

    samples.append(
        [
            (b, 0, w.data.body(b).xpos.copy(), w.data.body(b).xquat.copy())
            for b in w.task.tracked_bodies
        ]
    )
    truth[0] = w.state()
    for _ in range(ticks):
        w.apply(w.stepper.step(w.task.actions[rng.integers(len(w.task.actions))]).q)
        w.advance(every=record)
        truth[round(w.time * 1e9)] = w.state()
    return w.task, samples, truth


def _run(est: StateEstimator, samples) -> dict[int, np.ndarray]:
    out = {}
    for frame in samples:
        for body, t, p, q in frame:
            for e in est.add(body, t, p, q):
                out[e.stamp_ns] = e.s
    return out


def test_estimates_match_mujoco_once_per_period() -> None:
    task, samples, truth = _episode("car_balance", ticks=200)
    out = _run(StateEstimator(task, PERIOD, tau=0.01), samples)
    assert sorted(out) == sorted(truth)
    est = np.array([out[t] for t in sorted(truth)])
    true = np.array([truth[t] for t in sorted(truth)])
    np.testing.assert_allclose(est[:, [0, 2]], true[:, [0, 2]], atol=1e-9)
    # Random actions slam the track into its stops and the car into its ends: velocity jumps
    # that a filtered difference follows within a few samples.
    rms = np.sqrt(np.mean((est - true) ** 2, axis=0))
    assert rms[1] < 0.05 and rms[3] < 0.25, rms


def test_the_filter_tames_measurement_noise() -> None:
    task, samples, truth = _episode("car_balance", ticks=100)
    true = np.array([truth[t] for t in sorted(truth)])

    def rms(tau: float) -> np.ndarray:
        est = StateEstimator(task, PERIOD, tau=tau, noise_std=[0.002, 0, 0.002, 0], seed=1)
        out = _run(est, samples)
        return np.sqrt(np.mean((np.array([out[t] for t in sorted(truth)]) - true) ** 2, axis=0))

    raw, filtered = rms(0.0), rms(0.03)
    assert filtered[1] < 0.5 * raw[1] and filtered[3] < raw[3]


def test_puck_estimates_are_exact() -> None:
    task, samples, truth = _episode("object_pulling")
    out = _run(StateEstimator(task, PERIOD), samples)
    est = np.array([out[t] for t in sorted(truth)])
    true = np.array([truth[t] for t in sorted(truth)])
    np.testing.assert_allclose(est, true, atol=1e-9)


def test_delivery_order_across_bodies_does_not_matter() -> None:
    task, samples, _ = _episode("car_balance", ticks=20)
    in_order = _run(StateEstimator(task, PERIOD), samples)
    by_body = [[s for frame in samples for s in frame if s[0] == b] for b in task.tracked_bodies]
    shuffled = []
    for i in range(0, len(by_body[0]), 3):
        shuffled.append(by_body[0][i : i + 3] + by_body[1][i : i + 3])
    out = _run(StateEstimator(task, PERIOD), shuffled)
    assert sorted(out) == sorted(in_order)
    for t in in_order:
        np.testing.assert_array_equal(out[t], in_order[t])


def test_a_gap_restarts_the_velocity_and_duplicates_are_ignored() -> None:
    task, samples, _ = _episode("car_balance", ticks=10)
    est = StateEstimator(task, PERIOD, max_gap=0.25)
    _run(est, samples)
    body, t, p, q = samples[-1][0]
    assert est.add(body, t, p, q) == []
    later = [[(b, t + 2_000_000_000, p2 + 0.1, q2) for b, _, p2, q2 in samples[-1]]]
    (fresh,) = _run(est, later).values()
    assert fresh[1] == 0.0 and fresh[3] == 0.0


def test_noise_is_seeded_and_only_on_measured_dims() -> None:
    task, samples, truth = _episode("car_balance", ticks=10)
    noisy = _run(StateEstimator(task, PERIOD, noise_std=[0.01, 0, 0.01, 0], seed=3), samples)
    again = _run(StateEstimator(task, PERIOD, noise_std=[0.01, 0, 0.01, 0], seed=3), samples)
    assert all(np.array_equal(noisy[t], again[t]) for t in noisy)
    err = np.array([noisy[t][0] - truth[t][0] for t in truth])
    assert 0.003 < np.std(err) < 0.03
    with pytest.raises(ValueError):
        StateEstimator(task, PERIOD, noise_std=[0.01])


def test_pose_topic() -> None:
    assert pose_topic("/vrpn_mocap/", "car") == "/vrpn_mocap/car/pose"


def _vrpn_like(samples, offset_ns: int, jitter_ns: int, loss: float, shuffle_ns: int, seed: int):
    """The poses as vrpn_mocap sends them without use_vrpn_timestamps: each body stamped by
    its own clock (a fixed offset per body plus jitter), some lost (best effort), and
    delivered in arrival order, not stamp order. Returns (delivery, complete frame count)."""
    rng = np.random.default_rng(seed)
    arrivals, complete = [], 0
    for frame in samples:
        kept = 0
        for i, (body, t, p, q) in enumerate(frame):
            if i and rng.random() < loss:
                continue
            kept += 1
            stamp = t + i * offset_ns + int(rng.integers(-jitter_ns, jitter_ns + 1))
            arrivals.append((stamp + int(rng.integers(0, shuffle_ns + 1)), (body, stamp, p, q)))
        complete += kept == len(frame)
    arrivals.sort(key=lambda a: a[0])
    return [[sample] for _, sample in arrivals], complete


@pytest.mark.parametrize("offset_ns", [30_000, 600_000, 2_000_000])
def test_streams_stamped_per_body_lose_no_complete_frame(offset_ns: int) -> None:
    """0.6 ms apart, two bodies never formed a frame (0 states from 400 frames); now every
    frame whose bodies all arrived is used, and the lost ones are counted."""
    task, samples, truth = _episode("car_balance", ticks=80)
    delivery, complete = _vrpn_like(
        samples, offset_ns, jitter_ns=200_000, loss=0.03, shuffle_ns=3_000_000, seed=4
    )
    est = StateEstimator(task, PERIOD, tau=0.01, sync_ns=4_000_000)
    out = _run(est, delivery)
    # Every complete frame is used (the newest may still wait for its partner's next sample).
    assert complete - 1 <= est.frames <= complete and est.dropped == len(samples) - complete
    assert len(out) >= 0.9 * len(truth)  # a state per period (a lost first frame skips one)
    est_x = np.array([out[t][0] for t in sorted(out)])
    nearest = [truth[min(truth, key=lambda k, t=t: abs(k - t))][0] for t in sorted(out)]
    np.testing.assert_allclose(est_x, nearest, atol=0.02)


def test_partner_samples_stay_bounded_while_the_reference_body_is_away() -> None:
    from taspl_sim.frames import FrameAssembler

    frames = FrameAssembler(("a", "b"), tolerance_ns=4_000_000, max_wait_ns=50_000_000)
    for k in range(10_000):  # 100 s of b alone
        frames.add("b", k * 10_000_000, k)
    assert len(frames._streams["b"].stamps) <= 6
    t = 9_999 * 10_000_000 - 300_000  # 0.3 ms before b's newest: paired with it at once
    assert frames.add("a", t, "a") == [(t, {"a": "a", "b": 9_999})]


def test_a_base_away_from_the_mocap_origin_gives_the_same_states() -> None:
    """The cell's mocap world is not the robot's: the base 1 m away and turned 90 degrees.
    With base_in_mocap the tracker measures in the base's frame, as in the simulator."""
    from scipy.spatial.transform import Rotation

    from taspl_sim.tracking import BaseFrame

    task, samples, _ = _episode("object_pulling", ticks=40)
    turn, shift = Rotation.from_euler("z", 90, degrees=True), np.array([1.0, 2.0, 0.1])

    def seen_by_mocap(p, q):
        return turn.apply(p) + shift, (turn * Rotation.from_quat(q, scalar_first=True)).as_quat(
            scalar_first=True
        )

    base = BaseFrame([*shift, *turn.as_quat(scalar_first=True)])
    moved = [[(b, t, *base.apply(*seen_by_mocap(p, q))) for b, t, p, q in f] for f in samples]
    direct = _run(StateEstimator(task, PERIOD), samples)
    through = _run(StateEstimator(task, PERIOD), moved)
    assert sorted(direct) == sorted(through)
    np.testing.assert_allclose(
        [through[t] for t in sorted(direct)], [direct[t] for t in sorted(direct)], atol=1e-9
    )
    wrong = _run(
        StateEstimator(task, PERIOD),
        [[(b, t, *seen_by_mocap(p, q)) for b, t, p, q in f] for f in samples],
    )
    assert not np.allclose(
        [wrong[t] for t in sorted(direct)], [direct[t] for t in sorted(direct)], atol=1e-3
    )
    with pytest.raises(ValueError, match="base_in_mocap needs x, y, z, qw, qx, qy, qz"):
        BaseFrame([0.0, 0.0, 0.0])
