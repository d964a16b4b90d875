"""Teach a robot task in one process, no DDS: how the learner would do, seed by seed, in seconds.

The same pieces as the lockstep graph, called directly: the Gymnasium env
over the task's MJCF and Cartesian step logic (taspl_sim), the PILOTING
agent with the learner's YAML settings (taspl_core), the oracle teacher with
the oracle's YAML settings (taspl_teleop). No tracker and no controller in
between, so figures differ from the graph's in detail, not in kind; use it
to see the spread over seeds or to try a setting before a graph run.

    source env.sh
    python scripts/teach_offline.py --task car_balance --episodes 14 --seeds 0 1 2 3
    python scripts/teach_offline.py --task object_pulling --episodes 9 --set fdm_lr=0.001

Per seed it prints the evaluation (execute mode, no corrections): successes
and the mean episode metric (car: steps to centred and still; puck:
Hausdorff distance to the reference path, m), and the same through the
learned f with the expert's own wishes as o_des, which tells a weak pi_o from
a weak f.
"""

from __future__ import annotations

import argparse
import time
from dataclasses import dataclass

import numpy as np
import yaml

from taspl_core.algorithms.oracle_teacher import SimulatedTeacher
from taspl_core.graph.learner_setup import learner_agent
from taspl_core.graph.node_params import node_parameters
from taspl_sim.tasks.env import RobotTaskEnv
from taspl_sim.tasks.registry import make_task
from taspl_teleop.nodes.oracle import task_judge


@dataclass
class EpisodeResult:
    steps: int
    corrections: int
    metric: float
    success: bool


class OfflineTeaching:
    """One seed: explore, teach with the oracle, then evaluate."""

    def __init__(self, task: str, seed: int, overrides: dict) -> None:
        self.seed = seed
        teacher = node_parameters("taspl_teleop", "oracle", task)
        self.env = RobotTaskEnv(task, control_period=1.0 / make_task(task).control_rate)
        self.agent, _ = learner_agent(task, seed=seed, overrides=overrides)
        self.judge = task_judge(task)
        self.e_o = np.asarray(self.judge.e_o, dtype=float)
        band = [teacher["dead_band"] * e for e in self.judge.e_o]
        self.teacher = SimulatedTeacher(
            self.judge.expert, band, teacher["p0"], teacher["beta"], seed
        )
        self.episode = 0
        self.teacher(self.env.reset(seed=seed)[0])  # the graph's oracle answers the start-up state

    def start_evaluation(self) -> None:
        """Execute from here on, numbering episodes from 0 as a fresh `--mode execute` run does."""
        self.agent.set_mode("execute")
        self.episode = 0

    def run_episode(self, mode: str) -> EpisodeResult:
        """mode: teach (the oracle corrects), execute, or expert (o_des from the expert, via f)."""
        s, _ = self.env.reset(seed=self.seed * 100_003 + self.episode)
        self.episode += 1
        corrections = steps = 0
        while True:
            if mode == "expert":
                o = s[list(self.env.task_spec.observed)]
                h = np.clip(np.asarray(self.judge.expert(s)) / self.e_o, -1.0, 1.0)
                action = self.agent.iidm(s, o + h * self.e_o)
            else:
                decision = self.agent.act(s, self.teacher(s) if mode == "teach" else None)
                corrections += decision.corrected
                action = decision.action
            s, _, terminated, truncated, info = self.env.step(action)
            if mode != "expert":
                self.agent.observe(s)
                self.agent.learn()
            steps += 1
            if terminated or truncated:
                if mode == "teach":
                    self.teacher(s)  # the oracle answers the last state too (it ends the episode)
                self.agent.end_episode()
                return EpisodeResult(steps, corrections, info["episode_metric"], bool(terminated))


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--task", default="car_balance")
    parser.add_argument("--episodes", type=int, default=14, help="episodes before evaluation")
    parser.add_argument("--eval", type=int, default=5, help="evaluation episodes")
    parser.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2])
    parser.add_argument(
        "--set", action="append", default=[], metavar="NAME=VALUE", help="a learner parameter"
    )
    args = parser.parse_args(argv)
    overrides = {}
    for item in args.set:
        name, _, value = item.partition("=")
        if not value:
            parser.error(f"--set needs NAME=VALUE, got {item!r}")
        overrides[name] = yaml.safe_load(value)
    print(f"{args.task}, {args.episodes} episodes then {args.eval} evaluated, {overrides or ''}")
    for seed in args.seeds:
        start = time.monotonic()
        try:
            run = OfflineTeaching(args.task, seed, overrides)
        except ValueError as err:  # an unknown task or setting: one line, not a traceback
            parser.error(str(err))
        taught = [run.run_episode("teach") for _ in range(args.episodes)]
        run.start_evaluation()
        executed = [run.run_episode("execute") for _ in range(args.eval)]
        expert = [run.run_episode("expert") for _ in range(2)]
        print(
            f"seed {seed}: {sum(e.corrections for e in taught)} corrections; "
            f"execute {sum(e.success for e in executed)}/{args.eval} goal, "
            f"metric {np.mean([e.metric for e in executed]):.3f} "
            f"({', '.join(f'{e.metric:.3g}' for e in executed)}); "
            f"expert via f {np.mean([e.metric for e in expert]):.3f}; "
            f"{time.monotonic() - start:.0f} s"
        )


if __name__ == "__main__":
    main()
