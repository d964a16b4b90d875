"""Object pulling: the string only pulls, the reference clears the obstacles, the expert follows it,
and the long string needs a different tool path for the same puck path."""

from __future__ import annotations

import copy

import numpy as np
import pytest

from taspl_sim.tasks import object_pulling, reference_path
from taspl_sim.tasks.expert import run_expert
from tests.sim.conftest import hold, world


def _start(variant: str = "nominal"):
    w = world("object_pulling", variant, start_noise=0.0)
    s = w.reset(np.random.default_rng(0))
    return w, s


def _step_towards(w, direction: np.ndarray, ticks: int) -> np.ndarray:
    """Step the tool `ticks` times along the action closest to `direction` (largest size)."""
    acts = w.task.actions[:, :2]
    score = acts @ direction / (np.linalg.norm(acts, axis=1) + 1e-12) + np.linalg.norm(acts, axis=1)
    a = int(np.argmax(score))
    s = w.state()
    for _ in range(ticks):
        s = w.step_action(a)
    return s


def test_the_string_only_pulls() -> None:
    w, s0 = _start()
    towards = -np.array([np.cos(s0[3]), np.sin(s0[3])])
    s = _step_towards(w, towards, 6)
    s = hold(w, 5)
    assert np.linalg.norm(s[:2] - s0[:2]) < 0.002, "moving the tool towards the puck moved it"
    assert s[2] < s0[2] - 0.05
    away = np.array([np.cos(s0[3]), np.sin(s0[3])])
    s = _step_towards(w, away, 20)
    assert np.dot(s[:2] - s0[:2], away) > 0.03, "pulling did not drag the puck"
    assert s[2] == pytest.approx(w.task.geometry.reach, abs=0.005)


def test_reference_path_avoids_the_obstacles_and_matches_its_design() -> None:
    ref = reference_path.load()
    np.testing.assert_allclose(ref, reference_path.design(), atol=1e-5)
    g = object_pulling.VARIANTS["nominal"]
    for x, y, r in g.obstacles:
        clearance = np.min(np.hypot(ref[:, 0] - x, ref[:, 1] - y)) - r - g.puck_radius
        assert clearance > 0.02
    chord = np.linspace(ref[0], ref[-1], 100)
    assert any(
        np.min(np.hypot(chord[:, 0] - x, chord[:, 1] - y)) < r + g.puck_radius
        for x, y, r in g.obstacles
    ), "the straight line from start to goal should be blocked"


def test_hausdorff() -> None:
    a = np.array([[0.0, 0.0], [1.0, 0.0]])
    assert object_pulling.hausdorff(a, a) == 0.0
    assert object_pulling.hausdorff(a, a + np.array([0.0, 0.3])) == pytest.approx(0.3)
    assert object_pulling.hausdorff(a, np.array([[0.0, 0.0]])) == pytest.approx(1.0)


@pytest.fixture(scope="module")
def expert_runs() -> dict[str, dict]:
    return {
        v: run_expert(world("object_pulling", v), np.random.default_rng(0), dead_band=0.005)
        for v in object_pulling.VARIANTS
    }


@pytest.mark.parametrize("variant", sorted(object_pulling.VARIANTS))
def test_the_expert_pulls_the_puck_along_the_path(expert_runs, variant: str) -> None:
    run = expert_runs[variant]
    ref = object_pulling.REFERENCE.points
    assert run["success"], run["states"][-1]
    assert object_pulling.hausdorff(run["states"][:, :2], ref) < 0.10


def test_the_long_string_needs_a_different_tool_path(expert_runs) -> None:
    short, long = expert_runs["nominal"], expert_runs["long_string"]
    puck_gap = object_pulling.hausdorff(short["states"][:, :2], long["states"][:, :2])
    tool_gap = object_pulling.hausdorff(short["tools"][:, :2], long["tools"][:, :2])
    assert tool_gap > 0.1 and tool_gap > 2 * puck_gap


def test_null_prior_is_the_taut_string_and_the_current_angle() -> None:
    task = object_pulling.ObjectPullingTask("long_string")
    s = np.array([[0.5, 0.0, 0.2, 1.2], [0.4, 0.1, 0.3, -2.0]])
    np.testing.assert_allclose(
        task.spec.null_prior(s), [[task.geometry.reach, 1.2], [task.geometry.reach, -2.0]]
    )
    assert task.geometry.reach == pytest.approx(np.sqrt(0.4**2 - 0.126**2))


def _at_the_outer_radius():
    w, _ = _start()
    s = _step_towards(w, np.array([1.0, 0.0]), 40)
    return w, s


def test_the_steps_the_workspace_cuts_short_are_the_infeasible_ones() -> None:
    """`feasible` (the IIDM's `iidm_feasible`) agrees with the controller: with the tool
    against the outer radius the steps it leaves out are the ones the Cartesian stepper's
    workspace cuts to less than FEASIBLE_FRACTION of their length; away from the bounds every
    step is kept."""
    w, _ = _at_the_outer_radius()
    s = hold(w, 10)  # the tool where the stepper's target is
    tool = w.task.tool_at(s)[:2]
    assert np.hypot(*tool) == pytest.approx(object_pulling.WORKSPACE.max_radius, abs=1e-3)
    acts = w.task.actions
    length = np.linalg.norm(acts, axis=1)
    aligned = acts[:, :2] @ (tool / np.linalg.norm(tool)) / (length + 1e-12)
    feasible = w.task.feasible(s)
    assert feasible[0] and not feasible[aligned > 0.9].any() and feasible[aligned < 0].all()
    judged = 0
    for a in range(1, len(acts)):
        stepper = copy.copy(w.stepper)
        start = stepper.target.copy()
        stepper.step(acts[a])
        kept = np.linalg.norm(stepper.target - start) / length[a]
        if abs(kept - object_pulling.FEASIBLE_FRACTION) > 0.05:  # clear of the threshold
            assert (kept >= object_pulling.FEASIBLE_FRACTION) == feasible[a], (a, kept)
            judged += 1
    assert judged >= 12
    assert w.task.feasible(np.array([0.55, 0.0, 0.2, 1.5])).all()  # the tool well inside
