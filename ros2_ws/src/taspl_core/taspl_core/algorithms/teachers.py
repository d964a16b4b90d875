"""Teachers: the closed-form experts (ZhiqingXiao/OpenAIGymSolution) and a simulated
state-space teacher built on them.

The simulated teacher stands in for the person of thesis §5-4. At step t it sees
the state s_t and the action a the agent is about to take, and it knows what the
expert would do and what each action does. The motion it wants is the next
observation the expert's action gives *in the original task*; the best the
agent can do *in the current environment* is the action b whose next
observation comes closest to that (in units of the dead band; in the original
task b is the expert's action). It then answers, per observed dim,

    h_i = sign(o_i(b) - o_i(a))   if |o_i(b) - o_i(a)| > band_i
    h_i = 0                       otherwise,

where o(x) is the next observation action x gives in the current environment,
but only with probability p0 * exp(-beta * t) (BD-COACH's decaying attention);
otherwise, or when every h_i is 0 (the agent already does its best), it stays
silent. band_i is the task's dead band (`GymTask.dead_band`, about a quarter of
what one action changes) times `TeacherConfig.dead_band`. Like a person, it
asks for the direction of the motion it wants, not for a magnitude the changed
system cannot produce. TIPS and TaSPL get the same teacher, since it looks only
at the state and the proposed action.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from taspl_core.envs.gym_tasks import TaskEnv
from taspl_core.envs.run_config import TeacherConfig
from taspl_core.method.dynamics import uniform_action
from taspl_core.method.task_spec import TaskSpec

Expert = Callable[[np.ndarray], int | np.ndarray]
StepModel = Callable[[np.ndarray, int | np.ndarray], np.ndarray]


def cartpole_expert(s: np.ndarray) -> int:
    """Push right iff 3 theta + theta_dot > 0 (500 on CartPole-v1)."""
    return int(3.0 * s[2] + s[3] > 0.0)


def mountaincar_expert(s: np.ndarray) -> int:
    position, velocity = s
    lb = min(-0.09 * (position + 0.25) ** 2 + 0.03, 0.3 * (position + 0.9) ** 4 - 0.008)
    ub = -0.07 * (position + 0.38) ** 2 + 0.07
    return 2 if lb < velocity < ub else 0


def pendulum_expert(s: np.ndarray) -> int:
    """Bang-bang swing-up; returns the index of the +max (4) or -max (0) torque level."""
    x, y, w = s
    flip = y < 0.0
    if flip:
        y, w = -y, -w
    theta = np.arcsin(np.clip(y, -1.0, 1.0))
    if x < 0.0:
        theta = np.pi - theta
    push = theta < -0.3 * w or 0.03 * (w - 2.5) ** 2 + 1.0 < theta < 0.15 * (w + 3.0) ** 2 + 2.0
    positive = push != flip
    return 4 if positive else 0


def acrobot_expert(s: np.ndarray) -> int:
    x0, y0, x1, y1, _, w1 = s
    if w1 < -0.3:
        return 0
    if w1 > 0.3:
        return 2
    return 0 if y1 + x0 * y1 + x1 * y0 > 0.0 else 2


def _lander_forces(s: np.ndarray) -> tuple[float, float]:
    """The lander's wanted upward force fy and turning force ft."""
    x, y, vx, vy, angle, w, leg_l, leg_r = s
    if leg_l or leg_r:
        return -10.0 * vy - 1.0, 0.0
    fy = 5.5 * abs(x) - 10.0 * y - 10.0 * vy - 1.0
    return fy, -np.clip(5.0 * x + 10.0 * vx, -4.0, 4.0) + 10.0 * angle + 20.0 * w


def lunarlander_expert(s: np.ndarray) -> int:
    fy, ft = _lander_forces(s)
    if abs(ft) <= 1.0 and fy <= 0.0:
        return 0
    if abs(ft) < fy:
        return 2
    return 1 if ft < 0.0 else 3


def lunarlander_continuous_expert(s: np.ndarray) -> np.ndarray:
    """The same forces as throttles of the continuous lander: main engine fy (it fires
    above 0), side engines ft (they fire beyond +-0.5)."""
    return np.clip(_lander_forces(s), -1.0, 1.0)


def _signed(expert: Expert, positive: int) -> Callable[[np.ndarray], np.ndarray]:
    """A bang-bang discrete expert as a continuous one: full action one way or the other."""
    return lambda s: np.array([1.0 if expert(s) == positive else -1.0])


EXPERTS: dict[str, Expert] = {
    "CartPole-v1": cartpole_expert,
    "MountainCar-v0": mountaincar_expert,
    "Pendulum-v1": pendulum_expert,
    "Acrobot-v1": acrobot_expert,
    "LunarLander-v3": lunarlander_expert,
}
CONTINUOUS_EXPERTS: dict[str, Callable[[np.ndarray], np.ndarray]] = {
    "Pendulum-v1": _signed(pendulum_expert, 4),
    "MountainCarContinuous-v0": _signed(mountaincar_expert, 2),
    "LunarLanderContinuous-v3": lunarlander_continuous_expert,
}
"""The experts of the tasks run with continuous actions, in [-1, 1] per action value."""


def expert_of(env: TaskEnv) -> Expert:
    """The expert acting in `env`: the closed-form one (for its actions, discrete or
    continuous), or the task's own (a robot task's)."""
    if env.task.make_expert is not None:
        return env.task.make_expert(env)
    return (CONTINUOUS_EXPERTS if env.spec.continuous else EXPERTS)[env.task.env_id]


class MeanEffectModel:
    """s' = s + mean change of s under a, estimated from random play.

    The teacher's picture of a task whose simulator cannot be stepped from a
    given state (LunarLander's Box2D world): "the main engine pushes up, the
    left engine turns right", as a person would know it. A continuous action is
    pictured by the bin of a `bins`-per-value grid over its box that it falls in: 4
    bins, whose edges -0.5, 0 and 0.5 are where the lander's engines switch on and off
    (`steps` random steps for a discrete set, more for a box's many bins).
    """

    def __init__(self, env: TaskEnv, steps: int = 3000, seed: int = 0, bins: int = 4):
        rng = np.random.default_rng(seed)
        self.spec, self.bins = env.spec, bins
        cells = bins**env.spec.action_dim if env.spec.continuous else env.spec.num_actions
        sums = np.zeros((cells, env.spec.state_dim))
        counts = np.zeros(cells)
        s = env.reset(seed=seed)
        # a box's bins: about 750 steps each, as the discrete lander's 4 actions get
        for _ in range(steps * cells // 4 if env.spec.continuous else steps):
            a = uniform_action(env.spec, rng)
            s2, _, terminated, truncated = env.step(a)
            cell = self._cell(a)
            sums[cell] += s2 - s
            counts[cell] += 1
            s = env.reset() if terminated or truncated else s2
        self.delta = sums / np.maximum(counts, 1)[:, None]

    def _cell(self, a: int | np.ndarray) -> int:
        if not self.spec.continuous:
            return int(a)
        index = np.clip(((np.asarray(a) + 1.0) / 2.0 * self.bins).astype(int), 0, self.bins - 1)
        return int(np.ravel_multi_index(index, (self.bins,) * self.spec.action_dim))

    def __call__(self, s: np.ndarray, a: int | np.ndarray) -> np.ndarray:
        return s + self.delta[self._cell(a)]


def step_model(env: TaskEnv) -> StepModel:
    """One step of `env` from any state: its true dynamics, or the mean-effect picture."""
    if env.task.has_true_dynamics:
        dyn = env.true_dynamics()
        return lambda s, a: dyn(s, np.array([a]))[0]
    return MeanEffectModel(env)


class StateSpaceTeacher:
    """The oracle of §5-4: corrections h in {-1, 0, +1} per observed dim (see module doc)."""

    def __init__(
        self,
        spec: TaskSpec,
        expert: Expert,
        desired: StepModel,
        actual: StepModel,
        dead_band: np.ndarray,
        cfg: TeacherConfig,
        rng: np.random.Generator,
    ):
        self.spec = spec
        self.expert = expert
        self.desired = desired
        self.actual = actual
        self.cfg = cfg
        self.rng = rng
        self.observed = np.asarray(spec.observed, dtype=int)
        self.band = cfg.dead_band * np.asarray(dead_band)[self.observed]
        self.t = 0
        self.corrections = 0
        self.choices: list = list(range(spec.num_actions))
        """The actions the teacher weighs: every discrete one, or a grid over the box (the
        experts' own full pushes, +-1, are on it)."""
        if spec.continuous:
            if cfg.action_grid < 2:
                raise ValueError(f"action_grid is 2 or more levels a value, not {cfg.action_grid}")
            levels = np.linspace(-1.0, 1.0, cfg.action_grid)
            grid = np.meshgrid(*[levels] * spec.action_dim, indexing="ij")
            self.choices = list(np.stack([g.ravel() for g in grid], axis=1))

    def wanted(self, s: np.ndarray) -> int | np.ndarray:
        """The action b the teacher wants at `s` (the expert's motion, as near as this env
        allows): playing it is the teacher's own policy, the most its pupil can learn."""
        best, _ = self._best(s)
        return self.choices[best]

    def _best(self, s: np.ndarray) -> tuple[int, np.ndarray]:
        """The index of b among the teacher's choices, and the next observation each choice
        gives in this env."""
        desired = self.desired(s, self.expert(s))[self.observed]
        outcomes = np.array([self.actual(s, a) for a in self.choices])[:, self.observed]
        return int(np.argmin((((outcomes - desired) / self.band) ** 2).sum(axis=1))), outcomes

    def probability(self) -> float:
        return self.cfg.p0 * float(np.exp(-self.cfg.beta * self.t))

    def __call__(self, s: np.ndarray, a_agent: int | np.ndarray) -> np.ndarray:
        """h for this step (all zeros when silent); advances the teacher's clock."""
        attentive = self.rng.random() < self.probability()
        self.t += 1
        h = np.zeros(self.observed.size, dtype=np.int8)
        if not attentive:
            return h
        best, outcomes = self._best(s)
        if self.spec.continuous:  # the agent's action is off the grid
            taken = self.actual(s, a_agent)[self.observed]
        else:
            taken = outcomes[a_agent]
        diff = outcomes[best] - taken
        h = (np.sign(diff) * (np.abs(diff) > self.band)).astype(np.int8)
        if h.any():
            self.corrections += 1
        return h


def make_teacher(
    env: TaskEnv, original: TaskEnv, cfg: TeacherConfig, rng: np.random.Generator
) -> Callable[[np.ndarray, int], np.ndarray]:
    """A teacher who wants the expert's motion of the `original` task, watching `env`
    (the task's own teacher where it brings one)."""
    if env.task.make_teacher is not None:
        return env.task.make_teacher(env, original, cfg, rng)
    band = np.asarray(env.task.dead_band)
    return StateSpaceTeacher(
        env.spec, expert_of(original), step_model(original), step_model(env), band, cfg, rng
    )
