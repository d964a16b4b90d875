"""Hyper-parameters: one dataclass per concern, thesis Table 5-1 as the defaults.

Every default lives here once. `env_defaults(name)` returns the per-environment
values of Table 5-1 (network sizes, learning rates, batch sizes, N_e, T_update)
plus the run lengths and Table I targets this project uses for its benchmarks.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace


@dataclass(frozen=True)
class NetConfig:
    """One MLP and how it is trained (Table 5-1: layer sizes, learning rate, batch)."""

    layers: tuple[int, ...]
    lr: float
    batch: int


@dataclass(frozen=True)
class TeacherConfig:
    """The simulated state-space teacher (peers: BD-COACH p0 * exp(-beta t), dead band)."""

    p0: float = 0.8
    beta: float = 5e-4
    dead_band: float = 1.0
    """Larger, fewer corrections. For the classics' StateSpaceTeacher: a scale on the task's
    per-dim next-state band (GymTask.dead_band); for a task with its own teacher (the robot
    tasks' oracle): the oracle's band as a fraction of e_o."""


@dataclass(frozen=True)
class EnvDefaults:
    """Per-environment settings: Table 5-1 plus run lengths and Table I targets."""

    n_explore: int
    t_update: int
    fdm: NetConfig
    policy: NetConfig
    teach_steps: int
    reuse_steps: int
    eval_every: int = 50
    eval_episodes: int = 3
    target_return: float = 0.0
    variant_targets: dict[str, float] = field(default_factory=dict)
    fdm_init_updates: int = 1000
    """Gradient steps fitting f (or BCO's IDM) on the N_e random samples before acting; for the
    Gymnasium tasks 32-64 passes over them at the batch sizes of Table 5-1."""
    fdm_online_updates: int = 3
    """Gradient steps on E every T_update steps while acting (Alg. 5 line 7, Alg. 1 line 20)."""
    policy_batch_updates: int = 5
    demo_steps: int = 2000
    """Offline algorithms: steps of the noisy expert recorded as state-only demonstrations."""
    offline_updates: int = 3000
    """Offline algorithms: gradient steps fitting pi_o (or BCO's clone) on the demonstrations."""
    buffer_demo: int = 4000
    buffer_experience: int = 20000
    teacher: TeacherConfig = field(default_factory=TeacherConfig)

    def target(self, variant: str) -> float:
        """The Table I return for `variant` (the original's for a custom change)."""
        return self.variant_targets.get(variant, self.target_return)


_CLASSIC_POLICY = NetConfig((32, 32), 0.005, 64)
_FDM_32 = NetConfig((32, 32), 0.0025, 32)

ENV_DEFAULTS: dict[str, EnvDefaults] = {
    "CartPole-v1": EnvDefaults(
        n_explore=500,
        t_update=10,
        fdm=NetConfig((16, 16), 0.005, 16),
        policy=NetConfig((32, 32), 0.005, 32),
        teach_steps=1000,
        reuse_steps=500,
        target_return=500.0,
        variant_targets={
            "mph": 497.2,
            "mpd": 500.0,
            "mch": 495.8,
            "mcd": 493.0,
            "lh": 496.0,
            "ld": 476.9,
            "fh": 498.2,
            "fd": 500.0,
            "fn": 500.0,
        },
    ),
    "MountainCar-v0": EnvDefaults(
        n_explore=1000,
        t_update=10,
        fdm=NetConfig((16, 16), 0.0025, 32),
        policy=_CLASSIC_POLICY,
        teach_steps=2000,
        reuse_steps=1500,
        target_return=-124.26,
        variant_targets={"fn": -129.31},
    ),
    "Pendulum-v1": EnvDefaults(
        n_explore=500,
        t_update=10,
        fdm=_FDM_32,
        policy=_CLASSIC_POLICY,
        teach_steps=3000,
        reuse_steps=600,
        target_return=-86.63,
        variant_targets={
            "mph": -61.66,
            "mpd": -121.88,
            "fh": -149.86,
            "fd": -74.12,
            "fn": -85.78,
        },
    ),
    "Acrobot-v1": EnvDefaults(
        n_explore=500,
        t_update=10,
        fdm=_FDM_32,
        policy=NetConfig((128, 128), 0.005, 64),
        teach_steps=1500,
        reuse_steps=1000,
        target_return=-100.0,
    ),
    "LunarLander-v3": EnvDefaults(
        n_explore=5000,
        t_update=10,
        fdm=NetConfig((64, 64), 0.0025, 32),
        policy=NetConfig((128, 128), 0.005, 64),
        teach_steps=2000,
        reuse_steps=1000,
        # With 2 episodes per seed the 10-seed mean swung by about ±80 between evaluation
        # points, more than the 25 between Table I's targets (docs/benchmarks.md).
        eval_episodes=10,
        fdm_init_updates=10_000,  # N_e is 5000 here: 64 passes, as Pendulum's and Acrobot's 1000
        target_return=-164.9,
        variant_targets={
            "mh": -189.31,
            "md": -179.45,
            "sh": -168.21,
            "sd": -169.77,
            "sn": -164.32,
        },
    ),
}


def env_defaults(env: str, **overrides: object) -> EnvDefaults:
    """Table 5-1 defaults for `env` (or a registered task's own), with keyword overrides
    (e.g. teach_steps=300)."""
    defaults = ENV_DEFAULTS.get(env)
    if defaults is None:
        from taspl_core.gym_tasks import get_task  # it imports this module

        defaults = get_task(env).defaults
        if defaults is None:
            raise ValueError(f"environment {env!r} registers no EnvDefaults")
    return replace(defaults, **overrides)
