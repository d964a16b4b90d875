"""Saving and loading pi_o, f and pi_s separately, weights only, with the metadata to check them.

A checkpoint is a plain dict of tensors, numbers and strings, read back with
`torch.load(weights_only=True)`, so loading never runs pickled code. The
metadata (kind, dimensions, layer sizes, scales, task name) rebuilds the model
and refuses one that does not fit the task at hand.
"""

from __future__ import annotations

from pathlib import Path

import torch

from taspl_core.method.models import ForwardModel, StateActionPolicy, TaskPolicy

FORMAT = 1
Model = TaskPolicy | ForwardModel | StateActionPolicy


def _meta(model: Model) -> dict:
    if isinstance(model, TaskPolicy):
        return {"kind": "policy", "obs_dim": model.obs_dim, "hidden": list(model.hidden)}
    if isinstance(model, ForwardModel):
        return {
            "kind": "fdm",
            "state_dim": model.state_dim,
            "num_actions": model.num_actions,
            "action_dim": model.action_dim,
            "hidden": list(model.hidden),
        }
    return {
        "kind": "state_action_policy",
        "state_dim": model.state_dim,
        "num_actions": model.num_actions,
        "hidden": list(model.hidden),
    }


def save(path: str | Path, model: Model, task: str = "", state_names: tuple[str, ...] = ()) -> None:
    """Write `model` with what is needed to rebuild and check it."""
    meta = _meta(model) | {"format": FORMAT, "task": task, "state_names": list(state_names)}
    Path(path).parent.mkdir(parents=True, exist_ok=True)
    torch.save({"meta": meta, "state_dict": model.state_dict()}, path)


def load(path: str | Path, kind: str, **expected: int) -> tuple[Model, dict]:
    """Rebuild a `kind` model ('policy', 'fdm', 'state_action_policy') from `path`.

    Every keyword in `expected` (e.g. obs_dim=4, num_actions=2) must match the
    checkpoint, or a ValueError says which dimension is wrong.
    """
    blob = torch.load(path, weights_only=True, map_location="cpu")
    if not isinstance(blob, dict) or "meta" not in blob or "state_dict" not in blob:
        raise ValueError(f"{path}: not a taspl_core checkpoint")
    meta, state = blob["meta"], blob["state_dict"]
    if meta.get("format") != FORMAT:
        raise ValueError(f"{path}: checkpoint format {meta.get('format')}, expected {FORMAT}")
    if meta["kind"] != kind:
        raise ValueError(f"{path}: holds a {meta['kind']!r} model, expected {kind!r}")
    for key, value in expected.items():
        if meta.get(key) != value:
            raise ValueError(f"{path}: {key} is {meta.get(key)}, this task needs {value}")
    model: Model
    if kind == "policy":
        model = TaskPolicy(
            meta["obs_dim"], meta["hidden"], state["obs_scale"].tolist(), state["e_o"].tolist()
        )
    elif kind == "fdm":
        model = ForwardModel(
            meta["state_dim"],
            meta["num_actions"],
            meta["hidden"],
            state["state_scale"].tolist(),
            state["delta_scale"].tolist(),
            action_dim=meta["action_dim"],
        )
    else:
        model = StateActionPolicy(
            meta["state_dim"], meta["num_actions"], meta["hidden"], state["state_scale"].tolist()
        )
    model.load_state_dict(state)
    return model, meta
