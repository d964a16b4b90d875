"""scripts/teach_offline.py: the graph's phases in one process, reuse included."""

from __future__ import annotations

import argparse
import importlib.util
import sys
from pathlib import Path

import numpy as np
import pytest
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

    def reused(load: str, episodes: int):
        args = argparse.Namespace(
            task="object_pulling", reuse="long_string", reuse_episodes=episodes, reuse_load=load
        )
        return offline.reuse(taught, args, short)

    # what each choice starts f from: its own fresh weights, or the taught f
    assert not _same(reused("policy", 0).agent.fdm, taught.agent.fdm)
    assert _same(reused("both", 0).agent.fdm, taught.agent.fdm)
    for load in ("policy", "both"):
        run = reused(load, 1)
        assert run.env.variant == "long_string" and run.agent.mode == "execute"
        assert _same(run.agent.policy, taught.agent.policy)  # pi_o frozen while f relearns
        assert not _same(run.agent.fdm, taught.agent.fdm)  # f relearned in the long string
        result = run.run_episode("execute")
        assert result.corrections == 0 and np.isfinite(result.metric)


def test_an_unknown_reuse_variant_is_one_line_before_any_teaching(capsys) -> None:
    with pytest.raises(SystemExit) as stop:
        _script().main(["--task", "object_pulling", "--reuse", "bogus", "--seeds", "0"])
    assert stop.value.code == 2
    err = capsys.readouterr().err
    assert "no variant 'bogus'" in err and "Traceback" not in err


def test_an_episode_keeps_the_path_its_metric_judges_and_the_paths_are_drawn(
    tmp_path: Path,
) -> None:
    from taspl_sim.tasks.object_pulling import REFERENCE, hausdorff

    offline = _script()
    run = offline.OfflineTeaching(
        "object_pulling", 0, {"explore_steps": 40, "explore_fit_updates": 20}
    )
    run.start_evaluation()
    result = run.run_episode("execute")
    assert result.path.shape == result.tool.shape == (result.steps + 1, 2)
    assert hausdorff(result.path, REFERENCE.points) == pytest.approx(result.metric)
    # the string is at most its length from the puck: the tool's x, y are the tool's
    assert np.all(np.linalg.norm(result.tool - result.path, axis=1) < 0.5)
    assert np.ptp(result.tool, axis=0).max() > 0.0  # the tool moved
    png = offline.draw_paths("object_pulling", 0, {"executed": result}, tmp_path / "figs")
    assert png == tmp_path / "figs" / "paths_seed0.png"
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_paths_of_another_task_are_one_line(capsys) -> None:
    with pytest.raises(SystemExit) as stop:
        _script().main(["--task", "car_balance", "--paths", "/tmp/x", "--seeds", "0"])
    assert stop.value.code == 2
    assert "--paths draws the puck's paths" in capsys.readouterr().err
