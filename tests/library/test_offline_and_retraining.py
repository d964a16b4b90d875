"""Offline TaSPL, BCO and modified TIPS / Alg. 8 through the bench runner (fixed seeds)."""

from __future__ import annotations

import pytest

from taspl_core.bench.runner import RunSpec, Variant, run


def _rows(algorithm: str, fdm: str, **overrides: int) -> dict[str, dict]:
    spec = RunSpec(algorithm, "CartPole-v1", fdm, 0, (Variant("fn"),), overrides).validate()
    return {r["variant"]: r for r in run(spec).rows}


@pytest.mark.learning
def test_offline_taspl_learns_from_state_only_demos_and_reuses_pi_o():
    rows = _rows("offline-taspl", "online", teach_steps=300, reuse_steps=300, eval_episodes=2)
    assert rows["original"]["final_return"] >= 475
    assert rows["fn"]["final_return"] >= 475
    assert rows["fn"]["reuse_corrections"] == 0 and rows["original"]["teach_corrections"] == 0


@pytest.mark.learning
def test_bco_clones_the_relabelled_demonstrations():
    rows = _rows("bco", "offline", teach_steps=100, reuse_steps=100, eval_episodes=2)
    assert rows["original"]["fdm"] == "idm"
    assert rows["original"]["final_return"] >= 475


@pytest.mark.learning
def test_alg8_retrains_the_state_action_policy_without_a_teacher():
    rows = _rows("modified-tips", "offline", teach_steps=800, reuse_steps=200, eval_episodes=2)
    assert rows["original"]["final_return"] >= 475
    assert int(rows["original"]["teach_corrections"]) > 0
    assert rows["fn"]["reuse_corrections"] == 0
    assert rows["fn"]["final_return"] >= 475
