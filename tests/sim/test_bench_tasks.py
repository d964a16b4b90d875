"""The robot tasks in `bench`: registered through taspl_core's plugin group, variants as
geometry, --set on any numeric geometry field, the graph's oracle as the teacher."""

from __future__ import annotations

import csv
from dataclasses import fields

import numpy as np
import pytest

from taspl_core.algorithms.evaluation import eval_seeds, evaluate
from taspl_core.algorithms.teachers import make_teacher
from taspl_core.bench.cli import main
from taspl_core.envs.gym_tasks import TaskEnv, env_defaults, env_names, get_task, resolve_params
from taspl_core.graph.learner_setup import learner_agent
from taspl_core.graph.node_params import learner_parameters, node_parameters
from taspl_core.method.settings import AgentConfig

CAR = "taspl/CarBalance-v0"
PUCK = "taspl/ObjectPulling-v0"


def test_the_robot_tasks_are_bench_environments_with_their_variants() -> None:
    assert {CAR, PUCK} <= set(env_names())
    assert set(get_task(CAR).variants) == {"push", "pivot_moved"}
    assert set(get_task(PUCK).variants) == {"long_string"}
    assert resolve_params(CAR, "push")["push"] == 1.0
    assert resolve_params(CAR, "pivot_moved")["pivot"] == -0.25
    assert resolve_params(PUCK, "long_string")["string_length"] == 0.40


def test_variant_and_set_change_the_geometry_of_the_env() -> None:
    assert TaskEnv(CAR, "push").unwrapped.task.geometry.push is True
    assert TaskEnv(CAR, "push").unwrapped.task.variant == "push"
    assert TaskEnv(CAR).unwrapped.task.geometry.push is False
    heavy = TaskEnv(CAR, "original", {"car_mass": 0.4}).unwrapped
    assert heavy.task.geometry.car_mass == 0.4
    assert heavy.world.model.body("car").mass[0] == pytest.approx(0.4)
    long = TaskEnv(PUCK, "long_string")
    assert long.unwrapped.task.geometry.string_length == 0.40
    # n(s) of the IIDM asks for the string taut at its own length, not the nominal one.
    s = long.reset(seed=0)
    nominal = TaskEnv(PUCK)
    assert long.spec.null_prior(s)[0] > nominal.spec.null_prior(s)[0] + 0.1


def test_an_unknown_robot_parameter_or_env_lists_the_valid_ones() -> None:
    with pytest.raises(ValueError, match=r"valid: .*string_length"):
        resolve_params(PUCK, "original", {"rope": 1.0})
    with pytest.raises(ValueError, match=r"valid: CartPole-v1.*taspl/CarBalance-v0"):
        get_task("taspl/Unknown-v0")
    with pytest.raises(ValueError, match="push is a yes/no setting"):
        TaskEnv(CAR, "original", {"push": 0.5})


def test_the_defaults_are_the_learner_and_oracle_settings() -> None:
    cfg = env_defaults(CAR)
    oracle = node_parameters("taspl_teleop", "oracle", "object_pulling")
    assert cfg.fdm.layers == (64, 64) and cfg.explore_steps == 2000
    assert env_defaults(PUCK).teacher.beta == oracle["beta"]


def test_the_teacher_is_the_graphs_oracle_and_ignores_the_action() -> None:
    env, original = TaskEnv(CAR), TaskEnv(CAR)
    cfg = env_defaults(CAR).teacher
    always = type(cfg)(p0=1.0, beta=0.0, dead_band=cfg.dead_band)
    teacher = make_teacher(env, original, always, np.random.default_rng(0))
    s = env.reset(seed=0)
    task = original.unwrapped.task
    band = cfg.dead_band * np.asarray(task.spec.e_o)
    diff = task.expert_difference(s)
    expected = np.where(np.abs(diff) > band, np.sign(diff), 0)
    np.testing.assert_array_equal(teacher(s, 0), expected)
    np.testing.assert_array_equal(teacher(s, 4), expected)
    assert expected.any()


@pytest.mark.learning
def test_bench_teaches_the_car_and_reuses_pi_o_in_push_without_corrections(tmp_path) -> None:
    flags = ["--teach-steps", "500", "--reuse-steps", "250", "--eval-episodes", "3"]
    rc = main(
        [
            *("--algorithm", "piloting", "tips", "--env", CAR, "--variant", "push"),
            *("--seeds", "1", "--jobs", "2", "--out", str(tmp_path), *flags),
        ]
    )
    assert rc == 0
    with open(tmp_path / "summary.csv") as fh:
        rows = {(r["algorithm"], r["variant"]): r for r in csv.DictReader(fh)}
    target = env_defaults(CAR).target_return
    for key in (("piloting", "original"), ("piloting", "push")):
        assert float(rows[key]["final_return"]) >= target, rows[key]
    assert int(rows["tips", "push"]["reuse_corrections"]) > 0
    assert (tmp_path / "curves_taspl_CarBalance-v0_push.png").stat().st_size > 1000


def test_a_puck_never_moved_fails_both_puck_targets_and_the_expert_meets_them() -> None:
    """The puck is judged by the Hausdorff distance of its path to the reference, and its
    return counts the path still ahead: standing still earns neither (0.49 m, about -477)."""
    cfg, env = env_defaults(PUCK), TaskEnv(PUCK)
    assert cfg.metric == "hausdorff"
    seeds = eval_seeds(0, 2)
    still = evaluate(env, lambda s: 0, 2, seeds)
    assert still.metric > 0.4 > cfg.target_metric
    assert still.ret < 3 * cfg.target_return
    expert = evaluate(env, get_task(PUCK).make_expert(env), 2, seeds)
    assert expert.metric <= cfg.target_metric
    assert expert.ret >= cfg.target_return


def test_the_puck_table_reports_hausdorff_beside_the_return(tmp_path) -> None:
    """A short puck cell: summary.csv and table.md carry the Hausdorff distance, its target
    and the worst seed."""
    flags = ["--teach-steps", "40", "--reuse-steps", "0", "--eval-episodes", "1"]
    rc = main([*("--env", PUCK, "--seeds", "2", "--jobs", "2", "--out", str(tmp_path)), *flags])
    assert rc == 0
    with open(tmp_path / "summary.csv") as fh:
        rows = list(csv.DictReader(fh))
    assert {r["metric"] for r in rows} == {"hausdorff"}
    assert all(0.0 < float(r["final_metric"]) < 1.0 for r in rows)
    assert {float(r["target_metric"]) for r in rows} == {0.12}
    worst = max(float(r["final_metric"]) for r in rows)
    table = (tmp_path / "table.md").read_text()
    assert "piloting: hausdorff (mean ± sd, worst) [target]" in table
    assert f"({worst:.3f}) [0.12]" in table


@pytest.mark.parametrize(("env", "task"), [(CAR, "car_balance"), (PUCK, "object_pulling")])
def test_bench_learns_with_every_setting_the_learner_uses(env: str, task: str) -> None:
    """One home: the robot bench task reads the learner's YAML into the same AgentConfig
    fields the learner node declares, so bench measures what the robot runs."""
    agent, _ = learner_agent(task)
    bench = env_defaults(env)
    for f in fields(AgentConfig):
        assert getattr(bench, f.name) == getattr(agent.cfg, f.name), f.name
    assert get_task(env).state_scale == tuple(learner_parameters(task)["state_scale"])
