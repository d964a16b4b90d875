"""Every learning setting is defined once (a dataclass field with its default and why) and
read the same way by the learner, its YAML and `bench`; taspl_core's folders import only
the folders below them."""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

from taspl_core.method.learner_session import LearnerSettings
from taspl_core.method.settings import AgentConfig, NetConfig, flat_settings, from_flat
from taspl_core.nodes.node_main import print_help
from taspl_core.robot.step_gate import ControllerSettings

PACKAGE = Path(__file__).parents[2] / "ros2_ws/src/taspl_core/taspl_core"
LAYERS = ["method", "envs", "algorithms", "bench", "robot", "bags", "graph", "nodes"]
"""Bottom to top: a folder may import its own and those before it (robot and bags need
only method; graph and nodes anything below)."""
ALLOWED = {
    "method": {"method"},
    "envs": {"method", "envs"},
    "algorithms": {"method", "envs", "algorithms"},
    "bench": {"method", "envs", "algorithms", "bench"},
    "robot": {"method", "robot"},
    "bags": {"method", "bags"},
    "graph": {"method", "envs", "algorithms", "robot", "bags", "graph"},
    "nodes": set(LAYERS),
}


@pytest.mark.parametrize("cfg", [AgentConfig(), LearnerSettings(), ControllerSettings()])
def test_every_setting_says_why(cfg) -> None:
    for name, _, why in flat_settings(cfg):
        assert why.strip(), f"{type(cfg).__name__}.{name} has no why"


def test_flat_names_are_the_learners_parameters_and_read_back() -> None:
    names = {name for name, _, _ in flat_settings(AgentConfig())}
    assert {"policy_lr", "policy_layers", "fdm_batch", "t_update", "explore_steps"} <= names
    cfg = from_flat(AgentConfig(), {"policy_lr": 0.01, "fdm_layers": [8, 8], "unknown": 1})
    assert cfg.policy == NetConfig((32, 32), 0.01, 32)
    assert cfg.fdm.layers == (8, 8) and isinstance(cfg.fdm.layers, tuple)
    assert from_flat(AgentConfig(), dict(flat_settings_values(AgentConfig()))) == AgentConfig()


def flat_settings_values(cfg) -> list[tuple[str, object]]:
    return [(name, value) for name, value, _ in flat_settings(cfg)]


def test_help_lists_every_parameter_with_its_default(capsys) -> None:
    print_help("learner", "learner: doc", (LearnerSettings(), AgentConfig()))
    out = capsys.readouterr().out
    for name, default, _ in flat_settings(AgentConfig()):
        assert f"  {name} = {default!r}" in out
    assert "  teacher_timeout = 0.5" in out


def _imported_folders(path: Path) -> set[str]:
    folders = set()
    for node in ast.walk(ast.parse(path.read_text())):
        names = []
        if isinstance(node, ast.ImportFrom) and node.module:
            names = [node.module]
        elif isinstance(node, ast.Import):
            names = [a.name for a in node.names]
        for name in names:
            parts = name.split(".")
            if parts[0] == "taspl_core" and len(parts) > 1:
                folders.add(parts[1])
    return folders


@pytest.mark.parametrize("folder", LAYERS)
def test_a_folder_imports_only_those_below_it(folder: str) -> None:
    for path in sorted((PACKAGE / folder).glob("*.py")):
        extra = _imported_folders(path) - ALLOWED[folder]
        assert not extra, f"{path.relative_to(PACKAGE)} imports taspl_core.{sorted(extra)}"


def test_no_flat_module_is_left_and_no_two_modules_share_a_name() -> None:
    assert sorted(p.name for p in PACKAGE.glob("*.py")) == ["__init__.py"]
    names = [p.stem for p in PACKAGE.rglob("*.py") if p.stem != "__init__"]
    assert len(names) == len(set(names)), sorted(n for n in names if names.count(n) > 1)
