"""Time one IIDM decision per task with its own settings (Table 5-1 sizes for the classics,
the learner's YAML for the robot tasks: the puck's ensemble and look-ahead included).

    python -m taspl_core.bench.iidm_timing [--decisions 20000]

Prints the median and 99th percentile, in microseconds, of `IIDM.__call__`
(the target [o_des, n(s)], the batched forward passes of f over every action,
the weighted distance and the argmin) on the calling thread.
"""

from __future__ import annotations

import argparse
import time

import numpy as np
import torch

from taspl_core.envs.gym_tasks import TaskEnv, env_defaults, env_names
from taspl_core.method.agent import iidm_for
from taspl_core.method.dynamics import new_fdm


def time_decisions(env_name: str, decisions: int) -> tuple[float, float]:
    torch.manual_seed(0)
    env, cfg = TaskEnv(env_name), env_defaults(env_name)
    fdm = new_fdm(env.spec, env.task.state_scale, env.task.delta_scale, cfg)
    iidm = iidm_for(env.spec, fdm.predict_all, cfg)
    rng = np.random.default_rng(0)
    states = rng.normal(size=(decisions, env.spec.state_dim)) * env.task.state_scale
    observed = list(env.spec.observed)
    times = np.empty(decisions)
    for i, s in enumerate(states):
        t0 = time.perf_counter()
        iidm(s, s[observed])
        times[i] = time.perf_counter() - t0
    return float(np.median(times) * 1e6), float(np.percentile(times, 99) * 1e6)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--decisions", type=int, default=20000)
    args = parser.parse_args()
    torch.set_num_threads(1)
    print("| task | actions | FDM layers x members, horizon | median us | p99 us |")
    print("|---|---|---|---|---|")
    for name in env_names():
        med, p99 = time_decisions(name, args.decisions)
        cfg = env_defaults(name)
        n = TaskEnv(name).spec.num_actions
        f = f"{cfg.fdm.layers} x {cfg.fdm_ensemble}, {cfg.iidm_horizon}"
        print(f"| {name} | {n} | {f} | {med:.1f} | {p99:.1f} |")


if __name__ == "__main__":
    main()
