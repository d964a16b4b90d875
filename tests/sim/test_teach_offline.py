"""scripts/teach_offline.py: the graph's phases in one process, reuse included."""

from __future__ import annotations

import argparse
import importlib.util
import sys
from pathlib import Path

import numpy as np
import torch

SCRIPT = Path(__file__).resolve().parents[2] / "scripts" / "teach_offline.py"


def _script():
    spec = importlib.util.spec_from_file_location("teach_offline", SCRIPT)
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module  # its dataclasses look their module up
    spec.loader.exec_module(module)
    return module


def _same(a: torch.nn.Module, b: torch.nn.Module) -> bool:
    pairs = zip(a.state_dict().values(), b.state_dict().values(), strict=True)
    return all(torch.equal(x, y) for x, y in pairs)


def test_the_reuse_phase_takes_the_taught_policy_and_a_fresh_or_the_taught_f() -> None:
    offline = _script()
    short = {"explore_steps": 40, "explore_fit_updates": 20}
    taught = offline.OfflineTeaching("object_pulling", 0, short)
    assert taught.run_episode("teach").corrections > 0
    taught.start_evaluation()
    for load in ("policy", "both"):
        args = argparse.Namespace(
            task="object_pulling", reuse="long_string", reuse_episodes=1, reuse_load=load
        )
        reused = offline.reuse(taught, args, short)
        assert reused.env.variant == "long_string" and reused.agent.mode == "execute"
        assert _same(reused.agent.policy, taught.agent.policy)  # pi_o frozen while f relearns
        # f relearned in the long string: from its own fresh weights, or from the taught f
        assert not _same(reused.agent.fdm, taught.agent.fdm)
        result = reused.run_episode("execute")
        assert result.corrections == 0 and np.isfinite(result.metric)
