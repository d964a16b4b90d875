"""One bench run: teach in the original environment, then reuse in each changed one.

A run is one (algorithm, env, fdm, seed). It teaches the policy in the original
environment with the simulated teacher, then, for each requested variant,
starts from a copy of that policy in the changed environment with the FDM
obtained by the chosen strategy. There PILOTING gets no teacher (pi_o frozen,
only f learns) while TIPS keeps its teacher and its corrections are counted,
as in thesis Table I.
"""

from __future__ import annotations

import copy
import zlib
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import torch

from taspl_core.algorithms import bco, ilpo, modified_tips, offline_taspl, piloting, tips
from taspl_core.algorithms.demonstrations import collect_state_demos
from taspl_core.algorithms.evaluation import eval_seeds
from taspl_core.algorithms.piloting import Result
from taspl_core.algorithms.rollout import dynamics_for
from taspl_core.algorithms.teachers import make_teacher
from taspl_core.envs.gym_tasks import ORIGINAL, TaskEnv, env_defaults, get_task, resolve_params
from taspl_core.envs.run_config import EnvDefaults
from taspl_core.method.agent import check_iidm
from taspl_core.method.dynamics import check_strategy


def check_algorithm(name: str) -> str:
    if name not in ALGORITHMS:
        raise ValueError(f"unknown algorithm {name!r}; valid: {', '.join(ALGORITHMS)}")
    return name


@dataclass(frozen=True)
class Variant:
    """A changed environment: a §5-2 variant name and/or --set overrides."""

    name: str
    overrides: dict[str, float] = field(default_factory=dict)

    @property
    def label(self) -> str:
        if not self.overrides:
            return self.name
        sets = ",".join(f"{k}={v:g}" for k, v in sorted(self.overrides.items()))
        return sets if self.name == ORIGINAL else f"{self.name}+{sets}"


@dataclass(frozen=True)
class RunSpec:
    algorithm: str
    env: str
    fdm: str
    seed: int
    variants: tuple[Variant, ...] = ()
    overrides: dict[str, Any] = field(default_factory=dict)
    """EnvDefaults overrides by flat name, e.g. teach_steps, eval_episodes, iidm_horizon."""
    reuse_fdm: str = ""
    """FDM strategy in the changed environments when it differs from `fdm` (Fig. 6-9:
    the policy taught one way, only f obtained another way)."""

    @property
    def changed_fdm(self) -> str:
        return self.reuse_fdm or self.fdm

    def validate(self) -> RunSpec:
        check_algorithm(self.algorithm)
        task = get_task(self.env)
        cfg = env_defaults(self.env, **self.overrides)
        boxed = cfg.continuous_actions and task.action_box and not task.spec.continuous
        check_iidm(task.spec.with_continuous_actions(task.action_box) if boxed else task.spec, cfg)
        if cfg.continuous_actions and self.algorithm not in CONTINUOUS_ALGORITHMS:
            raise ValueError(
                f"{self.algorithm} chooses among discrete actions; with iidm 'cem' run one of: "
                f"{', '.join(CONTINUOUS_ALGORITHMS)}"
            )
        for strategy in (self.fdm, self.changed_fdm):
            check_strategy(strategy)
            if strategy == "true" and not task.has_true_dynamics:
                TaskEnv(self.env, continuous=cfg.continuous_actions).true_dynamics()
        for v in self.variants:
            resolve_params(self.env, v.name, v.overrides)
        return self


@dataclass
class RunOutput:
    rows: list[dict]
    curves: list[dict]


def _row(spec: RunSpec, cfg: EnvDefaults, variant: str, result, teach) -> dict:
    reuse = result is not teach
    fdm = _fdm_label(spec, reuse)
    target = cfg.target(variant) if reuse else cfg.target_return
    steps_to = result.curve.steps_to(target)
    measured = {}
    if cfg.metric:  # the task's own measure, lower is better (the puck's Hausdorff, m)
        reached = result.curve.steps_to_metric(cfg.target_metric)
        measured = {
            "metric": cfg.metric,
            "final_metric": round(result.curve.final_metric(), 4),
            "steps_to_metric": "" if reached is None else reached,
            "target_metric": cfg.target_metric,
        }
    return {
        "algorithm": spec.algorithm,
        "env": spec.env,
        "variant": variant,
        "fdm": fdm,
        "iidm": cfg.iidm,
        "seed": spec.seed,
        "final_return": round(result.curve.final(), 3),
        "steps_to_return": "" if steps_to is None else steps_to,
        "target_return": target,
        "teach_steps": teach.steps,
        "teach_corrections": teach.corrections,
        "teach_feedback_rate": round(teach.corrections / max(teach.steps, 1), 4),
        "reuse_steps": result.steps if reuse else 0,
        "reuse_corrections": result.corrections if reuse else 0,
        "explore_steps": result.explore_steps,
        **measured,
    }


@dataclass
class Context:
    """What one run's phases share."""

    spec: RunSpec
    cfg: EnvDefaults
    rng: np.random.Generator
    original: TaskEnv


def _teach_interactive(algo, ctx: Context, env: TaskEnv, eval_env: TaskEnv):
    dynamics = dynamics_for(env, ctx.spec.fdm, ctx.cfg, ctx.rng)
    teacher = make_teacher(
        env, ctx.original, ctx.cfg.teacher, np.random.default_rng(ctx.spec.seed + 1)
    )
    policy = algo.new_policy(env, ctx.cfg)
    result = algo.run(
        env,
        eval_env,
        policy,
        dynamics,
        teacher,
        ctx.cfg.teach_steps,
        ctx.cfg,
        ctx.spec.seed,
    )
    return (policy, dynamics.fdm), result


def _reuse_interactive(
    algo, with_teacher: bool, ctx: Context, state, env: TaskEnv, eval_env: TaskEnv, seed: int
) -> Result:
    policy, fdm = state
    rng = np.random.default_rng(seed)
    dynamics = dynamics_for(env, ctx.spec.changed_fdm, ctx.cfg, rng, init_from=fdm)
    teacher = None
    if with_teacher:
        teacher = make_teacher(env, ctx.original, ctx.cfg.teacher, np.random.default_rng(seed + 1))
    return algo.run(
        env,
        eval_env,
        copy.deepcopy(policy),
        dynamics,
        teacher,
        ctx.cfg.reuse_steps,
        ctx.cfg,
        seed,
    )


def _demos(ctx: Context, env: TaskEnv):
    return collect_state_demos(env, ctx.cfg.demo_steps, ctx.rng, ctx.spec.seed + 500)


def _teach_offline_taspl(ctx: Context, env: TaskEnv, eval_env: TaskEnv):
    policy = offline_taspl.fit_policy(env, _demos(ctx, env), ctx.cfg, ctx.rng)
    dynamics = dynamics_for(env, ctx.spec.fdm, ctx.cfg, ctx.rng)
    result = offline_taspl.run(
        env,
        eval_env,
        policy,
        dynamics,
        None,
        ctx.cfg.teach_steps,
        ctx.cfg,
        ctx.spec.seed,
    )
    return (policy, dynamics.fdm), result


def _teach_bco(ctx: Context, env: TaskEnv, eval_env: TaskEnv):
    agent = bco.Agent(bco.new_policy(env, ctx.cfg), _demos(ctx, env))
    result = bco.run(env, eval_env, agent, ctx.cfg.teach_steps, ctx.cfg, ctx.spec.seed)
    return agent, result


def _reuse_bco(ctx: Context, agent, env: TaskEnv, eval_env: TaskEnv, seed: int) -> Result:
    return bco.run(
        env,
        eval_env,
        copy.deepcopy(agent),
        ctx.cfg.reuse_steps,
        ctx.cfg,
        seed,
    )


def _teach_ilpo(ctx: Context, env: TaskEnv, eval_env: TaskEnv):
    agent = ilpo.fit(env, _demos(ctx, env), ctx.cfg, ctx.rng)
    result = ilpo.run(env, eval_env, agent, ctx.cfg.teach_steps, ctx.cfg, ctx.spec.seed)
    return agent, result


def _reuse_ilpo(ctx: Context, agent, env: TaskEnv, eval_env: TaskEnv, seed: int) -> Result:
    return ilpo.run(
        env, eval_env, ilpo.relearn(agent, env, ctx.cfg), ctx.cfg.reuse_steps, ctx.cfg, seed
    )


@dataclass(frozen=True)
class Algorithm:
    """How an algorithm teaches in the original environment and is reused in a changed one."""

    teach: Any
    reuse: Any
    model: str = ""
    """What the tables show in the FDM column for an algorithm without an FDM (its own
    model of the dynamics); empty for those that use the --fdm strategy."""


ALGORITHMS: dict[str, Algorithm] = {
    "piloting": Algorithm(
        lambda ctx, env, ev: _teach_interactive(piloting, ctx, env, ev),
        lambda ctx, st, env, ev, seed: _reuse_interactive(piloting, False, ctx, st, env, ev, seed),
    ),
    "tips": Algorithm(
        lambda ctx, env, ev: _teach_interactive(tips, ctx, env, ev),
        lambda ctx, st, env, ev, seed: _reuse_interactive(tips, True, ctx, st, env, ev, seed),
    ),
    "offline-taspl": Algorithm(
        _teach_offline_taspl,
        lambda ctx, st, env, ev, seed: _reuse_interactive(
            offline_taspl, False, ctx, st, env, ev, seed
        ),
    ),
    "bco": Algorithm(_teach_bco, _reuse_bco, model="idm"),
    "ilpo": Algorithm(_teach_ilpo, _reuse_ilpo, model="latent"),
    "modified-tips": Algorithm(
        lambda ctx, env, ev: _teach_interactive(modified_tips, ctx, env, ev),
        lambda ctx, st, env, ev, seed: _reuse_interactive(
            modified_tips, False, ctx, st, env, ev, seed
        ),
    ),
}
"""piloting and offline-taspl reuse pi_o with no teacher; tips keeps its teacher; bco
relabels its demonstrations with an IDM learned in the changed environment; ilpo keeps
its latent policy and model and learns its action remapping anew there; modified-tips
retrains its state-action policy there from its pi_o (Alg. 8), no teacher."""


CONTINUOUS_ALGORITHMS = ("piloting",)
"""What runs with the continuous IIDM: the others learn a state-action policy, an IDM or
latent actions over a discrete set."""


def reuse_seed(run_seed: int, variant: Variant) -> int:
    """The reuse phase's seed: fixed by run seed and variant, whatever else the grid holds."""
    return run_seed + 1000 * (1 + zlib.crc32(variant.label.encode()) % 100_000)


def evaluation_starts(variant: str, runs: int, episodes: int) -> list[int]:
    """The reset seeds of the bench's evaluations in `variant` over runs 0..runs-1 (the
    teaching phase's in the original, the reuse phase's in a changed environment)."""
    seeds = [
        run if variant == ORIGINAL else reuse_seed(run, Variant(variant)) for run in range(runs)
    ]
    return [s for seed in seeds for s in eval_seeds(seed, episodes)]


def _fdm_label(spec: RunSpec, changed: bool) -> str:
    """The FDM strategy as the tables show it: `teach>reuse` where the two differ; BCO has
    no FDM (its IDM is always learned from random play), nor has ILPO (its latent model)."""
    model = ALGORITHMS[spec.algorithm].model
    if model:
        return model
    if spec.reuse_fdm and spec.reuse_fdm != spec.fdm:
        return f"{spec.fdm}>{spec.reuse_fdm}" if changed else spec.fdm
    return spec.fdm


def run(spec: RunSpec) -> RunOutput:
    """Execute one run; returns its summary rows and learning curves."""
    torch.set_num_threads(1)  # workers run many small models side by side: fastest so
    torch.manual_seed(spec.seed)
    algo = ALGORITHMS[spec.algorithm]
    cfg = env_defaults(spec.env, **spec.overrides)
    box = cfg.continuous_actions
    ctx = Context(spec, cfg, np.random.default_rng(spec.seed), TaskEnv(spec.env, continuous=box))
    state, teach = algo.teach(
        ctx, TaskEnv(spec.env, continuous=box), TaskEnv(spec.env, continuous=box)
    )
    after_teaching = torch.get_rng_state()
    rows = [_row(spec, cfg, ORIGINAL, teach, teach)]
    curves = [_curve(spec, cfg, ORIGINAL, teach)]
    for variant in spec.variants:
        torch.set_rng_state(after_teaching)  # new models' weights as if it were the only variant
        changed = TaskEnv(spec.env, variant.name, variant.overrides, box)
        changed_eval = TaskEnv(spec.env, variant.name, variant.overrides, box)
        result = algo.reuse(ctx, state, changed, changed_eval, reuse_seed(spec.seed, variant))
        rows.append(_row(spec, cfg, variant.name, result, teach) | {"variant": variant.label})
        curves.append(_curve(spec, cfg, variant.label, result))
    return RunOutput(rows, curves)


def _curve(spec: RunSpec, cfg: EnvDefaults, variant: str, result) -> dict:
    return {
        "algorithm": spec.algorithm,
        "env": spec.env,
        "variant": variant,
        "fdm": _fdm_label(spec, variant != ORIGINAL),
        "iidm": cfg.iidm,
        "seed": spec.seed,
        "explore_steps": result.explore_steps,
        **result.curve.as_dict(),
    }
