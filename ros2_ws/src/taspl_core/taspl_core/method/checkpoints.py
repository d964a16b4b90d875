"""Saving and loading pi_o, f and pi_s separately, weights only, with the metadata to check them.

A checkpoint is a plain dict of tensors, numbers and strings, read back with
`torch.load(weights_only=True)`, so loading never runs pickled code. The
metadata (format, kind, dimensions, layer sizes, scales, task name) rebuilds
the model and refuses one that does not fit the task at hand, and every tensor
must be finite. Any refusal is one `CheckpointError` line naming the file.

Saves never write over an earlier file: `save_version` writes
policy-0003.pt and points the link policy.pt at it, so the checkpoint a learner
loaded stays as it was, and non-finite models are never written.
"""

from __future__ import annotations

import pickle
import re
from pathlib import Path

import torch

from taspl_core.method.models import FdmEnsemble, ForwardModel, StateActionPolicy, TaskPolicy

FORMAT = 1
Model = TaskPolicy | ForwardModel | FdmEnsemble | StateActionPolicy


def model_meta(model: Model) -> dict:
    """What a checkpoint of `model` records of its kind and shape (`check_fits` reads it)."""
    if isinstance(model, TaskPolicy):
        return {"kind": "policy", "obs_dim": model.obs_dim, "hidden": list(model.hidden)}
    if isinstance(model, ForwardModel | FdmEnsemble):
        members = model.num_members if isinstance(model, FdmEnsemble) else 1
        return {
            "kind": "fdm",
            "state_dim": model.state_dim,
            "num_actions": model.num_actions,
            "action_dim": model.action_dim,
            "hidden": list(model.hidden),
            "members": members,
        }
    return {
        "kind": "state_action_policy",
        "state_dim": model.state_dim,
        "num_actions": model.num_actions,
        "hidden": list(model.hidden),
    }


DEFAULT_META = {"members": 1}
"""What a checkpoint written before a field existed holds (a single f had no `members`)."""


def _whole_at_least_one(value: object) -> bool:
    return isinstance(value, int) and not isinstance(value, bool) and value >= 1


class CheckpointError(ValueError):
    """A checkpoint refused (on load or save); the message is one line naming the file."""


def _non_finite(state: dict) -> str:
    """The first tensor of `state` holding NaN or inf ('' if none)."""
    for key, value in state.items():
        if torch.is_tensor(value) and value.is_floating_point() and not value.isfinite().all():
            return key
    return ""


def check_finite(path: str | Path, model: Model) -> None:
    """CheckpointError if `model` (to be saved at `path`) holds NaN or inf."""
    if bad := _non_finite(model.state_dict()):
        raise CheckpointError(f"{path}: not saved, {bad} holds non-finite values")


def save(path: str | Path, model: Model, task: str = "", state_names: tuple[str, ...] = ()) -> None:
    """Write `model` with what is needed to rebuild and check it; a non-finite model is
    refused before anything is written, and a failed write (a full disk) is one
    CheckpointError line with nothing left behind."""
    check_finite(path, model)
    meta = model_meta(model) | {"format": FORMAT, "task": task, "state_names": list(state_names)}
    Path(path).parent.mkdir(parents=True, exist_ok=True)
    try:
        torch.save({"meta": meta, "state_dict": model.state_dict()}, path)
    except (OSError, RuntimeError) as exc:  # torch reports ENOSPC as a RuntimeError
        Path(path).unlink(missing_ok=True)
        reason = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
        raise CheckpointError(f"{path}: not saved ({reason})") from None


_VERSIONED = re.compile(r"-(\d{4,})$")


def newest_version(directory: Path) -> int:
    """The highest version number of any <stem>-NNNN.pt in `directory` (0 if none)."""
    found = [_VERSIONED.search(p.stem) for p in Path(directory).glob("*-*.pt")]
    return max((int(m.group(1)) for m in found if m), default=0)


def claim_version(directory: Path, names: tuple[str, ...]) -> int:
    """A version number for a new run's saves in `directory`, above every file there: plain
    files among `names` (copied in, or an older layout) first become a version of their
    own, so numbers follow time and the links name the newest."""
    directory = Path(directory)
    plain = [
        directory / n
        for n in names
        if (directory / n).is_file() and not (directory / n).is_symlink()
    ]
    if plain:
        kept = newest_version(directory) + 1
        for path in plain:
            path.rename(directory / f"{path.stem}-{kept:04d}{path.suffix}")
    return newest_version(directory) + 1


def save_version(
    directory: Path, name: str, version: int, model: Model, task: str, state_names: tuple[str, ...]
) -> Path:
    """Save `model` as <stem>-<version>.pt in `directory` (written, then renamed) and point
    the link `name` at it; returns the link. A plain file at `name` (copied in, or from
    an older layout) is first kept under a version number of its own."""
    directory = Path(directory)
    link = directory / name
    target = directory / f"{link.stem}-{version:04d}{link.suffix}"
    if link.is_file() and not link.is_symlink():
        kept = max(newest_version(directory), version) + 1
        link.rename(directory / f"{link.stem}-{kept:04d}{link.suffix}")
    tmp = target.with_suffix(".tmp")
    save(tmp, model, task, state_names)
    tmp.replace(target)
    tmp_link = link.with_suffix(".link")
    tmp_link.unlink(missing_ok=True)
    tmp_link.symlink_to(target.name)
    tmp_link.replace(link)
    return link


def _read(path: Path) -> dict:
    try:
        blob = torch.load(path, weights_only=True, map_location="cpu")
    except FileNotFoundError:
        raise CheckpointError(f"{path}: no such checkpoint") from None
    except pickle.UnpicklingError as exc:
        if "Unsupported global" in str(exc):  # torch's refusal of code, minus its advice
            raise CheckpointError(f"{path}: holds pickled Python objects; refused") from None
        raise CheckpointError(f"{path}: unreadable, truncated or not a checkpoint") from None
    except Exception as exc:  # torch raises RuntimeError, OSError or EOFError on damage
        reason = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
        raise CheckpointError(
            f"{path}: unreadable, truncated or not a checkpoint ({reason})"
        ) from None
    if not isinstance(blob, dict) or not isinstance(blob.get("meta"), dict):
        raise CheckpointError(f"{path}: not a taspl_core checkpoint")
    if not isinstance(blob.get("state_dict"), dict):
        raise CheckpointError(f"{path}: not a taspl_core checkpoint")
    return blob


def check_fits(source: str | Path, meta: dict, task: str | None = None, **expected: int) -> None:
    """CheckpointError, naming `source`, where the model `meta` describes (a file's, or a
    model's own: `model_meta`) does not fit: every keyword in `expected` (e.g. obs_dim=4,
    members=5), the shapes first, as they say what the model is; then `task` (None: not
    checked) and the number of members of an f."""
    for key, value in expected.items():
        found = meta.get(key, DEFAULT_META.get(key))
        if key != "members" and found != value:
            raise CheckpointError(f"{source}: {key} is {found}, this task needs {value}")
    if task is not None and meta.get("task") != task:
        raise CheckpointError(f"{source}: trained for task {meta.get('task')!r}, not {task!r}")
    if meta.get("kind") == "fdm":
        found = meta.get("members", DEFAULT_META["members"])
        if not _whole_at_least_one(found):
            raise CheckpointError(f"{source}: an f of {found} members; refused")
        if "members" in expected and found != expected["members"]:
            raise CheckpointError(
                f"{source}: an f of {found} member(s), the agent is set for"
                f" fdm_ensemble={expected['members']} (set fdm_ensemble={found} to use this f)"
            )


def load(path: str | Path, kind: str, task: str, **expected: int) -> tuple[Model, dict]:
    """Rebuild a `kind` model ('policy', 'fdm', 'state_action_policy') of `task` from `path`.

    The file's format, kind and task, every keyword in `expected` (e.g. obs_dim=4,
    num_actions=2) and the finiteness of every tensor are required, or a
    CheckpointError names the file and what is wrong.
    """
    blob = _read(Path(path))
    meta, state = blob["meta"], blob["state_dict"]
    if meta.get("format") != FORMAT:
        raise CheckpointError(f"{path}: checkpoint format {meta.get('format')}, expected {FORMAT}")
    if meta.get("kind") != kind:
        raise CheckpointError(f"{path}: holds a {meta.get('kind')!r} model, expected {kind!r}")
    check_fits(path, meta, task, **expected)
    if bad := _non_finite(state):
        raise CheckpointError(f"{path}: {bad} holds non-finite values; refused")
    model: Model
    try:
        if kind == "policy":
            model = TaskPolicy(
                meta["obs_dim"], meta["hidden"], state["obs_scale"].tolist(), state["e_o"].tolist()
            )
        elif kind == "fdm":
            members = [
                ForwardModel(
                    meta["state_dim"],
                    meta["num_actions"],
                    meta["hidden"],
                    state["state_scale"].tolist(),
                    state["delta_scale"].tolist(),
                    action_dim=meta["action_dim"],
                )
                for _ in range(int(meta.get("members", 1)))
            ]
            model = members[0] if len(members) == 1 else FdmEnsemble(members)
        else:
            model = StateActionPolicy(
                meta["state_dim"],
                meta["num_actions"],
                meta["hidden"],
                state["state_scale"].tolist(),
            )
        model.load_state_dict(state)
    except (KeyError, RuntimeError, TypeError) as exc:  # metadata and weights disagree
        reason = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
        raise CheckpointError(f"{path}: weights do not fit the model ({reason})") from None
    return model, meta
