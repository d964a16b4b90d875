"""How well any policy can do on Pendulum-v1 with the bench's five torque levels.

    python -m taspl_core.bench.pendulum_optimum [--variant all] [--torque-levels 41]

Table I's Pendulum return (-86.63) is better than the closed-form expert the
simulated teacher is built on, and better than any policy of this action set
on the bench's starts: the bench's targets are 5 % from the optimum this
computes. This estimates the best return for the same
action set by finite-horizon dynamic programming over a grid of
(theta, theta_dot), with the env's own equations, constants, cost and episode
length, then plays that policy, the expert and zero torque in the real
Gymnasium env, from the bench's evaluation starts and from 100 random starts.
The DP's own value at the starts is its estimate of the optimum; the return it
plays is what a policy achieves. With --variant it does the same in each
changed environment, from the starts the bench evaluates the reused policy on,
beside Table I's return for it. The starts are those of a bench run with
seeds 0..runs-1 and the default --eval-episodes (no --seed-offset, --quick or
--set, which change them). With --torque-levels N the action set is N torques evenly
over [-max, max]: a fine grid stands for the continuous torque of `bench --iidm cem`.
"""

from __future__ import annotations

import argparse
from dataclasses import dataclass

import numpy as np

from taspl_core.algorithms.teachers import make_teacher, pendulum_expert
from taspl_core.bench.runner import evaluation_starts
from taspl_core.envs.gym_tasks import ORIGINAL, TaskEnv, env_defaults, get_task
from taspl_core.envs.run_config import TeacherConfig

ENV = "Pendulum-v1"


def _wrap(theta: np.ndarray) -> np.ndarray:
    return (theta + np.pi) % (2 * np.pi) - np.pi


@dataclass(frozen=True)
class PendulumModel:
    """Pendulum-v1's step and cost (gymnasium/envs/classic_control/pendulum.py), constants
    read from the env."""

    g: float
    m: float
    length: float
    dt: float
    max_speed: float
    torques: tuple[float, ...]
    steps: int

    @classmethod
    def of(cls, env: TaskEnv, levels: tuple[float, ...] | None = None) -> PendulumModel:
        """The model of `env` with torques at `levels` (default: the bench's five)."""
        sim = env.unwrapped
        levels = get_task(ENV).action_levels if levels is None else levels
        torques = tuple(env.params["actuator_gain"] * sim.max_torque * a for a in levels)
        steps = env.env.spec.max_episode_steps
        return cls(sim.g, sim.m, sim.l, sim.dt, sim.max_speed, torques, steps)

    def step(self, theta: np.ndarray, omega: np.ndarray, u: float):
        accel = 3 * self.g / (2 * self.length) * np.sin(theta) + 3.0 / (self.m * self.length**2) * u
        omega2 = np.clip(omega + accel * self.dt, -self.max_speed, self.max_speed)
        return theta + omega2 * self.dt, omega2

    @staticmethod
    def cost(theta: np.ndarray, omega: np.ndarray, u: float) -> np.ndarray:
        return _wrap(theta) ** 2 + 0.1 * omega**2 + 0.001 * u**2


class GridPolicy:
    """argmin over the torques of cost + V_{t+1}, V on a (theta, omega) grid, bilinear."""

    def __init__(self, model: PendulumModel, n_theta: int = 361, n_omega: int = 241) -> None:
        self.model = model
        self.thetas = np.linspace(-np.pi, np.pi, n_theta, endpoint=False)
        self.omegas = np.linspace(-model.max_speed, model.max_speed, n_omega)
        th, om = np.meshgrid(self.thetas, self.omegas, indexing="ij")
        self.values = [np.zeros_like(th)]  # V_T = 0; built backwards to V_0
        for _ in range(model.steps):
            q = np.stack([self._q(th, om, u, self.values[-1]) for u in model.torques])
            self.values.append(q.min(axis=0))
        self.values.reverse()

    def _interp(self, v: np.ndarray, theta: np.ndarray, omega: np.ndarray) -> np.ndarray:
        x = (_wrap(theta) + np.pi) / (self.thetas[1] - self.thetas[0])
        i0 = np.floor(x).astype(int) % len(self.thetas)
        i1, fx = (i0 + 1) % len(self.thetas), x - np.floor(x)
        speed = self.model.max_speed
        y = (np.clip(omega, -speed, speed) + speed) / (self.omegas[1] - self.omegas[0])
        j0 = np.clip(np.floor(y).astype(int), 0, len(self.omegas) - 2)
        fy = y - j0
        return (
            v[i0, j0] * (1 - fx) * (1 - fy)
            + v[i1, j0] * fx * (1 - fy)
            + v[i0, j0 + 1] * (1 - fx) * fy
            + v[i1, j0 + 1] * fx * fy
        )

    def _q(self, theta, omega, u: float, v_next: np.ndarray) -> np.ndarray:
        return self.model.cost(theta, omega, u) + self._interp(
            v_next, *self.model.step(theta, omega, u)
        )

    @staticmethod
    def _angle(obs: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        return np.array(np.arctan2(obs[1], obs[0])), np.array(obs[2])

    def value(self, obs: np.ndarray) -> float:
        """The DP's estimate of the best return from this start."""
        return -float(self._interp(self.values[0], *self._angle(obs)))

    def __call__(self, obs: np.ndarray, t: int) -> int:
        theta, omega = self._angle(obs)
        q = [self._q(theta, omega, u, self.values[t + 1]) for u in self.model.torques]
        return int(np.argmin(q))


def play(act, starts: list[int], variant: str = ORIGINAL, continuous: bool = False) -> np.ndarray:
    """The return of `act(obs, t)` from each start (a torque level's index, or with
    `continuous` a torque in units of the limit)."""
    env = TaskEnv(ENV, variant, continuous=continuous)
    returns = []
    for seed in starts:
        s, total, done, t = env.reset(seed=seed), 0.0, False, 0
        while not done:
            s, r, terminated, truncated = env.step(act(s, t))
            total, done, t = total + r, terminated or truncated, t + 1
        returns.append(total)
    return np.array(returns)


def play_optimum(
    optimum: GridPolicy, starts: list[int], variant: str, levels: tuple[float, ...] | None
) -> np.ndarray:
    """The DP's policy played from `starts`: a bench level's index, or a grid's torque."""
    if levels is None:
        return play(optimum, starts, variant)
    return play(lambda s, t: np.array([levels[optimum(s, t)]]), starts, variant, True)


def teacher_policy(variant: str = ORIGINAL):
    """The simulated teacher's own policy in `variant`: the action it wants each step (the
    expert's motion of the original, as near as `variant` allows)."""
    teacher = make_teacher(
        TaskEnv(ENV, variant), TaskEnv(ENV), TeacherConfig(), np.random.default_rng(0)
    )
    return lambda s, t: teacher.wanted(s)


def _stats(x: np.ndarray) -> str:
    return f"{x.mean():.1f} ± {x.std():.1f}"


def _variants_table(
    names: list[str], runs: int, episodes: int, levels: tuple[float, ...] | None
) -> None:
    """The optimum and the teacher's own return in each environment, from the starts the
    bench evaluates on there, beside the bench's target."""
    print(
        "| environment | dynamic programming, its value estimate | played | the teacher's "
        "policy | teacher from the optimum | bench target | target from the teacher |"
    )
    print("|---|---|---|---|---|---|---|")
    for name in names:
        env = TaskEnv(ENV, name)
        optimum = GridPolicy(PendulumModel.of(env, levels))
        starts = evaluation_starts(name, runs, episodes)
        estimate = np.array([optimum.value(env.reset(seed=s)) for s in starts])
        played = play_optimum(optimum, starts, name, levels)
        teacher = play(teacher_policy(name), starts, name)
        target = env_defaults(ENV).target(name)
        print(
            f"| {name} | {_stats(estimate)} | {_stats(played)} | {_stats(teacher)} | "
            f"{teacher.mean() / played.mean() - 1.0:+.1%} | {target:g} | "
            f"{target / teacher.mean() - 1.0:+.1%} |"
        )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--runs", type=int, default=10, help="bench seeds whose starts to use")
    parser.add_argument(
        "--variant", nargs="*", default=[], help="changed environments too ('all' for every one)"
    )
    parser.add_argument(
        "--torque-levels",
        type=int,
        help="N torques evenly over [-max, max] (default: the bench's five levels)",
    )
    args = parser.parse_args()
    if args.torque_levels is not None and args.torque_levels < 2:
        parser.error("--torque-levels takes 2 or more")
    levels = None if args.torque_levels is None else tuple(np.linspace(-1, 1, args.torque_levels))
    known = list(get_task(ENV).variants)
    variants = (
        [ORIGINAL, *(v for v in known if v != ORIGINAL)]
        if args.variant == ["all"]
        else args.variant
    )
    unknown = [name for name in variants if name not in (ORIGINAL, *known)]
    if unknown:
        parser.error(f"unknown variant {unknown[0]!r}; valid: {ORIGINAL}, {', '.join(known)}")
    env = TaskEnv(ENV)
    model = PendulumModel.of(env, levels)
    optimum = GridPolicy(model)
    zero = get_task(ENV).action_levels.index(0.0)
    episodes = env_defaults(ENV).eval_episodes
    columns = (evaluation_starts(ORIGINAL, args.runs, episodes), list(range(100)))
    print(
        f"| policy ({len(model.torques)} torque levels) | bench evaluation starts | 100 random starts |"
    )
    print("|---|---|---|")
    estimates = [np.array([optimum.value(env.reset(seed=s)) for s in c]) for c in columns]
    print(f"| dynamic programming, its value estimate | {' | '.join(map(_stats, estimates))} |")
    print(
        "| dynamic programming, played | "
        f"{' | '.join(_stats(play_optimum(optimum, c, ORIGINAL, levels)) for c in columns)} |"
    )
    for name, act in (
        ("closed-form expert (the teacher's)", lambda s, t: pendulum_expert(s)),
        ("the teacher's own policy (its pupil's ceiling)", teacher_policy()),
        ("zero torque", lambda s, t: zero),
    ):
        print(f"| {name} | {' | '.join(_stats(play(act, c)) for c in columns)} |")
    if variants:
        print()
        _variants_table(variants, args.runs, episodes, levels)


if __name__ == "__main__":
    main()
