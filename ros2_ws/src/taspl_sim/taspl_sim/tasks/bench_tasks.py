"""The robot tasks as `bench` tasks: `bench --env taspl/CarBalance-v0 --variant push`.

taspl_core finds these through its entry-point group `taspl_core.bench_tasks`
(see setup.py), so the robot tasks are benchmarked like the Gymnasium classics,
in one process and without DDS. A variant is its geometry
(taspl_sim.models.scenes), so `--set` reaches every numeric field of it
(`--set car_mass=0.4`, `--set string_length=0.3`, `--set push=1`).

The networks, their scales, T, f's update schedule and the exploration are
the learner's (config/learner_<task>.yaml of taspl_core, read into the same
AgentConfig fields the learner node declares), and the loop drives the same
PilotingAgent the learner does. The teacher is the graph's oracle (taspl_core.algorithms.oracle_teacher, with
the oracle node's config/oracle_<task>.yaml of taspl_teleop: p0, beta and the
dead band as a fraction of e_o), for TIPS as for PILOTING; the expert the
offline algorithms imitate is `taspl_sim.tasks.expert.expert_action`. Targets
are this project's (the thesis gives no returns for the robot tasks). Car:
centred and still within half the 50 s episode (return -125 at 5 Hz). Puck:
judged by the thesis's own measure, the Hausdorff distance of its path to the
reference, at most 0.12 m (the expert through the true model: 0.090 m, 0.074 m
with the long string; a puck never moved: 0.49 m); its return, minus the
distance to the path plus the path still ahead per step, has the target -120
(along the path to the goal within half the 40 s episode; never moved: -477).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable

import gymnasium as gym
import numpy as np

from taspl_core.algorithms.oracle_teacher import SimulatedTeacher
from taspl_core.envs.gym_tasks import ORIGINAL, GymTask
from taspl_core.envs.run_config import EnvDefaults, TeacherConfig
from taspl_core.graph.node_params import learner_parameters, node_parameters
from taspl_core.method.settings import from_flat
from taspl_sim.tasks import car_balance, object_pulling
from taspl_sim.tasks.env import ENV_IDS, RobotTaskEnv
from taspl_sim.tasks.expert import expert_action
from taspl_sim.tasks.registry import VARIANTS, make_task


def _geometry_params(geometry: object) -> dict[str, float]:
    """The numeric fields of a task geometry, as `--set` parameters (a bool as 0 or 1)."""
    return {
        f.name: float(getattr(geometry, f.name))
        for f in dataclasses.fields(geometry)
        if isinstance(getattr(geometry, f.name), int | float)
    }


def _variants(task: str, descriptions: dict[str, str]) -> dict:
    """Each variant as the geometry fields it changes from the nominal one."""
    nominal = _geometry_params(make_task(task).geometry)
    variants = {}
    for name in VARIANTS[task]:
        changed = _geometry_params(make_task(task, name).geometry).items()
        if name != "nominal":
            variants[name] = (descriptions[name], {k: v for k, v in changed if v != nominal[k]})
    return variants


def _maker(task: str) -> Callable[[str, dict[str, float], bool], gym.Env]:
    nominal = make_task(task)
    flags = {k for k, v in dataclasses.asdict(nominal.geometry).items() if isinstance(v, bool)}
    period = 1.0 / nominal.control_rate

    def make(variant: str, params: dict[str, float], continuous: bool) -> gym.Env:
        """The env whose geometry `params` fix in full; `variant` names it; `continuous`: the
        task's continuous steps (`bench --iidm cem`)."""
        for k in flags:
            if params[k] not in (0.0, 1.0):
                raise ValueError(f"{k} is a yes/no setting: 0 or 1, not {params[k]:g}")
        geometry = {k: bool(v) if k in flags else v for k, v in params.items()}
        name = "nominal" if variant == ORIGINAL else variant
        return RobotTaskEnv(task, name, control_period=period, continuous=continuous, **geometry)

    return make


def _expert(env) -> Callable[[np.ndarray], int | np.ndarray]:
    """The expert acting through `env`'s action set with `env`'s true physics."""
    world = env.unwrapped.world
    return lambda s: expert_action(world, s)


def _oracle(env, original, cfg: TeacherConfig, rng: np.random.Generator):
    """The graph's oracle on the original task's expert; it sees the state, not the action.

    TeacherConfig.dead_band is the oracle's band as a fraction of e_o here."""
    task = original.unwrapped.task
    band = [cfg.dead_band * e for e in task.spec.e_o]
    oracle = SimulatedTeacher(
        task.expert_difference, band, cfg.p0, cfg.beta, seed=int(rng.integers(2**31))
    )
    return lambda s, _action: oracle(s)


def _defaults(task: str, p: dict, **run: object) -> EnvDefaults:
    """The learner's settings `p` for `task` (the same AgentConfig fields the node declares),
    the oracle node's teacher settings and the bench's run lengths."""
    try:
        o = node_parameters("taspl_teleop", "oracle", task)
    except LookupError as err:  # ament's PackageNotFoundError
        raise LookupError(
            "the robot bench tasks teach with the oracle node's settings: build taspl_teleop"
        ) from err
    teacher = TeacherConfig(p0=o["p0"], beta=o["beta"], dead_band=o["dead_band"])
    return from_flat(EnvDefaults(teacher=teacher, **run), p)


def _task(task: str, descriptions: dict, **run: object) -> GymTask:
    p = learner_parameters(task)
    nominal = make_task(task)
    return GymTask(
        env_id=ENV_IDS[task],
        spec=nominal.spec,
        params=_geometry_params(nominal.geometry),
        variants=_variants(task, descriptions),
        state_scale=tuple(p["state_scale"]),
        delta_scale=tuple(p["delta_scale"]),
        action_box=nominal.steps.dim,
        make=_maker(task),
        make_expert=_expert,
        make_teacher=_oracle,
        defaults=_defaults(task, p, **run),
    )


def car_balance_task() -> GymTask:
    """taspl/CarBalance-v0: s = [x, xdot, theta, thetadot] at 5 Hz, o = [x, xdot]."""
    return _task(
        car_balance.NAME,
        descriptions={
            "push": "the arm presses the other end down (a strut, not a thread)",
            "pivot_moved": "the hinge moved 0.25 m towards the far end",
        },
        teach_steps=3000,
        reuse_steps=1500,
        eval_every=250,
        eval_episodes=3,
        target_return=-125.0,
    )


def object_pulling_task() -> GymTask:
    """taspl/ObjectPulling-v0: s = [x_p, y_p, d, phi] at 20 Hz, o = [x_p, y_p]."""
    return _task(
        object_pulling.NAME,
        descriptions={"long_string": "the string 0.40 m instead of 0.25 m"},
        teach_steps=4000,
        reuse_steps=1600,
        eval_every=400,
        eval_episodes=2,
        target_return=-120.0,
        metric="hausdorff",
        target_metric=0.12,
    )
