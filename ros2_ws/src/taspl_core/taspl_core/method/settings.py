"""The agent's learning settings: each defined once, with its default and why.

`AgentConfig` is what the one PILOTING agent learns with. The learner node
declares its ROS parameters from these fields (`flat_settings`, nested
NetConfigs flattened as `policy_lr`, `fdm_layers`, ...), its YAML files hold
only what a task changes, and `bench` reads the same fields through its
per-task `EnvDefaults` (which extends this class with run lengths and targets).
"""

from __future__ import annotations

import copy
import math
from collections.abc import Iterator, Mapping
from dataclasses import dataclass, field, fields, is_dataclass, replace
from typing import Any, TypeVar

T = TypeVar("T")


def setting(default: Any, why: str) -> Any:
    """A dataclass field with its default and the one line that says why."""
    if isinstance(default, list | dict | set) or is_dataclass(default):
        return field(default_factory=lambda: copy.deepcopy(default), metadata={"why": why})
    return field(default=default, metadata={"why": why})


@dataclass(frozen=True)
class NetConfig:
    """One MLP and how it is trained (thesis Table 5-1: layer sizes, learning rate, batch)."""

    layers: tuple[int, ...] = setting((32, 32), "hidden layer sizes")
    lr: float = setting(0.005, "Adam learning rate")
    batch: int = setting(32, "samples per gradient step")


@dataclass(frozen=True, kw_only=True)
class AgentConfig:
    """How the PILOTING agent learns pi_o and f (thesis App. B Alg. 1, Table 5-1)."""

    policy: NetConfig = setting(NetConfig((32, 32), 0.005, 32), "pi_o: o -> o_des")
    fdm: NetConfig = setting(NetConfig((32, 32), 0.0025, 32), "f: (s, a) -> s'")
    t_update: int = setting(10, "T: steps between the batch updates of pi_o and of f")
    policy_batch_updates: int = setting(5, "pi_o gradient steps on D every T steps")
    fdm_online_updates: int = setting(
        3, "f gradient steps on E every T steps while acting (Alg. 1 line 20)"
    )
    online_fdm_in_teach: bool = setting(True, "f keeps learning from what happens while taught")
    explore_steps: int = setting(500, "N_e: random-policy steps that seed f (offline strategies)")
    explore_fit_updates: int = setting(
        1000, "f gradient steps on the N_e samples when exploring ends (32-64 passes)"
    )
    teach_fit_updates: int = setting(
        0,
        "f gradient steps on E when teaching ends (teach -> execute; 0: none): f fitted to all "
        "that teaching showed it, the taught pi_o's own states among them",
    )
    null_target: str = setting(
        "state",
        "the IIDM's target of the unobserved dims: 'state' the task's n(s) (thesis); 'steer' "
        "its n(s, o_des), what o_des needs of them (the puck: the string turned towards it)",
    )
    iidm: str = setting(
        "discrete",
        "the IIDM's search: 'discrete' scores each action of the task's set (thesis); 'cem' "
        "searches its continuous action box by the cross-entropy method (method/iidm)",
    )
    cem_samples: int = setting(64, "CEM: candidate actions a round, scored in one pass of f")
    cem_elites: int = setting(8, "CEM: the best candidates a round, to which the next is fitted")
    cem_iterations: int = setting(
        3, "CEM: rounds a decision; the first starts from the last decision"
    )
    cem_std: float = setting(
        0.5, "CEM: the first round's spread about the last decision, in half-widths of the box"
    )
    iidm_weights: tuple[float, ...] = setting(
        (),
        "the IIDM's w, one weight per state dim; empty: the task's own (TaskSpec.weights, "
        "the thesis's), which the expert and the oracle keep",
    )
    iidm_feasible: bool = setting(
        False,
        "the discrete IIDM leaves out the actions the task says the robot cannot carry out "
        "from s (TaskSpec.feasible: the puck's tool step cut short by the workspace), whose "
        "outcome f predicts as if they were not",
    )
    iidm_horizon: int = setting(
        1, "control periods the IIDM holds each action through f before it scores the outcome"
    )
    fdm_ensemble: int = setting(
        1, "forward models in f (own weights and batches each); the IIDM uses their mean"
    )
    uncertainty_penalty: float = setting(
        0.0, "IIDM cost per unit of the ensemble's weighted spread: avoid what f does not know"
    )
    disagreement_bonus: float = setting(
        0.0,
        "in relearn_dynamics, IIDM cost minus this per unit of the spread: seek what f does "
        "not know yet while it relearns",
    )
    reset_dynamics_on_relearn: bool = setting(
        True,
        "relearn_dynamics (asked for or detected) starts f afresh, from N_e random steps as "
        "bench's reuse does: an f of the old world misleads the IIDM (the car's push)",
    )
    taut_from_data: bool = setting(
        False,
        "once f relearns, the IIDM aims the task's taut dims (the puck's string) at least as "
        "far as the largest value seen, taut_probe past it while f relearns: a longer string "
        "is found unannounced",
    )
    taut_probe: float = setting(
        0.015, "how far past the largest seen a taut dim aims while f relearns (m: one long step)"
    )
    taut_probe_still: int = setting(
        0,
        "in execute, after this many ticks of a still puck (the task's observed dims) the IIDM "
        "aims the taut dims taut_probe past the largest seen (0: off): a "
        "string lengthened under a tool held at the old reach hangs slack, and only a pull "
        "past that reach shows it",
    )
    detect_dynamics_change: bool = setting(
        True,
        "in execute, watch f's one-step error and relearn f unasked when it rises, pi_o kept "
        "(method/change_detection); teach has its teacher and f learns there anyway",
    )
    change_warmup: int = setting(
        200, "execute ticks whose f error is the baseline the detector compares with"
    )
    change_drift: float = setting(
        0.5, "the smallest rise of f's log error the detector reports, in baseline sds"
    )
    change_threshold: float = setting(
        20.0, "CUSUM evidence for a change: higher, fewer false alarms and a later detection"
    )
    change_clip: float = setting(
        3.0,
        "a tick's evidence is capped at this many baseline sds: one wild tick (a lost marker) "
        "is not a change, a run of them is",
    )
    change_per_dim: bool = setting(
        False,
        "the detector weighs each dim's error by its own size in the baseline, not by its "
        "step: a rise on a dim f predicts closely is not drowned by one it predicts loosely",
    )
    change_taut_margin: float = setting(
        0.0,
        "in execute, a task's taut dim (the puck's d) held this far past the largest of the "
        "detector's warm-up is a change at once (its units, m; 0: off): a string cannot be "
        "longer than it is, so a tool seen further from the puck shows one that is",
    )
    stall_escape: float = setting(
        0.0,
        "after a tick on which no state dim moved more than this many of its steps, the "
        "discrete IIDM does not repeat that action from there (0: off): it would stall for good",
    )
    change_still: float = setting(
        0.0,
        "the detector skips ticks where no state dim moved more than this many of its steps "
        "(0: none skipped): a stalled robot's ticks repeat one observation, not new evidence",
    )
    settle_window: int = setting(
        100, "relearning ticks per window; f has settled when a window's error stops falling"
    )
    settle_tolerance: float = setting(
        0.05, "how much (log error) a window must beat the last by for f to keep relearning"
    )
    buffer_demo: int = setting(4000, "capacity of D, the corrected pairs (o, o_hat)")
    buffer_experience: int = setting(20000, "capacity of E, the transitions (s, a, s')")

    @property
    def continuous_actions(self) -> bool:
        """Whether the agent acts in a continuous action box (the CEM IIDM searches it)."""
        return self.iidm == "cem"


def flat_settings(cfg: object, prefix: str = "") -> Iterator[tuple[str, Any, str]]:
    """(name, value, why) of every field, nested dataclasses as `<field>_<subfield>`;
    tuples as lists, as ROS parameters and YAML hold them."""
    for f in fields(cfg):
        value = getattr(cfg, f.name)
        name = prefix + f.name
        if is_dataclass(value):
            for sub, v, why in flat_settings(value, name + "_"):
                yield sub, v, f"{f.metadata.get('why', '')}: {why}"
        else:
            yield (
                name,
                list(value) if isinstance(value, tuple) else value,
                f.metadata.get("why", ""),
            )


def from_flat(cfg: T, params: Mapping[str, Any], prefix: str = "") -> T:
    """`cfg` with the flat `params` that name its fields; other keys are ignored."""
    changes = {}
    for f in fields(cfg):
        current = getattr(cfg, f.name)
        name = prefix + f.name
        if is_dataclass(current):
            changes[f.name] = from_flat(current, params, name + "_")
        elif name in params:
            changes[f.name] = as_type_of(current, params[name], name)
    return replace(cfg, **changes)


def as_type_of(current: Any, value: Any, name: str) -> Any:
    """`value` as the type of the default `current` (a YAML 5 for a float, [64.0] for int
    layers, `64` for (64,)); a ValueError in one line names the setting otherwise."""
    if value is None:  # rclpy's reading of `:=[]`
        raise ValueError(f"{name} has no value")
    if isinstance(current, tuple | list):
        # no element to take the type from: numbers, as every list setting holds
        kind = type(current[0]) if current else float
        values = value if isinstance(value, list | tuple) else [value]
        return type(current)(as_type_of(kind(), v, name) for v in values)
    if isinstance(value, list | tuple):
        raise ValueError(f"{name} is one value, not {value!r}")
    if isinstance(current, bool):
        if not isinstance(value, bool):
            raise ValueError(f"{name} is true or false, not {value!r}")
        return value
    if isinstance(current, int | float) and (isinstance(value, bool) or not _is_number(value)):
        raise ValueError(f"{name} is a number, not {value!r}")
    if isinstance(current, int) and not (math.isfinite(float(value)) and float(value).is_integer()):
        raise ValueError(f"{name} is a whole number, not {value!r}")
    if isinstance(current, int):
        return int(float(value))
    return type(current)(value)


def _is_number(value: Any) -> bool:
    try:
        float(value)
    except (TypeError, ValueError):
        return False
    return True


def setting_names(*defaults: object) -> set[str]:
    """The flat names of the settings of `defaults` (the parameters a node declares)."""
    return {name for cfg in defaults for name, _, _ in flat_settings(cfg)}
