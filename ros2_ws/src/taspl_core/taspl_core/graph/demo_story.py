"""The thesis's story on the simulated iiwa, as a sequence of graph runs.

Each phase is one run of the whole graph (the same description `bringup`
starts), in lockstep with fixed seeds, and ends when the learner has done
its episodes. The phases share checkpoint folders: teaching leaves pi_o
there, the changed-dynamics phases start from that pi_o alone and relearn f.
A phase reads only its own task's earlier phases, so in lockstep the car's
and the puck's phases run side by side, each task on its own ROS domain: one
lockstep graph is a chain of processes one after another and keeps about 1.3
cores busy, so two of them fill a 2-core machine.
"""

from __future__ import annotations

import contextlib
import itertools
import shutil
import threading
import time
from collections.abc import Callable
from concurrent.futures import FIRST_EXCEPTION, Future, ThreadPoolExecutor, wait
from dataclasses import dataclass, replace
from pathlib import Path

import domain_coordinator
from tqdm import tqdm

from taspl_core.graph.description import GraphOptions, NodeSpec, describe_graph
from taspl_core.graph.report import describe
from taspl_core.graph.supervisor import Supervisor
from taspl_core.method.episodes import EpisodeLog


@dataclass(frozen=True)
class Phase:
    """One graph run of the demo."""

    name: str
    title: str
    options: GraphOptions
    copy_policy_from: str = ""
    """A phase whose pi_o this one starts from (its f starts from scratch)."""


def phases(
    episodes_scale: float = 1.0,
    teacher: str = "oracle",
    viewer: bool = False,
    viewer_bridge: bool = False,
) -> list[Phase]:
    """The demo's phases; `episodes_scale` < 1 gives the short variant (`demo --quick`).

    With a person teaching (keyboard, joystick) the graph runs in real time;
    the oracle teaches in lockstep.
    """

    def n(episodes: int) -> int:
        return max(2, round(episodes * episodes_scale))

    live = {
        "teacher": teacher,
        "lockstep": teacher == "oracle",
        "viewer": viewer,
        "viewer_bridge": viewer_bridge,
    }
    # The short variant also seeds f with fewer random steps (the configured N_e is 2000).
    live["explore_steps"] = 400 if episodes_scale < 1 else -1
    car = GraphOptions(task="car_balance", record=True, **live)
    puck = GraphOptions(task="object_pulling", record=True, **live)
    reuse = {"teacher": "none", "mode": "relearn_dynamics", "load": "policy"}
    run = {"teacher": "none", "mode": "execute", "load": "both"}  # a loaded f: no exploring
    return [
        Phase("car_teach", "car balancing: explore, then teach", replace(car, episodes=n(14))),
        Phase(
            "car_execute",
            "car balancing: execute the taught policy",
            replace(car, episodes=n(10), **run),
        ),
        Phase(
            "car_push",
            "push variant: pi_o reused, only f relearned",
            replace(car, variant="push", episodes=n(20), **reuse),
            copy_policy_from="car_teach",
        ),
        Phase(
            "car_pivot_moved",
            "pivot-moved variant: pi_o reused, only f relearned",
            replace(car, variant="pivot_moved", episodes=n(20), **reuse),
            copy_policy_from="car_teach",
        ),
        Phase("puck_teach", "object pulling: explore, then teach", replace(puck, episodes=n(12))),
        Phase(
            "puck_long_string",
            "long string: pi_o reused, only f relearned",
            replace(puck, variant="long_string", episodes=n(8), **reuse),
            copy_policy_from="puck_teach",
        ),
    ]


def task_chains(plan: list[Phase]) -> list[list[Phase]]:
    """The phases grouped by task, each group in the plan's order."""
    chains: dict[str, list[Phase]] = {}
    for phase in plan:
        chains.setdefault(phase.options.task, []).append(phase)
    return list(chains.values())


def run_story(
    plan: list[Phase],
    report: Path,
    share_dir: Callable[[str], Path],
    resolve: Callable[[NodeSpec], Path],
    control_rate: Callable[[str], float],
    env: dict[str, str],
    log: Callable[[str], None],
    say: Callable[[str], None],
) -> dict[str, list[dict[str, str]]]:
    """Run every phase; return each one's episodes by name.

    In lockstep without a viewer the tasks run side by side: the first on `env`'s domain,
    the others each on a domain reserved with domain_coordinator (the launch_testing way).
    A person teaching, or someone watching, gets one phase at a time, in the plan's order.
    """
    chains = task_chains(plan)
    # Here, not in the threads: the tasks' modules import each other (an import deadlock).
    rates = {chain[0].options.task: control_rate(chain[0].options.task) for chain in chains}
    side_by_side = all(
        p.options.lockstep and not (p.options.viewer or p.options.viewer_bridge) for p in plan
    )
    results: dict[str, list[dict[str, str]]] = {}
    stop = threading.Event()

    def run_chain(chain: list[Phase], chain_env: dict[str, str], position: int) -> None:
        for phase in chain:
            if stop.is_set():
                return
            number = plan.index(phase) + 1
            say(f"== phase {number}/{len(plan)}: {phase.title}")
            rate = rates[phase.options.task]
            episodes = run_phase(
                phase, report, share_dir, resolve, rate, chain_env, log, stop, position
            )
            results[phase.name] = episodes
            say(f"   {phase.name}: {describe(episodes)}")

    if not side_by_side:
        for chain in chains:
            run_chain(chain, env, 0)
        return results
    own = int(env.get("ROS_DOMAIN_ID") or 0)
    with contextlib.ExitStack() as domains:
        envs = [env]
        for _ in chains[1:]:
            domain = domains.enter_context(domain_coordinator.domain_id(_other_than(own)))
            envs.append({**env, "ROS_DOMAIN_ID": str(domain)})
            say(f"demo: {chains[len(envs) - 1][0].options.task} on ROS_DOMAIN_ID={domain}")
        failure = _run_side_by_side(run_chain, chains, envs, stop)
    if failure is not None:
        raise failure
    return results


def _run_side_by_side(
    run_chain: Callable[[list[Phase], dict[str, str], int], None],
    chains: list[list[Phase]],
    envs: list[dict[str, str]],
    stop: threading.Event,
) -> BaseException | None:
    """Each chain in a thread; the first failure (or Ctrl-C) stops the others' graphs.
    Returned, not raised, so domain_coordinator (which retries on OSError) never sees it."""
    with ThreadPoolExecutor(len(chains)) as pool:
        futures = [
            pool.submit(run_chain, c, e, i)
            for i, (c, e) in enumerate(zip(chains, envs, strict=True))
        ]
        try:
            done, _ = wait(futures, return_when=FIRST_EXCEPTION)
            failure = next((e for e in map(Future.exception, done) if e is not None), None)
            if failure is not None:
                stop.set()
            wait(futures)
            return failure
        except BaseException as interrupted:  # Ctrl-C: stop every graph, then say so
            stop.set()
            wait(futures)
            return interrupted


def _other_than(domain: int) -> Callable[[], int]:
    """domain_coordinator's selector over 1-100, skipping the domain the demo was given
    (round and round: after 100 tries domain_coordinator says none is free)."""
    candidates = itertools.cycle(d for d in range(1, 101) if d != domain)
    return lambda: next(candidates)


def phase_dirs(report: Path, phase: Phase) -> tuple[Path, Path]:
    """(checkpoint folder, bag folder) of a phase inside the report."""
    return report / "checkpoints" / phase.name, report / "bags" / phase.name


def run_phase(
    phase: Phase,
    report: Path,
    share_dir: Callable[[str], Path],
    resolve: Callable[[NodeSpec], Path],
    task_control_rate: float,
    env: dict[str, str],
    log: Callable[[str], None],
    stop: threading.Event,
    position: int,
) -> list[dict[str, str]]:
    """Run one phase to its end with a progress bar per episode (at line `position`);
    return its episodes. `stop` set ends the phase's graph and fails the phase."""
    ckpt, bag = phase_dirs(report, phase)
    source = phase.copy_policy_from
    if source:
        ckpt.mkdir(parents=True, exist_ok=True)
        shutil.copy(report / "checkpoints" / source / "policy.pt", ckpt / "policy.pt")
    elif phase.options.load:
        ckpt = report / "checkpoints" / _teacher_phase(phase)
    bag.parent.mkdir(parents=True, exist_ok=True)
    opts = replace(
        phase.options, checkpoint_dir=str(ckpt), bag=str(bag) if phase.options.record else ""
    )
    if bag.exists():
        shutil.rmtree(bag)
    episodes_csv = ckpt / "episodes.csv"
    before = len(EpisodeLog.read(episodes_csv)) if episodes_csv.exists() else 0
    supervisor = Supervisor(resolve, env, log, log_dir=report / "logs" / phase.name)
    supervisor.start(describe_graph(opts, share_dir, task_control_rate))
    bar = tqdm(total=opts.episodes, desc=phase.name, unit="episode", position=position)

    def progress() -> bool:
        rows = EpisodeLog.read(episodes_csv)[before:] if episodes_csv.exists() else []
        if len(rows) > bar.n:
            last = rows[-1]
            bar.set_postfix(
                mode=last["mode"],
                ret=f"{float(last['episode_return']):.0f}",
                feedback=f"{float(last['feedback_rate']):.2f}",
            )
            bar.update(len(rows) - bar.n)
        return False

    start = time.monotonic()
    status = supervisor.wait(until=lambda: progress() or stop.is_set(), poll_s=0.5)
    progress()
    bar.close()
    if stop.is_set():
        raise RuntimeError(f"phase {phase.name} stopped")
    if status != 0:
        raise RuntimeError(f"phase {phase.name} failed (status {status})")
    log(f"[demo] {phase.name} done in {time.monotonic() - start:.0f} s")
    return EpisodeLog.read(episodes_csv)[before:]


def _teacher_phase(phase: Phase) -> str:
    """The teaching phase of the same task: where an execute phase loads its models."""
    return f"{phase.name.split('_')[0]}_teach"
