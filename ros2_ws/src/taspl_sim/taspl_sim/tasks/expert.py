"""The expert applied through the task's own action set: evidence that a task is teachable.

`greedy_action` is the thesis' IIDM with the true FDM and a perfect
teacher: o_hat = o + h * e_o, then the action whose true next state is
closest to [o_hat, n(s)] under the weights w. If this solves a task, a
learner that gets f and pi_o right can solve it too.
"""

from __future__ import annotations

import numpy as np

from taspl_sim.tasks.world import TaskWorld


def greedy_action(
    world: TaskWorld, s: np.ndarray, h: np.ndarray, null: np.ndarray | None = None
) -> int | np.ndarray:
    """argmin_a || w * ([o + h e_o, n] - f_true(s, a)) || over the task's discrete steps (in a
    continuous world, as its box actions).

    n is the task's n(s) unless `null` gives the unobserved targets.
    """
    spec = world.task.spec
    s = np.asarray(s, dtype=float)
    target = np.empty_like(s)
    obs, unobs = list(spec.observed), list(spec.unobserved)
    target[obs] = s[obs] + np.asarray(h, dtype=float) * np.asarray(spec.e_o)
    if unobs:
        if null is not None:
            target[unobs] = null
        elif spec.null_prior is not None:
            target[unobs] = spec.null_prior(s)
        else:
            target[unobs] = s[unobs]
    actions = world.action_set()
    nxt = world.true_dynamics(np.repeat(s[None], len(actions), axis=0), actions)
    diff = nxt - target
    if 3 in unobs and spec.state_names[3] == "phi":
        diff[:, 3] = np.angle(np.exp(1j * diff[:, 3]))
    cost = np.linalg.norm(np.asarray(spec.weights) * diff, axis=1)
    best = actions[int(np.argmin(cost))]
    return best if world.continuous else int(best)


EXPERT_DEAD_BAND = 0.005
"""The expert's dead band on its own wish (m, m/s): no step for a difference this small."""


def expert_action(
    world: TaskWorld, s: np.ndarray, dead_band: float = EXPERT_DEAD_BAND
) -> int | np.ndarray:
    """The expert's step in state s: the true model's best step towards the task's wish.

    Where the task has an `expert_null` (the puck: which way to turn the string), the
    expert uses it in place of n(s); see docs/robot-world.md for why.
    """
    task = world.task
    null = task.expert_null(s) if hasattr(task, "expert_null") else None
    return greedy_action(world, s, task.expert_direction(s, dead_band), null)


def run_expert(
    world: TaskWorld, rng: np.random.Generator, dead_band: float = EXPERT_DEAD_BAND
) -> dict:
    """One episode of the expert; returns the states, actions, return and whether it succeeded."""
    task = world.task
    s = world.reset(rng)
    states, actions, ret = [s], [], 0.0
    steps = round(task.episode_seconds / world.control_period)
    tools = [world.tool_position()]
    success = False
    for _ in range(steps):
        a = expert_action(world, s, dead_band)
        s = world.step_action(a)
        ret += task.reward(s)
        states.append(s)
        actions.append(a)
        tools.append(world.tool_position())
        if task.success(s):
            success = True
            break
    return {
        "states": np.array(states),
        "actions": np.array(actions),
        "tools": np.array(tools),
        "return": ret,
        "success": success,
    }


def main() -> None:
    """`python -m taspl_sim.tasks.expert`: the expert's results per task and variant (a table)."""
    import argparse

    from taspl_sim.tasks.object_pulling import hausdorff
    from taspl_sim.tasks.registry import VARIANTS, make_task

    parser = argparse.ArgumentParser(description=main.__doc__)
    parser.add_argument("--seeds", type=int, default=5)
    args = parser.parse_args()
    print("| task | variant | solved | steps (mean) | return (mean) | Hausdorff puck (m) |")
    print("|---|---|---|---|---|---|")
    for task, variants in VARIANTS.items():
        for variant in variants:
            world = TaskWorld(make_task(task, variant))
            runs = [run_expert(world, np.random.default_rng(s)) for s in range(args.seeds)]
            h = "-"
            if task == "object_pulling":
                ref = world.task.reference.points
                h = f"{np.mean([hausdorff(r['states'][:, :2], ref) for r in runs]):.3f}"
            print(
                f"| {task} | {variant} | {sum(r['success'] for r in runs)}/{len(runs)} | "
                f"{np.mean([len(r['actions']) for r in runs]):.0f} | "
                f"{np.mean([r['return'] for r in runs]):.1f} | {h} |"
            )


if __name__ == "__main__":
    main()
