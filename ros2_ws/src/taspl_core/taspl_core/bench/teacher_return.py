"""The simulated teacher's own return, its pupil's ceiling, beside its expert's, on the starts
the bench evaluates on.

    python -m taspl_core.bench.teacher_return --env MountainCarContinuous-v0 [--variant all]

The teacher's own policy plays, at each step, the action it wants (`StateSpaceTeacher.wanted`:
the expert's motion of the original task, as near as the watched environment allows). A
perfect imitator does no better, so a task's bench target is set from it where no published
return applies (`pendulum_optimum` does the same for Pendulum, beside the optimum). The starts
are those of a bench run with seeds 0..runs-1 and the env's --eval-episodes, in a changed
environment the reuse phase's.
"""

from __future__ import annotations

import argparse

import numpy as np

from taspl_core.algorithms.evaluation import evaluate
from taspl_core.algorithms.teachers import expert_of, make_teacher
from taspl_core.bench.runner import evaluation_starts
from taspl_core.envs.gym_tasks import ORIGINAL, TASKS, TaskEnv, env_defaults, get_task
from taspl_core.envs.run_config import TeacherConfig


def returns(env: TaskEnv, act, seeds: list[int]) -> np.ndarray:
    """The return of `act` from each start."""
    return np.array([evaluate(env, act, 1, [seed]).ret for seed in seeds])


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--env", required=True, choices=list(TASKS))
    parser.add_argument("--variant", nargs="*", default=[], help="changed envs too ('all')")
    parser.add_argument("--runs", type=int, default=10, help="bench seeds whose starts to use")
    parser.add_argument("--continuous", action="store_true", help="the task's action box")
    args = parser.parse_args(argv)
    known = list(get_task(args.env).variants)
    variants = known if args.variant == ["all"] else args.variant
    if unknown := [v for v in variants if v not in known]:
        parser.error(f"unknown variant {unknown[0]!r}; valid: {', '.join(known)}")
    box = args.continuous or None
    print("| environment | the expert | the teacher's own policy | bench target |")
    print("|---|---|---|---|")
    for name in [ORIGINAL, *variants]:
        env, original = TaskEnv(args.env, name, continuous=box), TaskEnv(args.env, continuous=box)
        teacher = make_teacher(env, original, TeacherConfig(), np.random.default_rng(0))
        seeds = evaluation_starts(name, args.runs, env_defaults(args.env).eval_episodes)
        cells = [returns(env, act, seeds) for act in (expert_of(original), teacher.wanted)]
        stats = [f"{r.mean():.1f} ± {r.std():.1f} (worst {r.min():.1f})" for r in cells]
        print(f"| {name} | {' | '.join(stats)} | {env_defaults(args.env).target(name):g} |")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
