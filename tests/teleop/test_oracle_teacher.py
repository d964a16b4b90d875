"""The simulated teacher on the tasks' experts: towards the goal, seeded, dead band, decay."""

from __future__ import annotations

import numpy as np
import pytest

from taspl_core.algorithms.oracle_teacher import BadState, SimulatedTeacher
from taspl_sim.tasks import car_balance, object_pulling

CAR_BAND = (0.0125, 0.0125)  # 0.25 * e_o
PUCK_BAND = (0.005, 0.005)


def always(expert, band) -> SimulatedTeacher:
    return SimulatedTeacher(expert, band, p0=1.0, beta=0.0, seed=0)


def test_car_corrections_point_to_the_centre_and_to_rest() -> None:
    teacher = always(car_balance.expert_difference, CAR_BAND)
    rng = np.random.default_rng(3)
    for _ in range(200):
        x, xdot = rng.uniform(-0.4, 0.4), rng.uniform(-0.3, 0.3)
        h = teacher(np.array([x, xdot, 0.1, 0.0]))
        if abs(x) > CAR_BAND[0]:
            assert h[0] == -np.sign(x)  # x: towards the centre
        if x > 0.2 and xdot > 0.0:
            assert h[1] == -1  # far right and moving right: slow down / go left
    # Following the corrections o <- o + e * h (what PILOTING asks of o_des) ends centred, still.
    o = np.array([0.3, 0.0])
    for _ in range(200):
        o = o + 0.005 * teacher(np.array([*o, 0.0, 0.0]))
    assert abs(o[0]) < car_balance.CENTRED and abs(o[1]) < car_balance.CENTRED


def test_puck_corrections_lead_along_the_reference_path_to_its_end() -> None:
    teacher = always(object_pulling.expert_difference, PUCK_BAND)
    path = object_pulling.REFERENCE.points
    p, trace = path[0].copy(), []
    for _ in range(2000):
        p = p + 0.004 * teacher(np.array([*p, 0.2, 0.0]))
        trace.append(p.copy())
        if np.linalg.norm(p - path[-1]) < object_pulling.GOAL_RADIUS:
            break
    assert np.linalg.norm(p - path[-1]) < object_pulling.GOAL_RADIUS  # reached the goal
    # ... and stayed near the path all the way: h only says which of 8 directions, so the
    # puck zig-zags about the path by a few cm (it measured 3.6 cm at most here).
    off_path = max(object_pulling.REFERENCE.nearest(q)[1] for q in trace)
    assert off_path < 0.05


def test_same_seed_same_corrections_other_seed_other_ones() -> None:
    states = np.random.default_rng(0).uniform(-0.3, 0.3, size=(300, 4))

    def run(seed: int) -> np.ndarray:
        t = SimulatedTeacher(car_balance.expert_difference, CAR_BAND, 0.5, 1e-3, seed)
        return np.array([t(s) for s in states])

    a, b, c = run(7), run(7), run(8)
    np.testing.assert_array_equal(a, b)
    assert (a != c).any()
    assert 0 < np.count_nonzero(a.any(axis=1)) < len(states)


def test_feedback_probability_decays() -> None:
    t = SimulatedTeacher(car_balance.expert_difference, (0.0, 0.0), p0=0.8, beta=2e-3, seed=1)
    assert t.probability() == pytest.approx(0.8)
    given = [bool(t(np.array([0.3, 0.0, 0.0, 0.0])).any()) for _ in range(2000)]
    assert t.probability() == pytest.approx(0.8 * np.exp(-2e-3 * 2000))
    assert np.mean(given[:300]) > 0.6 and np.mean(given[-300:]) < 0.1
    assert t.corrections == sum(given)


def test_dead_band_silences_small_differences() -> None:
    t = always(car_balance.expert_difference, (0.05, 0.05))
    # x = 0.04: diff x -0.04 (inside), xdot wants -0.04 - 0.02 = -0.06 (outside)
    np.testing.assert_array_equal(t(np.array([0.04, 0.02, 0.0, 0.0])), [0, -1])
    np.testing.assert_array_equal(t(np.array([0.06, -0.06, 0.0, 0.0])), [-1, 0])


def test_a_state_it_cannot_judge_raises_but_still_advances_the_clock() -> None:
    t = always(car_balance.expert_difference, CAR_BAND)
    with pytest.raises(BadState):
        t(np.array([np.nan, 0.0, 0.0, 0.0]))
    wrong_dims = SimulatedTeacher(car_balance.expert_difference, (0.1,), 1.0, 0.0, 0)
    with pytest.raises(BadState):
        wrong_dims(np.zeros(4))
    assert t.t == 1 and wrong_dims.t == 1


@pytest.mark.parametrize(
    "kwargs", [{"p0": 1.5}, {"beta": -1.0}, {"dead_band": ()}, {"dead_band": (-0.1,)}]
)
def test_bad_settings_are_refused(kwargs: dict) -> None:
    args = {"dead_band": (0.1,), "p0": 0.5, "beta": 0.0, "seed": 0, **kwargs}
    with pytest.raises(ValueError):
        SimulatedTeacher(car_balance.expert_difference, **args)
