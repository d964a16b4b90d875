"""The agent notices, unasked, that the dynamics changed (method/change_detection), and only then."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
import torch

from taspl_core.bench.dynamics_change import (
    Stream,
    WatchSpec,
    check_executing_settings,
    teach,
    watch,
)
from taspl_core.envs.gym_tasks import TaskEnv
from taspl_core.method.agent import PilotingAgent
from taspl_core.method.change_detection import ChangeDetector, Settling, log_error
from taspl_core.method.settings import AgentConfig
from tests.quick_models import CAR, quick_car_agent


def detector(**changes) -> ChangeDetector:
    cfg = dataclasses.replace(AgentConfig(), **changes)
    return ChangeDetector.of(cfg)


def residual_of(x: float) -> np.ndarray:
    """A one-dim residual whose log squared error is x."""
    return np.array([np.exp(x / 2)])


def test_white_noise_never_alarms_and_a_rise_of_three_sds_is_found_in_ten_ticks() -> None:
    rng = np.random.default_rng(0)
    d = detector()
    noise = rng.normal(-5.0, 0.7, 200_000)
    assert not any(d.update(residual_of(x)) for x in noise)
    assert d.median == pytest.approx(-5.0, abs=0.15) and d.sd == pytest.approx(0.7, rel=0.2)
    risen = [d.update(residual_of(x)) for x in rng.normal(-5.0 + 3 * 0.7, 0.7, 40)]
    assert 5 <= risen.index(True) + 1 <= 14


def test_the_baseline_is_robust_to_odd_ticks_in_the_warmup() -> None:
    rng = np.random.default_rng(1)
    warm = rng.normal(0.0, 1.0, 200)
    warm[::20] = 50.0  # a lost marker every 20 ticks
    d = detector()
    for x in warm:
        d.update(residual_of(x))
    assert abs(d.median) < 0.3 and d.sd < 1.5
    assert not any(d.update(residual_of(x)) for x in rng.normal(0.0, 1.0, 10_000))


@pytest.mark.parametrize(("clip", "ticks"), [(3.0, 9), (4.0, 6)])
def test_wild_ticks_count_up_to_the_clip_and_one_alone_is_no_change(
    clip: float, ticks: int
) -> None:
    """A tick adds at most clip - drift sds of evidence: threshold 20, drift 0.5 takes 9 wild
    ticks at clip 3 and 6 at clip 4; one wild tick among nominal ones never alarms."""
    rng = np.random.default_rng(2)
    d = detector(change_clip=clip)
    for x in rng.normal(-5.0, 0.7, 200):
        d.update(residual_of(x))
    assert not any(d.update(residual_of(x)) for x in np.where(np.arange(2000) % 50, -5.0, 100.0))
    d.statistic = 0.0
    wild = [d.update(residual_of(100.0)) for _ in range(12)]
    assert wild.index(True) + 1 == ticks


def test_per_dim_finds_a_rise_on_a_dim_f_predicts_closely() -> None:
    """The car's moved pivot in small: dim 0 errs loosely (0.15 steps), dim 1 closely (0.02);
    dim 1's error grows eightfold. In steps the mean square hardly moves; per dim it does."""
    rng = np.random.default_rng(3)
    sizes = np.array([0.15, 0.02])
    found = {}
    for per_dim in (False, True):
        d = detector(change_per_dim=per_dim)
        for r in rng.normal(0.0, 1.0, (200, 2)) * sizes:
            d.update(r)
        assert not any(d.update(r) for r in rng.normal(0.0, 1.0, (5000, 2)) * sizes)
        risen = [d.update(r) for r in rng.normal(0.0, 1.0, (200, 2)) * sizes * [1.0, 8.0]]
        found[per_dim] = risen.index(True) + 1 if any(risen) else None
    assert found[True] is not None and found[True] <= 15 and found[False] is None


def test_in_steps_x_is_the_log_error_of_the_residual_bit_for_bit() -> None:
    """With change_per_dim off, the detector's x and baseline are log_error's own values (the
    figures measured before residuals were passed stay as they were)."""
    rng = np.random.default_rng(4)
    warm, later = rng.normal(0.0, 1.0, (200, 4)) * [0.15, 0.1, 0.03, 0.08], rng.normal(size=4)
    d = detector()
    for r in warm:
        d.update(r)
    xs = [log_error(r) for r in warm]
    assert d.median == float(np.median(xs))
    d.update(later)
    assert d.x == log_error(later)
    with pytest.raises(ValueError, match="one value per state dim"):
        d.update(0.5)  # a scalar x, as update() once took, is refused


def test_a_taut_dim_held_past_the_warmups_largest_is_a_change_at_once() -> None:
    """The puck's string: d never exceeds its reach, so d held more than change_taut_margin
    past the warm-up's largest shows a longer string on that tick, while f's error (here
    the same every tick) says nothing; within the margin, or with the margin 0, it is not."""
    taut = [np.array([v]) for v in np.linspace(0.20, 0.25, 200)]
    for margin, found in ((0.015, 1), (0.0, None)):
        d = detector(change_taut_margin=margin)
        for v in taut:
            d.update(residual_of(-5.0), v)
        assert d.armed and not d.update(residual_of(-5.0), None)  # nothing held: no test
        after = [d.update(residual_of(-5.0), np.array([v])) for v in (0.26, 0.27, 0.40)]
        assert (after.index(True) if any(after) else None) == found
        assert d.statistic == 0.0  # f's error alone saw no change
    assert d.beyond is None and d.taut_max is None  # not watched with the margin 0
    d = detector(change_taut_margin=0.015)
    for v in taut:
        d.update(residual_of(-5.0), v)
    assert d.update(residual_of(-5.0), np.array([0.40]))
    assert d.beyond.tolist() == [0.40] and d.taut_max.tolist() == [0.25]


def test_bad_detector_settings_are_one_line() -> None:
    with pytest.raises(ValueError, match="change_warmup is at least 10"):
        detector(change_warmup=3)
    with pytest.raises(ValueError, match="change_threshold > 0"):
        detector(change_threshold=0.0)
    with pytest.raises(ValueError, match="change_clip must exceed change_drift"):
        detector(change_clip=0.5)
    for bad in (-0.01, float("nan")):
        with pytest.raises(ValueError, match="change_taut_margin is at least 0"):
            detector(change_taut_margin=bad)
    with pytest.raises(ValueError, match="settle_window is at least 1"):
        Settling(0, 0.05)


def test_executing_settings_the_taught_models_cannot_run_are_refused_before_teaching() -> None:
    """bench_dynamics_change teaches with the task's defaults; the executing agent may change
    how it executes and detects, not the action space or the models' shapes."""
    puck = "taspl/ObjectPulling-v0"
    with pytest.raises(ValueError, match=r"^iidm: .*\(iidm=discrete\)"):
        check_executing_settings(puck, {"iidm": "cem"})
    with pytest.raises(ValueError, match=r"^fdm_ensemble, fdm_layers: .*fdm_ensemble=5"):
        check_executing_settings(puck, {"fdm_ensemble": 1, "fdm_layers": [32, 32]})
    with pytest.raises(ValueError, match="unknown setting"):
        check_executing_settings(puck, {"bogus": 1})
    # the same values as the defaults, and settings of execution and detection, run
    check_executing_settings(puck, {"fdm_ensemble": 5, "change_still": 0.1, "stall_escape": 0.1})
    check_executing_settings("taspl/CarBalance-v0", {"change_per_dim": False})
    # taught with other settings (--teach), the executing agent has them and may keep them
    check_executing_settings(puck, {"change_still": 0.1}, {"fdm_ensemble": 1})
    with pytest.raises(ValueError, match=r"^fdm_ensemble: .*fdm_ensemble=1"):
        check_executing_settings(puck, {"fdm_ensemble": 5}, {"fdm_ensemble": 1})


def test_settling_waits_for_the_error_to_stop_falling() -> None:
    s = Settling(window=10, tolerance=0.05)
    falling = [s.update(x) for x in np.repeat([3.0, 2.0, 1.0], 10)]
    assert not any(falling)
    flat = [s.update(1.0) for _ in range(10)]
    assert flat.index(True) == 9


def run_until_detected(stream: Stream, seconds: float) -> None:
    for _ in range(round(seconds / stream.dt)):
        stream.step()
        if stream.detections:
            return


@pytest.fixture(scope="module")
def car() -> PilotingAgent:
    return quick_car_agent(seed=3)


@pytest.mark.learning
def test_the_car_switched_to_push_mid_episode_is_detected_and_f_relearned(car) -> None:
    """The learner's agent executes the nominal car for 3 minutes without an alarm; the
    strut replaces the thread mid-episode, nobody tells it: within 10 s it
    relearns f afresh (pi_o kept: N_e random steps, then f online) and, once f's error
    settles, executes again."""
    stream = Stream.executing(CAR, car.policy, car.fdm, seed=3)
    agent, cfg = stream.agent, stream.agent.cfg
    stream.run_for(180.0)
    assert agent.mode == "execute" and agent.changes_detected == 0
    policy = {k: v.clone() for k, v in agent.policy.state_dict().items()}
    switch = stream.ticks
    stream.s = stream.env.unwrapped.switch_variant("push")
    run_until_detected(stream, 60.0)
    # Within 10 s (issue 16): the first few ticks after the switch err wildly, and the car's
    # z cap (change_clip 6) lets them count before the old f drives the car onto its end
    # stop and holds the tool still there, where f rightly predicts that nothing moves.
    assert agent.changes_detected == 1 and stream.detections[0] - switch <= 10.0 / stream.dt
    assert agent.mode == "explore"
    assert "the dynamics changed" in agent.notice
    stream.run_for(cfg.explore_steps * stream.dt)
    assert agent.mode == "relearn_dynamics"
    for _ in range(10 * cfg.settle_window):  # settled: a window no better than the last
        stream.step()
        if stream.returns:
            break
    assert agent.mode == "execute" and stream.returns
    assert agent.settling is None and "settled" in agent.notice
    for name, value in agent.policy.state_dict().items():
        assert torch.equal(value, policy[name]), f"pi_o changed: {name}"


@pytest.mark.learning
@pytest.mark.parametrize("teach_fit_updates", [0, 5000])
def test_f_fitted_on_e_when_teaching_ends_raises_no_alarm_where_the_online_f_did(
    teach_fit_updates: int,
) -> None:
    """The car's seed 9, taught as bench teaches it, its detector's drift 0.75: with the
    online f alone its nominal execution raises a false alarm after 191 s (f errs on the
    states the taught pi_o leads to, the last that teaching showed it); with f fitted on E
    when teaching ends (teach_fit_updates) the CUSUM stays below the threshold, in 30
    min at most 24 of its 30 (docs/benchmarks.md)."""
    policy, fdm, _ = teach(CAR, 9, teach_fit_updates=teach_fit_updates)
    stream = Stream.executing(CAR, policy, fdm, seed=9, change_drift=0.75)
    stream.run_for(240.0)
    assert bool(stream.detections) == (teach_fit_updates == 0)


@pytest.mark.learning
def test_without_the_setting_the_agent_executes_on_with_the_old_f(car) -> None:
    stream = Stream.executing(CAR, car.policy, car.fdm, seed=3, detect_dynamics_change=False)
    stream.run_for(60.0)
    stream.s = stream.env.unwrapped.switch_variant("push")
    stream.run_for(30.0)
    assert stream.agent.mode == "execute" and stream.agent.changes_detected == 0
    for name, value in stream.agent.fdm.state_dict().items():  # f as taught: nothing relearned
        assert torch.equal(value, car.fdm.state_dict()[name]), name


@pytest.mark.learning
def test_a_person_who_stops_the_random_steps_gets_f_fitted_on_those_taken(car) -> None:
    """Asked for execute while a fresh f is still being seeded (after a detection), the
    agent does not act with a blank f: it fits f on the random steps so far."""
    stream = Stream.executing(CAR, car.policy, car.fdm, seed=4)
    stream.run_for(60.0)
    stream.s = stream.env.unwrapped.switch_variant("push")
    run_until_detected(stream, 60.0)
    stream.run_for(10.0)
    agent = stream.agent
    assert agent.mode == "explore" and 0 < len(agent.dynamics.buffer) < agent.cfg.explore_steps
    blank = {k: v.clone() for k, v in agent.fdm.state_dict().items()}
    agent.set_mode("execute")
    assert agent.mode == "execute" and not agent.dynamics.needs_explore
    assert any(not torch.equal(v, blank[k]) for k, v in agent.fdm.state_dict().items())


@pytest.mark.learning
def test_the_benchmark_row_of_one_seed(car) -> None:
    """bench_dynamics_change's row: the nominal stream's false alarms, the delay in
    simulated s, the relearning time and the episodes after the return."""
    spec = WatchSpec(CAR, 3, "push", nominal_s=120.0, after_s=30.0)
    row = watch(spec, car.policy, car.fdm)
    assert row["nominal_s"] == 120.0 + 60.0 and row["false_alarms"] == 0  # and before the switch
    assert row["detected"] and 0 < row["delay_s"] <= 10.0
    assert row["relearn_s"] >= car.cfg.explore_steps * 0.2  # the N_e random steps at 5 Hz
    assert row["episodes_after"] >= 1


@pytest.mark.parametrize("still", [0.0, 0.1])
def test_a_stalled_robot_adds_nothing_to_the_detector_with_change_still(car, still) -> None:
    """The puck's weaker seeds stall for minutes (the tool held, or pressed on a bound),
    and as many identical ticks were read as that much evidence: with change_still the
    detector skips a tick on which no state dim moved, and counts every other."""
    stream = Stream.executing(CAR, car.policy, car.fdm, seed=5, change_still=still)
    agent = stream.agent
    stream.run_for(60.0)  # past the warm-up
    assert agent.mode == "execute" and agent.detector.armed
    ticks = agent.detector.ticks
    for _ in range(3):  # the world holds the state, whatever the action (3: no alarm yet)
        agent.act(stream.s)
        agent.observe(stream.s)
    assert agent.detector.ticks == ticks + (0 if still else 3)
    stream.run_for(10.0)  # the car moves again: every tick counts
    assert agent.detector.ticks > ticks + (0 if still else 3)


def test_change_still_is_a_tolerance_of_at_least_zero() -> None:
    env = TaskEnv(CAR)
    for bad in (-0.1, float("nan")):
        cfg = dataclasses.replace(AgentConfig(), change_still=bad)
        with pytest.raises(ValueError, match="change_still is at least 0 steps"):
            PilotingAgent.create(env.spec, env.task.state_scale, env.task.delta_scale, cfg, 0)
