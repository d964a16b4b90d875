"""Time one IIDM decision per task with a Table 5-1-sized learned FDM.

    python -m taspl_core.bench.iidm_timing [--decisions 20000]

Prints the median and 99th percentile, in microseconds, of `IIDM.__call__`
(the target [o_des, n(s)], one batched forward pass of f over every action,
the weighted distance and the argmin) on the calling thread.
"""

from __future__ import annotations

import argparse
import time

import numpy as np
import torch

from taspl_core.envs.gym_tasks import TASKS, TaskEnv, env_defaults
from taspl_core.method.dynamics import new_fdm
from taspl_core.method.iidm import IIDM


def time_decisions(env_name: str, decisions: int) -> tuple[float, float]:
    torch.manual_seed(0)
    env = TaskEnv(env_name)
    fdm = new_fdm(env, env_defaults(env_name))
    iidm = IIDM(env.spec, fdm.predict_all)
    rng = np.random.default_rng(0)
    states = rng.normal(size=(decisions, env.spec.state_dim)) * env.task.state_scale
    times = np.empty(decisions)
    for i, s in enumerate(states):
        t0 = time.perf_counter()
        iidm(s, s)
        times[i] = time.perf_counter() - t0
    return float(np.median(times) * 1e6), float(np.percentile(times, 99) * 1e6)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--decisions", type=int, default=20000)
    args = parser.parse_args()
    torch.set_num_threads(1)
    print("| task | actions | FDM layers | median us | p99 us |\n|---|---|---|---|---|")
    for name in TASKS:
        med, p99 = time_decisions(name, args.decisions)
        layers = env_defaults(name).fdm.layers
        n = TASKS[name].spec.num_actions
        print(f"| {name} | {n} | {layers} | {med:.1f} | {p99:.1f} |")


if __name__ == "__main__":
    main()
