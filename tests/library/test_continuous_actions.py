"""Continuous actions: the CEM IIDM searches an action box, the agent, f, E and the
checkpoints carry continuous actions, the Gymnasium twins run with their native actions, and
`bench --iidm cem` teaches through them."""

from __future__ import annotations

import csv

import numpy as np
import pytest
import torch

from taspl_core.algorithms.teachers import MeanEffectModel, expert_of, make_teacher
from taspl_core.bench.cli import main
from taspl_core.bench.pendulum_optimum import GridPolicy, PendulumModel, play_optimum
from taspl_core.bench.runner import RunSpec, run
from taspl_core.bench.teacher_return import main as teacher_return
from taspl_core.envs.gym_tasks import TaskEnv, env_defaults
from taspl_core.envs.run_config import TeacherConfig
from taspl_core.method.agent import PilotingAgent, iidm_for
from taspl_core.method.checkpoints import CheckpointError
from taspl_core.method.iidm import IIDM, CemIIDM, CemSearch, true_model
from taspl_core.method.models import fdm_loss
from taspl_core.method.settings import AgentConfig
from taspl_core.method.task_spec import TaskSpec

# x' = x + 0.1 a: the action that reaches o_des = 0.037 is 0.37, which no level of a
# five-level grid (-1, -0.5, 0, 0.5, 1) is.
LINE = TaskSpec("line", ("x",), (0,), 0, (0.1,), (1.0,), action_dim=1)
GRID = TaskSpec("line", ("x",), (0,), 5, (0.1,), (1.0,))
LEVELS = np.linspace(-1.0, 1.0, 5)


def line_step(s: np.ndarray, a: np.ndarray) -> np.ndarray:
    return np.asarray(s) + 0.1 * np.asarray(a)[..., :1]


def cem(model=line_step, seed: int = 0, **settings: object) -> CemIIDM:
    """The CEM IIDM as the agent builds it, with `settings` (AgentConfig's names)."""
    cfg = AgentConfig(iidm="cem", **settings)
    return iidm_for(LINE, model, cfg, rng=np.random.default_rng(seed))


def test_cem_finds_a_continuous_action_the_grid_cannot_represent() -> None:
    iidm = cem()
    assert isinstance(iidm, CemIIDM)
    a = iidm(np.array([0.0]), np.array([0.037]))
    assert abs(a[0] - 0.37) < 0.01, a
    grid = IIDM(GRID, lambda s: np.asarray(s) + 0.1 * LEVELS[:, None])
    assert abs(LEVELS[grid(np.array([0.0]), np.array([0.037]))] - 0.37) > 0.1
    out_of_reach = iidm(np.array([0.0]), np.array([5.0]))  # beyond the box: its edge
    assert out_of_reach[0] == 1.0


def test_cem_starts_from_its_last_decision_and_repeats_for_a_seed() -> None:
    seen: list[np.ndarray] = []

    def recording(s: np.ndarray, a: np.ndarray) -> np.ndarray:
        seen.append(a.copy())
        return line_step(s, a)

    iidm = cem(recording, seed=3, cem_iterations=1)
    first = iidm(np.array([0.0]), np.array([0.05]))
    assert seen[0][0, 0] == 0.0  # the first search is centred on no action at all
    second = iidm(np.array([0.0]), np.array([0.05]))
    assert seen[1][0, 0] == np.float32(first[0])  # then on the last decision
    assert abs(second[0] - 0.5) <= abs(first[0] - 0.5)  # never worse than it
    again = cem(seed=3, cem_iterations=1)
    assert np.array_equal(again(np.array([0.0]), np.array([0.05])), first)
    elsewhere = CemSearch(np.random.default_rng(3))  # a stream of its own (evaluation)
    assert np.array_equal(iidm(np.array([0.0]), np.array([0.05]), search=elsewhere), first)
    assert np.array_equal(iidm.search.warm, second)  # the acting stream's start is kept


def test_cem_looks_ahead_and_weighs_an_ensembles_spread_as_the_discrete_iidm_does() -> None:
    """Two periods of x' = x + 0.1 a reach 0.074 with a = 0.37; an uncertainty penalty
    keeps the choice away from actions whose members disagree."""
    ahead = cem(iidm_horizon=2)
    assert abs(ahead(np.array([0.0]), np.array([0.074]))[0] - 0.37) < 0.01

    def members(s: np.ndarray, a: np.ndarray) -> np.ndarray:
        """Two members that agree for a <= 0 and disagree more the further a goes above."""
        base = line_step(np.broadcast_to(s, (len(a), 1)), a)
        split = np.clip(a[:, :1], 0.0, None)
        return np.stack([base + split, base - split])

    calm = cem(members, uncertainty_penalty=1.0)
    bold = cem(members)
    o_des = np.array([0.05])
    assert bold(np.array([0.0]), o_des)[0] > 0.4  # the mean alone: a = 0.5
    assert calm(np.array([0.0]), o_des)[0] < 0.1  # the spread costs more than the miss


def test_bad_cem_settings_and_mismatched_action_spaces_say_what_to_set() -> None:
    with pytest.raises(ValueError, match="1 <= elites <= samples"):
        cem(cem_samples=4, cem_elites=8)
    with pytest.raises(ValueError, match="discrete actions"):
        CemIIDM(GRID, line_step, CemSearch(np.random.default_rng(0)), samples=8, elites=2,
                iterations=1, std=0.5)  # fmt: skip
    with pytest.raises(ValueError, match="set iidm 'cem'"):
        iidm_for(LINE, line_step, AgentConfig())
    with pytest.raises(ValueError, match="discrete actions only"):
        iidm_for(GRID, line_step, AgentConfig(iidm="cem"), rng=np.random.default_rng(0))
    with pytest.raises(ValueError, match="iidm is one of discrete, cem"):
        iidm_for(GRID, line_step, AgentConfig(iidm="grid"))
    with pytest.raises(ValueError, match=r"num_actions >= 1 \(discrete\) or action_dim >= 1"):
        TaskSpec("both", ("x",), (0,), 2, (0.1,), (1.0,), action_dim=1)


@pytest.mark.parametrize("ensemble", [1, 3])
def test_the_agent_explores_learns_and_saves_f_over_continuous_actions(
    tmp_path, ensemble: int
) -> None:
    env = TaskEnv("Pendulum-v1", continuous=True)
    cfg = AgentConfig(iidm="cem", explore_steps=50, explore_fit_updates=20, fdm_ensemble=ensemble)
    agent = PilotingAgent.create(env.spec, env.task.state_scale, env.task.delta_scale, cfg)
    s = env.reset(seed=0)
    actions = []
    for _ in range(60):
        decision = agent.act(s)
        actions.append(np.asarray(decision.action))
        s, *_ = env.step(decision.action)
        agent.observe(s)
        agent.learn()
    assert agent.mode == "teach" and agent.explored == 50
    _, a, _ = agent.dynamics.buffer.all()
    assert a.shape == (60, 1) and len(np.unique(a[:50])) == 50  # each random action its own
    assert np.all(np.abs(np.concatenate(actions)) <= 1.0)
    assert agent.predict_next(s, np.array([0.3])).shape == (3,)
    acting = agent.iidm.search.rng.bit_generator.state, agent.iidm.search.warm.copy()
    agent.decide(env.reset(seed=7))  # evaluation: its own draws and warm start
    assert agent.iidm.search.rng.bit_generator.state == acting[0]
    assert np.array_equal(agent.iidm.search.warm, acting[1])
    s_b, a_b, s2_b = agent.dynamics.buffer.sample(8, np.random.default_rng(0))
    assert torch.isfinite(fdm_loss(agent.fdm, s_b, a_b, s2_b))
    agent.save(tmp_path)
    again = PilotingAgent.create(env.spec, env.task.state_scale, env.task.delta_scale, cfg, 5)
    again.load(tmp_path)
    probe, a = env.reset(seed=1), np.float32([[0.3], [-0.8]])
    assert np.array_equal(
        again.fdm.predict_candidates(probe, a), agent.fdm.predict_candidates(probe, a)
    )
    discrete = TaskEnv("Pendulum-v1")
    other = PilotingAgent.create(
        discrete.spec, env.task.state_scale, env.task.delta_scale, AgentConfig()
    )
    with pytest.raises(CheckpointError, match="num_actions is 0, this task needs 5"):
        other.load(tmp_path)


def test_the_continuous_twins_act_in_their_native_units() -> None:
    pendulum = TaskEnv("Pendulum-v1", continuous=True)
    assert pendulum.spec.continuous and pendulum.spec.action_dim == 1
    assert pendulum.env_action(np.array([0.5]))[0] == pytest.approx(1.0)  # of 2 N m
    assert TaskEnv("Pendulum-v1", "fn", continuous=True).env_action(np.array([0.5]))[0] == -1.0
    lander = TaskEnv("LunarLanderContinuous-v3")
    assert lander.spec.action_dim == 2 and lander.env_action([0.2, -0.7]).shape == (2,)
    with pytest.raises(ValueError, match="discrete actions only"):
        TaskEnv("CartPole-v1", continuous=True)
    with pytest.raises(ValueError, match="continuous actions only"):
        TaskEnv("MountainCarContinuous-v0", continuous=False)
    car = TaskEnv("MountainCarContinuous-v0", "fn")
    s = car.reset(seed=0)
    predicted = true_model(car.true_dynamics(), 0)(s, np.array([[0.7], [-0.2]]))
    stepped = car.step(np.array([0.7]))[0]
    np.testing.assert_allclose(predicted[0], stepped, atol=1e-6)
    assert predicted[0][1] < predicted[1][1]  # fn: pushing forward moves the car backward


def test_the_continuous_teacher_wants_the_experts_action_and_corrects_by_direction() -> None:
    env = TaskEnv("MountainCarContinuous-v0")
    teacher = make_teacher(env, env, TeacherConfig(p0=1.0, beta=0.0), np.random.default_rng(0))
    expert = expert_of(env)
    s = env.reset(seed=4)
    assert np.array_equal(teacher.wanted(s), expert(s))  # full push one way: on the grid
    h = teacher(s, -expert(s))  # the opposite push: corrected towards the expert's motion
    assert h[1] == np.sign(expert(s)[0])
    assert not teacher(s, expert(s)).any()
    lander = TaskEnv("LunarLanderContinuous-v3")
    picture = MeanEffectModel(lander, steps=400)
    s = lander.reset(seed=0)
    main_engine = picture(s, np.array([0.9, 0.0]))[3] - picture(s, np.array([-0.9, 0.0]))[3]
    assert main_engine > 0  # full throttle pushes up; below zero the engine is off


def test_bench_iidm_cem_teaches_mountaincar_continuous_and_refuses_what_it_cannot_run(
    tmp_path, capsys
) -> None:
    out = tmp_path / "mcc"
    args = ["--env", "MountainCarContinuous-v0", "--seeds", "1", "--jobs", "1", "--quick"]
    assert main([*args, "--variant", "fn", "--out", str(out)]) == 0
    with open(out / "summary.csv") as fh:
        rows = list(csv.DictReader(fh))
    assert {r["iidm"] for r in rows} == {"cem"}
    original, fn = sorted(rows, key=lambda r: r["variant"] != "original")
    # the goal (+100) reached by the last evaluation, after 300 taught steps, and in fn
    assert float(original["final_return"]) > 80 and float(fn["final_return"]) > 80, rows
    assert env_defaults("MountainCarContinuous-v0").iidm == "cem"
    assert main(["--env", "CartPole-v1", "--iidm", "cem", "--out", str(tmp_path)]) == 2
    assert "discrete actions only" in capsys.readouterr().err
    assert main(["--env", "Pendulum-v1", "--iidm", "cem", "--algorithm", "tips",
                 "--out", str(tmp_path)]) == 2  # fmt: skip
    assert "with iidm 'cem' run one of: piloting" in capsys.readouterr().err


def test_the_pendulum_optimum_on_a_fine_torque_grid_plays_continuous_torques() -> None:
    """`pendulum_optimum --torque-levels N`: the DP over N torques, its policy played in the
    continuous env (a torque the five bench levels do not have is applied as it is)."""
    levels = (-1.0, -0.75, 0.0, 0.75, 1.0)
    model = PendulumModel.of(TaskEnv("Pendulum-v1"), levels)
    assert model.torques[1] == pytest.approx(-1.5)  # 2 N m x -0.75: not a bench level
    optimum = GridPolicy(model, n_theta=121, n_omega=81)
    played = play_optimum(optimum, [0, 1, 2], "original", levels)
    assert played.mean() > -400, played


def test_teacher_return_shows_the_teachers_own_policy_beside_its_expert(capsys) -> None:
    """In fn the expert pushes the wrong way; the teacher wants what fn allows, and reaches
    the goal (the ceiling MountainCarContinuous's targets are set from)."""
    assert (
        teacher_return(["--env", "MountainCarContinuous-v0", "--variant", "fn", "--runs", "1"]) == 0
    )
    fn = next(line for line in capsys.readouterr().out.splitlines() if line.startswith("| fn "))
    expert, teacher = (float(cell.split()[0]) for cell in fn.split("|")[2:4])
    assert expert < 0 < 80 < teacher, fn


def test_a_continuous_run_repeats_bit_for_bit_for_a_seed() -> None:
    short = {"teach_steps": 100, "eval_every": 50, "eval_episodes": 1, "explore_steps": 100,
             "explore_fit_updates": 50}  # fmt: skip
    spec = RunSpec("piloting", "Pendulum-v1", "offline", 3, (), short | {"iidm": "cem"})
    first, again = run(spec), run(spec)
    assert first.curves == again.curves and first.rows == again.rows
    assert len(set(first.curves[0]["returns"])) > 1  # a curve that moves
