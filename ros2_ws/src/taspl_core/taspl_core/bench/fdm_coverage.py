"""How well an FDM fitted on random play predicts where a policy goes.

    python -m taspl_core.bench.fdm_coverage [--env LunarLander-v3] [--seeds 5]

The offline FDM strategy fits f on N_e random-policy steps before the policy
acts, so a policy reused in a changed environment acts at step 0 with an f
that has seen only random play. This fits f exactly so (the bench's
`Dynamics`, the env's N_e and fdm_init_updates) and, as a reference, on as
many steps of the closed-form expert's play (20 % random actions, as the
demonstrations have), then scores both on held-out play of each kind:

- inverse accuracy: how often the IIDM, given the real next state as its
  target, names the action that was taken (the IIDM's job, with its w);
- error: the median over transitions of the w-weighted RMS of f(s, a) - s',
  each dim in units of its delta_scale.

Every transition counts, also those whose actions cannot be told apart (a
lander at rest), so not even a perfect f scores an accuracy of 1.
"""

from __future__ import annotations

import argparse
from collections.abc import Callable

import numpy as np
import torch

from taspl_core.config import env_defaults
from taspl_core.demos import RANDOM_FRAC
from taspl_core.dynamics import Dynamics, set_torch_threads
from taspl_core.gym_tasks import TASKS, TaskEnv
from taspl_core.iidm import IIDM
from taspl_core.teachers import expert_of

Behaviour = Callable[[np.ndarray, np.random.Generator], int]
Transitions = tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]
"""(s, a, s', whether s' ended its episode)"""


def behaviours(env: TaskEnv) -> dict[str, Behaviour]:
    expert = expert_of(env)
    n = env.spec.num_actions

    def noisy_expert(s: np.ndarray, rng: np.random.Generator) -> int:
        return int(rng.integers(n)) if rng.random() < RANDOM_FRAC else expert(s)

    return {"random": lambda s, rng: int(rng.integers(n)), "expert": noisy_expert}


def play(env: TaskEnv, act: Behaviour, steps: int, seed: int) -> Transitions:
    """`steps` steps of `act`, s' unwrapped as f predicts it."""
    rng = np.random.default_rng(seed)
    rows = []
    s = env.reset(seed=seed)
    for _ in range(steps):
        a = act(s, rng)
        s2, _, terminated, truncated = env.step(a)
        rows.append((s, a, env.spec.unwrap_next(s, s2), terminated or truncated))
        s = env.reset() if terminated or truncated else s2
    return tuple(np.array(column) for column in zip(*rows, strict=True))


def fit(env: TaskEnv, behaviour: str, seed: int) -> Dynamics:
    """f as the offline strategy fits it, on random play or on the same count of expert play."""
    cfg = env_defaults(env.task.env_id)
    torch.manual_seed(seed)
    dynamics = Dynamics(env, "offline", cfg, np.random.default_rng(seed))
    if behaviour == "random":
        dynamics.explore(seed)
        return dynamics
    states, actions, nexts, _ = play(env, behaviours(env)[behaviour], cfg.n_explore, seed)
    for s, a, s2 in zip(states, actions, nexts, strict=True):
        dynamics.buffer.add(s, a, s2)
    for _ in range(cfg.fdm_init_updates):
        dynamics.update()
    return dynamics


def score(env: TaskEnv, dynamics: Dynamics, held_out: Transitions) -> tuple[float, float]:
    """(inverse accuracy, median weighted error in delta_scale units) on `held_out`."""
    iidm = IIDM(env.spec, dynamics.model)
    w = np.asarray(env.spec.weights) > 0
    delta = np.asarray(env.task.delta_scale)
    hits, errors = [], []
    observed = np.asarray(env.spec.observed)
    for s, a, s2 in zip(*held_out[:3], strict=True):
        hits.append(iidm(s, s2[observed]) == a)
        err = (dynamics.model(s)[a] - s2) / delta
        errors.append(np.sqrt(np.mean(err[w] ** 2)))
    return float(np.mean(hits)), float(np.median(errors))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--env", default="LunarLander-v3", choices=list(TASKS))
    parser.add_argument("--seeds", type=int, default=5)
    parser.add_argument("--steps", type=int, default=3000, help="held-out steps of each play")
    args = parser.parse_args()
    set_torch_threads()
    env = TaskEnv(args.env)
    kinds = list(behaviours(env))
    held_out = {kind: play(env, behaviours(env)[kind], args.steps, 10_000) for kind in kinds}
    for kind, (_, _, _, ends) in held_out.items():
        print(f"held-out {kind} play: {ends.sum()} episodes ended in {args.steps} steps")
    print()
    head = " | ".join(f"on {k} play: inverse accuracy | error" for k in kinds)
    print(f"| f fitted on | seed | {head} |\n|---|---|{'---|---|' * len(kinds)}")
    for fitted_on in kinds:
        results = []
        for seed in range(args.seeds):
            dynamics = fit(env, fitted_on, seed)
            results.append([v for k in kinds for v in score(env, dynamics, held_out[k])])
            print(f"| {fitted_on} | {seed} | {' | '.join(f'{v:.2f}' for v in results[-1])} |")
        mean = np.mean(results, axis=0)
        print(f"| {fitted_on} | mean | {' | '.join(f'{v:.2f}' for v in mean)} |")


if __name__ == "__main__":
    main()
