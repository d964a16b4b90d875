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
    python scripts/teach_offline.py --task object_pulling --episodes 12 --reuse long_string \
        --reuse-episodes 8 --paths runs/paths      # the demo's phases; where the puck went

With --reuse VARIANT the taught pi_o is then reused in that variant as the
graph's reuse phases do: saved and loaded (`--load policy`, f afresh, or
`--reuse-load both`, f from the taught one), `--reuse-episodes` of
relearn_dynamics with no teacher, then evaluated in execute mode.

Per seed it prints the teaching's CPU time a tick (what the graph's lockstep run costs
with no DDS, tracker, controller or recorder: the floor under its speed), then the
evaluation (execute mode, no corrections): successes and the mean episode metric (car:
steps to centred and still; puck: Hausdorff distance to the reference path, m), and the
same through the learned f with the expert's own wishes as o_des, which tells a weak pi_o
from a weak f. `--paths DIR` draws, per seed, the last evaluation episode's puck and tool
paths (taught, reused, the expert via the reused f) as the demo's puck_paths.png does.
"""

from __future__ import annotations

import argparse
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import yaml

from taspl_core.algorithms.oracle_teacher import SimulatedTeacher
from taspl_core.graph.learner_setup import learner_agent
from taspl_core.graph.node_params import node_parameters
from taspl_core.graph.report import puck_paths
from taspl_sim.tasks.env import RobotTaskEnv
from taspl_sim.tasks.registry import make_task
from taspl_teleop.nodes.oracle import task_judge


@dataclass
class EpisodeResult:
    steps: int
    corrections: int
    metric: float
    success: bool
    path: np.ndarray
    """(T + 1, 2): the first two state dims at each state (the puck's x, y: the path its
    Hausdorff distance judges)."""
    tool: np.ndarray
    """(T + 1, 2): the tool's x, y at each state."""


class OfflineTeaching:
    """One seed: explore, teach with the oracle, then evaluate."""

    def __init__(
        self,
        task: str,
        seed: int,
        overrides: dict,
        variant: str = "nominal",
        mode: str = "teach",
    ) -> None:
        self.seed = seed
        teacher = node_parameters("taspl_teleop", "oracle", task)
        period = 1.0 / make_task(task).control_rate
        self.agent, _ = learner_agent(task, variant, seed, overrides, mode)
        continuous = self.agent.spec.continuous  # the learner's iidm cem: the task's box of steps
        self.env = RobotTaskEnv(task, variant, control_period=period, continuous=continuous)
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
        """mode: teach (the oracle corrects), relearn (no teacher, f learns), execute, or
        expert (o_des from the expert, via f)."""
        s, info = self.env.reset(seed=self.seed * 100_003 + self.episode)
        self.episode += 1
        corrections = steps = 0
        path, tool = [s[:2]], [info["tool"][:2]]
        while True:
            if mode == "expert":
                o = s[list(self.env.task_spec.observed)]
                h = np.clip(np.asarray(self.judge.expert(s)) / self.e_o, -1.0, 1.0)
                floor = self.agent.taut_floor(self.agent.mode)
                action = self.agent.iidm(s, o + h * self.e_o, floor=floor)
            else:
                decision = self.agent.act(s, self.teacher(s) if mode == "teach" else None)
                corrections += decision.corrected
                action = decision.action
            s, _, terminated, truncated, info = self.env.step(action)
            path.append(s[:2])
            tool.append(info["tool"][:2])
            if mode != "expert":
                self.agent.observe(s)
                self.agent.learn()
            steps += 1
            if terminated or truncated:
                if mode == "teach":
                    self.teacher(s)  # the oracle answers the last state too (it ends the episode)
                self.agent.end_episode()
                return EpisodeResult(
                    steps,
                    corrections,
                    info["episode_metric"],
                    bool(terminated),
                    np.array(path),
                    np.array(tool),
                )


def reuse(taught: OfflineTeaching, args: argparse.Namespace, overrides: dict) -> OfflineTeaching:
    """The graph's reuse phases: the taught models through checkpoints, f relearned."""
    run = OfflineTeaching(args.task, taught.seed, overrides, args.reuse, "relearn_dynamics")
    with tempfile.TemporaryDirectory() as where:
        taught.agent.save(Path(where))
        run.agent.load(Path(where), args.reuse_load)
    for _ in range(args.reuse_episodes):
        run.run_episode("relearn")
    run.start_evaluation()
    return run


def evaluate(run: OfflineTeaching, n_eval: int) -> tuple[str, EpisodeResult, EpisodeResult]:
    """The evaluation in words, its last executed episode and the last of the expert via f."""
    executed = [run.run_episode("execute") for _ in range(n_eval)]
    expert = [run.run_episode("expert") for _ in range(2)]
    words = (
        f"execute {sum(e.success for e in executed)}/{n_eval} goal, "
        f"metric {np.mean([e.metric for e in executed]):.3f} "
        f"({', '.join(f'{e.metric:.3g}' for e in executed)}); "
        f"expert via f {np.mean([e.metric for e in expert]):.3f}"
    )
    return words, executed[-1], expert[-1]


def draw_paths(task: str, seed: int, runs: dict[str, EpisodeResult], folder: Path) -> Path:
    """The puck's and the tool's paths of `runs` against the reference (the demo's figure)."""
    definition = make_task(task)
    folder.mkdir(parents=True, exist_ok=True)
    return puck_paths(
        {f"{name}, {e.metric:.3f} m": (e.path, e.tool) for name, e in runs.items()},
        definition.reference.points,
        definition.geometry.obstacles,
        f"{task}, seed {seed}: the last evaluation episode",
        folder / f"paths_seed{seed}.png",
    )


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--task", default="car_balance")
    parser.add_argument("--episodes", type=int, default=14, help="episodes before evaluation")
    parser.add_argument("--eval", type=int, default=5, help="evaluation episodes")
    parser.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2])
    parser.add_argument(
        "--set", action="append", default=[], metavar="NAME=VALUE", help="a learner parameter"
    )
    parser.add_argument("--reuse", metavar="VARIANT", help="then reuse pi_o in this variant")
    parser.add_argument("--reuse-episodes", type=int, default=4, help="relearn_dynamics episodes")
    parser.add_argument(
        "--paths",
        type=Path,
        metavar="DIR",
        help="object_pulling: draw each seed's puck and tool paths into DIR/paths_seedS.png",
    )
    parser.add_argument(
        "--reuse-load",
        choices=("policy", "both"),
        default="policy",
        help="what the reuse loads: pi_o (f afresh) or both (f from the taught one)",
    )
    args = parser.parse_args(argv)
    overrides = {}
    for item in args.set:
        name, _, value = item.partition("=")
        if not value:
            parser.error(f"--set needs NAME=VALUE, got {item!r}")
        overrides[name] = yaml.safe_load(value)
    try:  # an unknown task or variant: one line, before any teaching
        make_task(args.task, args.reuse or "nominal")
    except ValueError as err:
        parser.error(str(err))
    if args.paths and args.task != "object_pulling":
        parser.error("--paths draws the puck's paths: --task object_pulling")
    print(f"{args.task}, {args.episodes} episodes then {args.eval} evaluated, {overrides or ''}")
    for seed in args.seeds:
        start = time.monotonic()
        try:
            run = OfflineTeaching(args.task, seed, overrides)
        except ValueError as err:  # an unknown task or setting: one line, not a traceback
            parser.error(str(err))
        teaching = time.process_time()
        taught = [run.run_episode("teach") for _ in range(args.episodes)]
        teaching = time.process_time() - teaching
        run.start_evaluation()
        ticks = sum(e.steps for e in taught)
        line = (
            f"seed {seed}: {sum(e.corrections for e in taught)} corrections; taught in "
            f"{ticks} ticks, {1000 * teaching / ticks:.2f} CPU ms a tick, "
            f"{ticks / make_task(args.task).control_rate / teaching:.1f}x real time; "
        )
        words, taught_last, expert = evaluate(run, args.eval)
        line += words
        runs = {"taught": taught_last, "expert via the taught f": expert}
        if args.reuse:
            words, last, expert = evaluate(reuse(run, args, overrides), args.eval)
            line += f"; {args.reuse}, 0 corrections: {words}"
            reused = {f"{args.reuse}, reused": last, f"expert via the {args.reuse} f": expert}
            runs = {"taught": taught_last, **reused}
        if args.paths:
            line += f"; {draw_paths(args.task, seed, runs, args.paths)}"
        print(f"{line}; {time.monotonic() - start:.0f} s")


if __name__ == "__main__":
    main()
