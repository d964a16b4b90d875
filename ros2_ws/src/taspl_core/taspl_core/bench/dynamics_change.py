"""The world changes under an executing robot, unannounced: does the agent notice and recover?

One run per (task, seed): pi_o and f taught as `bench` teaches them (the
piloting teach phase, the task's oracle), then the agent the learner node runs
(`PilotingAgent`, execute mode, `detect_dynamics_change` as its settings say)
drives the task in one long stream of episodes:

- nominal: `nominal_s` of simulated time in the taught world; every detection
  there is a false alarm;
- changed: `switch_s` in the taught world, then the variant switched
  mid-episode (`RobotTaskEnv.switch_variant`, no reset), nobody tells the
  agent; it runs on until `after_s` past its return to execute. Reported: the
  detection delay (simulated s from the switch), the relearning time and, of the
  episodes that start after the return, how many reach the goal (the car
  centred) and the task's own metric (the puck's Hausdorff distance), with 0
  corrections: no teacher exists in these runs.
"""

from __future__ import annotations

import copy
from dataclasses import dataclass

import numpy as np
import torch

from taspl_core.bench.runner import ALGORITHMS, Context, RunSpec
from taspl_core.envs.gym_tasks import TaskEnv, env_defaults
from taspl_core.method.agent import PilotingAgent
from taspl_core.method.settings import AgentConfig


@dataclass(frozen=True)
class WatchSpec:
    env: str
    seed: int
    variant: str
    """The variant switched to mid-run."""
    nominal_s: float = 1800.0
    switch_s: float = 60.0
    after_s: float = 120.0
    """Simulated s of execution after the return to execute (or, never back, after the
    switch) over which the recovered episodes are counted."""
    agent: tuple[tuple[str, object], ...] = ()
    """Settings of the executing agent beside the task's defaults (flat names), e.g.
    (("reset_dynamics_on_relearn", False),); teaching (`teach`) has its own."""


def check_executing_settings(
    env: str, settings: dict[str, object], taught: dict[str, object] | None = None
) -> None:
    """Refuse, before any teaching, executing settings the taught models cannot run with:
    teaching uses the task's defaults (and `taught`), so the action space and the models'
    shapes must be theirs (one line, not a mismatch deep in the first decision)."""
    taught = taught or {}

    def shape(cfg: AgentConfig) -> dict[str, object]:
        return {
            "iidm": cfg.iidm,
            "fdm_ensemble": cfg.fdm_ensemble,
            "fdm_layers": cfg.fdm.layers,
            "policy_layers": cfg.policy.layers,
        }

    was = shape(env_defaults(env, **taught))
    executing = shape(env_defaults(env, **(taught | settings)))
    differ = [k for k in was if was[k] != executing[k]]
    if differ:
        raise ValueError(
            f"{', '.join(differ)}: the executing agent runs the models taught with {env}'s "
            f"settings ({', '.join(f'{k}={was[k]}' for k in differ)}), so it "
            "cannot change them; set only how it executes and detects"
        )


def teach(env: str, seed: int, **settings: object) -> tuple:
    """pi_o and f as `bench --algorithm piloting --fdm offline` teaches them at `seed` (with
    `settings`, flat names, beside the task's defaults)."""
    torch.set_num_threads(1)
    torch.manual_seed(seed)
    cfg = env_defaults(env, **settings)
    spec = RunSpec("piloting", env, "offline", seed)
    box = cfg.continuous_actions
    ctx = Context(spec, cfg, np.random.default_rng(seed), TaskEnv(env, continuous=box))
    (policy, fdm), result = ALGORITHMS["piloting"].teach(
        ctx, TaskEnv(env, continuous=box), TaskEnv(env, continuous=box)
    )
    return policy, fdm, result


class Stream:
    """One long stream of episodes of `env`, the agent stepped as the learner steps it."""

    def __init__(self, env: TaskEnv, agent: PilotingAgent, seed: int) -> None:
        self.env, self.agent, self.seed = env, agent, seed
        self.dt = self.env.unwrapped.world.control_period
        self.ticks = 0
        self.s = self.env.reset(seed=self.seed)
        self.episode_start = 0
        self.episodes: list[dict] = []
        self.detections: list[int] = []
        self.returns: list[int] = []
        """Ticks at which the agent went back to execute after a detected change."""

    def step(self) -> None:
        agent = self.agent
        before = agent.changes_detected, agent.mode
        decision = agent.act(self.s)
        s2, _, terminated, truncated = self.env.step(decision.action)
        self.ticks += 1
        agent.observe(s2)
        agent.learn()
        if agent.changes_detected > before[0]:
            self.detections.append(self.ticks)
        elif agent.mode == "execute" and before[1] != "execute":
            self.returns.append(self.ticks)
        if terminated or truncated:
            self.episodes.append(
                {
                    "start": self.episode_start,
                    "end": self.ticks,
                    "success": bool(terminated),
                    "metric": self.env.episode_metric,
                }
            )
            agent.end_episode()
            self.s, self.episode_start = self.env.reset(), self.ticks
        else:
            self.s = s2

    @classmethod
    def executing(cls, env_id: str, policy, fdm, seed: int, **settings: object) -> Stream:
        """The learner's agent (as the node makes it, the taught models loaded) executing,
        with `settings` (flat names) beside the task's defaults."""
        cfg = env_defaults(env_id, **settings)
        env = TaskEnv(env_id, continuous=cfg.continuous_actions)
        scales = env.task.state_scale, env.task.delta_scale
        agent = PilotingAgent.create(env.spec, *scales, cfg, seed, mode="execute")
        agent.adopt(copy.deepcopy(policy), copy.deepcopy(fdm))
        return cls(env, agent, seed)

    def run_for(self, seconds: float) -> None:
        end = self.ticks + round(seconds / self.dt)
        while self.ticks < end:
            self.step()


def watch(spec: WatchSpec, policy, fdm) -> dict:
    """The nominal and the changed stream of one seed (module docstring); a row."""
    settings = dict(spec.agent)
    nominal = Stream.executing(spec.env, policy, fdm, spec.seed, **settings)
    nominal.run_for(spec.nominal_s)
    changed = Stream.executing(spec.env, policy, fdm, spec.seed + 1, **settings)
    changed.run_for(spec.switch_s)
    switch = changed.ticks
    false_before = len(changed.detections)
    relearning = changed.agent.mode != "execute"  # after a false alarm: it cannot detect
    changed.s = changed.env.unwrapped.switch_variant(spec.variant)
    limit = switch + round(3600.0 / changed.dt)  # an hour of relearning at most

    def back() -> int | None:
        """The first return to execute after the switch (and after a detection in it)."""
        first = min((t for t in changed.detections if t > switch), default=None)
        if first is None and not relearning:
            return None
        return min((t for t in changed.returns if t > (first or switch)), default=None)

    while back() is None and changed.ticks < limit:
        changed.step()
    returned = back()
    start = returned or changed.ticks  # never back: what it does relearning, from here
    changed.run_for(spec.after_s)
    after = [e for e in changed.episodes if e["start"] >= start]
    # relearning at the switch (after a false alarm), the agent cannot detect: no delay
    detected = [] if relearning else [t for t in changed.detections if t > switch]
    metrics = [e["metric"] for e in after if np.isfinite(e["metric"])]
    dt = changed.dt
    return {
        "env": spec.env,
        "variant": spec.variant,
        "seed": spec.seed,
        "nominal_s": round((nominal.ticks + switch) * dt, 1),  # both streams' nominal time
        "false_alarms": len(nominal.detections) + false_before,
        "relearning_at_switch": relearning,
        "detected": bool(detected),
        "delay_s": round((detected[0] - switch) * dt, 2) if detected else None,
        "relearn_s": round((returned - (detected or [switch])[0]) * dt, 1) if returned else None,
        "episodes_after": len(after),
        "goals_after": sum(e["success"] for e in after),
        "metric_after": round(float(np.mean(metrics)), 4) if metrics else None,
    }
