"""Time one IIDM decision per task with its own settings (Table 5-1 sizes for the classics,
the learner's YAML for the robot tasks: the puck's ensemble and look-ahead included), then
the CEM IIDM over continuous actions beside the discrete one.

    python -m taspl_core.bench.iidm_timing [--decisions 20000]

Prints the median and 99th percentile, in microseconds, of `IIDM.__call__`
(the target [o_des, n(s)], the batched forward passes of f over every action, or
over each CEM round's candidates, the weighted distance and the argmin) on the
calling thread, with torch on one thread.
"""

from __future__ import annotations

import argparse
import time
from dataclasses import replace

import numpy as np
import torch

from taspl_core.envs.gym_tasks import TaskEnv, env_defaults, env_names, get_task
from taspl_core.method.agent import iidm_for
from taspl_core.method.dynamics import actions_model, new_fdm
from taspl_core.method.settings import AgentConfig
from taspl_core.method.task_spec import TaskSpec

PLANAR = TaskSpec(
    "4-dim state, 2-dim action", ("x", "y", "vx", "vy"), (0, 1, 2, 3), 0, (0.1,) * 4, (1.0,) * 4,
    action_dim=2,
)  # fmt: skip
"""The issue's size for the continuous IIDM's decision time: 4 state dims, 2 action values."""


def time_decisions(
    spec: TaskSpec, scales: tuple[tuple[float, ...], tuple[float, ...]], cfg: AgentConfig, n: int
) -> tuple[float, float]:
    torch.manual_seed(0)
    iidm = iidm_for(
        spec, actions_model(new_fdm(spec, *scales, cfg), spec), cfg, rng=np.random.default_rng(0)
    )
    rng = np.random.default_rng(0)
    states = rng.normal(size=(n, spec.state_dim)) * scales[0]
    observed = list(spec.observed)
    times = np.empty(n)
    for i, s in enumerate(states):
        t0 = time.perf_counter()
        iidm(s, s[observed])
        times[i] = time.perf_counter() - t0
    return float(np.median(times) * 1e6), float(np.percentile(times, 99) * 1e6)


def time_task(name: str, decisions: int, continuous: bool = False) -> tuple[float, float]:
    """`time_decisions` for a bench task with its own settings (`continuous`: its box)."""
    env = TaskEnv(name, continuous=continuous or None)
    cfg = env_defaults(name, iidm="cem") if continuous else env_defaults(name)
    return time_decisions(env.spec, _scales(name), cfg, decisions)


def _row(name: str, actions: str, cfg: AgentConfig, timing: tuple[float, float]) -> str:
    f = f"{cfg.fdm.layers} x {cfg.fdm_ensemble}, {cfg.iidm_horizon}"
    return f"| {name} | {actions} | {f} | {timing[0]:.1f} | {timing[1]:.1f} |"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--decisions", type=int, default=20000)
    args = parser.parse_args()
    torch.set_num_threads(1)
    print("| task | actions | FDM layers x members, horizon | median us | p99 us |")
    print("|---|---|---|---|---|")
    for name in env_names():
        spec = get_task(name).spec
        if spec.continuous:
            continue  # in the table below
        timing = time_task(name, args.decisions)
        print(_row(name, str(TaskEnv(name).spec.num_actions), env_defaults(name), timing))
    print()
    print("| task | IIDM | actions | FDM layers x members, horizon | median us | p99 us |")
    print("|---|---|---|---|---|---|")
    cem = AgentConfig(iidm="cem")
    grid = 9  # the 2-dim box at 3 levels a value, for the discrete IIDM beside the CEM
    planar_scales = (1.0,) * 4, (0.1,) * 4
    search = f"CEM {cem.cem_iterations} x {cem.cem_samples}"
    for label, spec, cfg in [
        (f"{PLANAR.name} | {search}", PLANAR, cem),
        (
            f"{PLANAR.name} | discrete",
            replace(PLANAR, num_actions=grid, action_dim=0),
            AgentConfig(),
        ),
    ]:
        timing = time_decisions(spec, planar_scales, cfg, args.decisions)
        actions = f"box of {spec.action_dim}" if spec.continuous else str(spec.num_actions)
        print(_row(label, actions, cfg, timing))
    for name in env_names():
        if box := get_task(name).action_box:  # the robot tasks' continuous steps too
            timing = time_task(name, args.decisions, continuous=True)
            cfg = env_defaults(name, iidm="cem")
            print(_row(f"{name} | {search}", f"box of {box}", cfg, timing))


def _scales(name: str) -> tuple[tuple[float, ...], tuple[float, ...]]:
    task = get_task(name)
    return task.state_scale, task.delta_scale


if __name__ == "__main__":
    main()
