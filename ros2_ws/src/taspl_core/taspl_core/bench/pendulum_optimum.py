"""How well any policy can do on Pendulum-v1 with the bench's five torque levels.

    python -m taspl_core.bench.pendulum_optimum

Table I's Pendulum return (-86.63) is better than the closed-form expert the
simulated teacher is built on. This computes a near-optimal policy for the
same action set by finite-horizon dynamic programming over a grid of
(theta, theta_dot) with Pendulum-v1's own equations, cost and 200-step
episode, then plays it, the expert and nothing (zero torque) in the real
Gymnasium env: from the bench's evaluation starts and from 100 random starts.
What the optimum scores is the most a taught policy can reach.
"""

from __future__ import annotations

import argparse

import numpy as np

from taspl_core.evaluation import eval_seeds
from taspl_core.gym_tasks import TaskEnv
from taspl_core.teachers import pendulum_expert

G, M, L, DT, MAX_SPEED, MAX_TORQUE, STEPS = 10.0, 1.0, 1.0, 0.05, 8.0, 2.0, 200
LEVELS = np.array([-1.0, -0.5, 0.0, 0.5, 1.0]) * MAX_TORQUE


def _dynamics(theta: np.ndarray, omega: np.ndarray, u: float) -> tuple[np.ndarray, np.ndarray]:
    """Pendulum-v1's step (gymnasium/envs/classic_control/pendulum.py)."""
    omega2 = np.clip(omega + (3 * G / (2 * L) * np.sin(theta) + 3.0 / (M * L**2) * u) * DT, -8, 8)
    return theta + omega2 * DT, omega2


def _wrap(theta: np.ndarray) -> np.ndarray:
    return (theta + np.pi) % (2 * np.pi) - np.pi


def _cost(theta: np.ndarray, omega: np.ndarray, u: float) -> np.ndarray:
    return _wrap(theta) ** 2 + 0.1 * omega**2 + 0.001 * u**2


class GridPolicy:
    """argmin over the levels of cost + V_{t+1}, V on a (theta, omega) grid, bilinear."""

    def __init__(self, n_theta: int = 361, n_omega: int = 241) -> None:
        self.thetas = np.linspace(-np.pi, np.pi, n_theta, endpoint=False)
        self.omegas = np.linspace(-MAX_SPEED, MAX_SPEED, n_omega)
        th, om = np.meshgrid(self.thetas, self.omegas, indexing="ij")
        self.values = [np.zeros_like(th)]  # V_T = 0; built backwards to V_0
        for _ in range(STEPS):
            q = np.stack([self._q(th, om, u, self.values[-1]) for u in LEVELS])
            self.values.append(q.min(axis=0))
        self.values.reverse()

    def _interp(self, v: np.ndarray, theta: np.ndarray, omega: np.ndarray) -> np.ndarray:
        d_th = self.thetas[1] - self.thetas[0]
        x = (_wrap(theta) + np.pi) / d_th
        i0 = np.floor(x).astype(int) % len(self.thetas)
        i1, fx = (i0 + 1) % len(self.thetas), x - np.floor(x)
        y = (np.clip(omega, -MAX_SPEED, MAX_SPEED) + MAX_SPEED) / (self.omegas[1] - self.omegas[0])
        j0 = np.clip(np.floor(y).astype(int), 0, len(self.omegas) - 2)
        fy = y - j0
        return (
            v[i0, j0] * (1 - fx) * (1 - fy)
            + v[i1, j0] * fx * (1 - fy)
            + v[i0, j0 + 1] * (1 - fx) * fy
            + v[i1, j0 + 1] * fx * fy
        )

    def _q(self, theta, omega, u: float, v_next: np.ndarray) -> np.ndarray:
        return _cost(theta, omega, u) + self._interp(v_next, *_dynamics(theta, omega, u))

    def __call__(self, obs: np.ndarray, t: int) -> int:
        theta, omega = np.arctan2(obs[1], obs[0]), obs[2]
        q = [self._q(np.array(theta), np.array(omega), u, self.values[t + 1]) for u in LEVELS]
        return int(np.argmin(q))


def play(act, starts: list[int]) -> np.ndarray:
    env = TaskEnv("Pendulum-v1")
    returns = []
    for seed in starts:
        s, total = env.reset(seed=seed), 0.0
        for t in range(STEPS):
            s, r, terminated, truncated = env.step(act(s, t))
            total += r
            if terminated or truncated:
                break
        returns.append(total)
    return np.array(returns)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--runs", type=int, default=10, help="bench seeds whose starts to use")
    args = parser.parse_args()
    optimum = GridPolicy()
    bench_starts = [s for run in range(args.runs) for s in eval_seeds(run, 3)]
    random_starts = list(range(100))
    print("| policy (5 torque levels) | bench evaluation starts | 100 random starts |")
    print("|---|---|---|")
    for name, act in (
        ("dynamic programming (near-optimal)", optimum),
        ("closed-form expert (the teacher's)", lambda s, t: pendulum_expert(s)),
        ("zero torque", lambda s, t: 2),
    ):
        a, b = play(act, bench_starts), play(act, random_starts)
        print(f"| {name} | {a.mean():.1f} ± {a.std():.1f} | {b.mean():.1f} ± {b.std():.1f} |")


if __name__ == "__main__":
    main()
