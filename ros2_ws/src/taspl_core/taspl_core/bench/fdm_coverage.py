"""How well an FDM fitted on random play predicts where a policy goes.

    python -m taspl_core.bench.fdm_coverage [--env LunarLander-v3] [--seeds 5] [--explore-steps N]

The offline FDM strategy fits f on N_e random-policy steps before the policy
acts, so a policy reused in a changed environment acts at step 0 with an f
that has seen only random play. This fits f exactly so (the bench's
`Dynamics`, the env's N_e and explore_fit_updates) and, as a reference, on N_e
steps of the closed-form expert's play with 20 % random actions (every step,
the random ones too, since f needs every action's outcome), then scores both
on held-out play of each kind:

- inverse accuracy: how often the IIDM, given the real next state as its
  target, names the action that was taken (the IIDM's job, with its w);
- error: the median over transitions of the RMS of f(s, a) - s' over the
  dims the IIDM weighs, each in units of its delta_scale.

Every transition counts, also those whose actions cannot be told apart (a
lander at rest), so not even a perfect f scores an accuracy of 1.

A second table says where f errs on the expert's play: the median error of
each weighed dim, in the first, middle and last third of each episode (the
phases of a path: the puck's start, its bends, its approach to the goal).
"""

from __future__ import annotations

import argparse
from collections.abc import Callable
from dataclasses import replace
from typing import Literal, get_args

import numpy as np
import torch

from taspl_core.algorithms.demonstrations import NoisyExpert
from taspl_core.algorithms.rollout import dynamics_for, explore, rollout
from taspl_core.envs.gym_tasks import TASKS, TaskEnv, env_defaults, env_names
from taspl_core.method.dynamics import Dynamics
from taspl_core.method.iidm import IIDM

Play = Literal["random", "expert"]
PLAYS: tuple[Play, ...] = get_args(Play)
Transitions = tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]
"""(s, a, s' unwrapped as f predicts it, whether s' ended its episode)"""


def behaviour(env: TaskEnv, play: Play, rng: np.random.Generator) -> Callable[[np.ndarray], int]:
    """Random actions, or the noisy expert of the offline algorithms' demonstrations."""
    if play == "random":
        return lambda s: int(rng.integers(env.spec.num_actions))
    return NoisyExpert(env, rng)


def transitions(env: TaskEnv, play: Play, steps: int, seed: int) -> Transitions:
    """`steps` steps of `play`, each one recorded."""
    act = behaviour(env, play, np.random.default_rng(seed))
    rows = [
        (s, a, env.spec.unwrap_next(s, s2), done)
        for s, a, s2, done in rollout(env, act, steps, seed)
    ]
    return tuple(np.array(column) for column in zip(*rows, strict=True))


def fit(env: TaskEnv, play: Play, seed: int, explore_steps: int | None = None) -> Dynamics:
    """f as the offline strategy fits it: on its own N_e random steps, or on N_e of the
    noisy expert's (`explore_steps` in place of N_e: as many passes over fewer steps)."""
    cfg = env_defaults(env.task.env_id)
    if explore_steps is not None:
        updates = max(1, cfg.explore_fit_updates * explore_steps // max(cfg.explore_steps, 1))
        cfg = replace(cfg, explore_steps=explore_steps, explore_fit_updates=updates)
    torch.manual_seed(seed)
    dynamics = dynamics_for(env, "offline", cfg, np.random.default_rng(seed))
    act = None if play == "random" else behaviour(env, play, np.random.default_rng(seed))
    explore(env, dynamics, seed, act)
    return dynamics


def predict(dynamics: Dynamics, s: np.ndarray) -> np.ndarray:
    """f's next state under every action (an ensemble: its members' mean, as the IIDM)."""
    pred = dynamics.model(s)
    return pred.mean(axis=0) if pred.ndim == 3 else pred


def score(env: TaskEnv, dynamics: Dynamics, held_out: Transitions) -> tuple[float, float]:
    """(inverse accuracy, median error in delta_scale units) on `held_out`."""
    iidm = IIDM(env.spec, dynamics.model)
    observed = np.asarray(env.spec.observed)
    weighed = np.asarray(env.spec.weights) > 0
    delta = np.asarray(env.task.delta_scale)
    hits, errors = [], []
    for s, a, s2 in zip(*held_out[:3], strict=True):
        hits.append(iidm(s, s2[observed]) == a)
        err = (predict(dynamics, s)[a] - s2) / delta
        errors.append(np.sqrt(np.mean(err[weighed] ** 2)))
    return float(np.mean(hits)), float(np.median(errors))


PHASES = ("first third", "middle third", "last third")


def phases(ends: np.ndarray) -> np.ndarray:
    """For each transition, the third of its episode it falls in (0, 1, 2)."""
    out = np.zeros(len(ends), dtype=int)
    start = 0
    for stop in [*np.flatnonzero(ends) + 1, len(ends)]:
        if stop > start:
            out[start:stop] = np.minimum(3 * np.arange(stop - start) // (stop - start), 2)
        start = stop
    return out


def dim_errors(env: TaskEnv, dynamics: Dynamics, held_out: Transitions) -> np.ndarray:
    """|f(s, a) - s'| per transition and state dim, in units of delta_scale."""
    delta = np.asarray(env.task.delta_scale)
    return np.array(
        [
            np.abs(predict(dynamics, s)[a] - s2) / delta
            for s, a, s2 in zip(*held_out[:3], strict=True)
        ]
    )


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    discrete = [n for n in env_names() if n not in TASKS or not TASKS[n].spec.continuous]
    parser.add_argument("--env", default="LunarLander-v3", choices=discrete)
    parser.add_argument("--seeds", type=int, default=5, help="f's fitted per kind of play")
    parser.add_argument("--steps", type=int, default=3000, help="held-out steps of each play")
    parser.add_argument(
        "--explore-steps",
        type=int,
        help="steps f is fitted on, with as many passes over them (default: the env's N_e)",
    )
    args = parser.parse_args(argv)
    if args.explore_steps is not None and args.explore_steps < 1:
        parser.error("--explore-steps takes 1 or more")
    torch.set_num_threads(1)
    env = TaskEnv(args.env)
    held_out = {play: transitions(env, play, args.steps, 10_000) for play in PLAYS}
    for play, (_, _, _, ends) in held_out.items():
        print(f"held-out {play} play: {ends.sum()} episodes ended in {args.steps} steps")
    head = " | ".join(f"on {play} play: inverse accuracy | error" for play in PLAYS)
    print(f"\n| f fitted on | seed | {head} |\n|---|---|{'---|---|' * len(PLAYS)}")
    fitted: dict[Play, list[Dynamics]] = {}
    for fitted_on in PLAYS:
        results = []
        fitted[fitted_on] = []
        for seed in range(args.seeds):
            dynamics = fit(env, fitted_on, seed, args.explore_steps)
            fitted[fitted_on].append(dynamics)
            results.append([v for p in PLAYS for v in score(env, dynamics, held_out[p])])
            print(f"| {fitted_on} | {seed} | {' | '.join(f'{v:.2f}' for v in results[-1])} |")
        mean = np.mean(results, axis=0)
        print(f"| {fitted_on} | mean | {' | '.join(f'{v:.2f}' for v in mean)} |")
    weighed = [i for i, w in enumerate(env.spec.weights) if w > 0]
    names = [env.spec.state_names[i] for i in weighed]
    phase = phases(held_out["expert"][3])
    print(f"\nOn the expert's play, median |error| per dim (delta_scale units), {args.seeds} f's:")
    print(f"\n| f fitted on | phase | {' | '.join(names)} |\n|---|---|{'---|' * len(names)}")
    for fitted_on in PLAYS:
        errors = np.mean(
            [dim_errors(env, f, held_out["expert"]) for f in fitted[fitted_on]], axis=0
        )
        for k, label in enumerate(PHASES):
            row = np.median(errors[phase == k][:, weighed], axis=0)
            print(f"| {fitted_on} | {label} | {' | '.join(f'{v:.2f}' for v in row)} |")
    env.close()
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
