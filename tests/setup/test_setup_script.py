"""The set-up names the step that failed and never marks a failed set-up as done."""

from __future__ import annotations

import os
import subprocess
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
SETUP = ROOT / "scripts" / "setup.sh"


def _run(stage: str, tmp_path: Path, **env: str) -> subprocess.CompletedProcess:
    full_env = {
        **os.environ,
        "TASPL_VENV": str(tmp_path / "venv"),
        "TASPL_WS": str(tmp_path / "ws"),
        **env,
    }
    return subprocess.run(
        ["bash", str(SETUP), stage], env=full_env, capture_output=True, text=True, timeout=300
    )


def test_missing_python_names_the_step(tmp_path: Path) -> None:
    result = _run("venv", tmp_path, PYTHON=str(tmp_path / "no-such-python"))
    assert result.returncode == 1
    assert "setup FAILED at step 'check Python'" in result.stderr
    assert not (tmp_path / "venv" / ".setup-ok").exists()


def test_unreachable_registry_leaves_no_good_looking_venv(tmp_path: Path) -> None:
    # A stale marker from an earlier set-up must not survive a failed one.
    (tmp_path / "venv").mkdir()
    (tmp_path / "venv" / ".setup-ok").write_text("old\n")
    result = _run(
        "venv",
        tmp_path,
        PIP_INDEX_URL="http://127.0.0.1:9/simple",
        PIP_FIND_LINKS="",
        PIP_NO_INDEX="0",
        PIP_RETRIES="0",
        PIP_TIMEOUT="2",
        PIP_CONFIG_FILE=os.devnull,
    )
    assert result.returncode == 1, result.stdout + result.stderr
    assert "step 'install the pinned Python packages (requirements.txt)'" in result.stderr
    assert "network or proxy" in result.stderr
    assert not (tmp_path / "venv" / ".setup-ok").exists()


def test_missing_compiler_names_the_step(tmp_path: Path) -> None:
    bin_dir = tmp_path / "bin"
    bin_dir.mkdir()
    for tool in ("bash", "rm", "cmake", "dirname"):
        target = subprocess.run(["which", tool], capture_output=True, text=True).stdout.strip()
        if target:
            (bin_dir / tool).symlink_to(target)
    (tmp_path / "ws" / "install").mkdir(parents=True)
    (tmp_path / "ws" / "install" / ".build-ok").write_text("old\n")
    result = _run("build", tmp_path, PATH=str(bin_dir))
    assert result.returncode == 1
    assert "setup FAILED at step 'check the build tools'" in result.stderr
    assert "'c++' not found" in result.stderr
    assert not (tmp_path / "ws" / "install" / ".build-ok").exists()


@pytest.mark.parametrize("marker", [".venv/.setup-ok", "ros2_ws/install/.build-ok"])
def test_env_sh_refuses_an_unfinished_setup(tmp_path: Path, marker: str) -> None:
    fake = tmp_path / "checkout"
    (fake / "scripts").mkdir(parents=True)
    (fake / "env.sh").write_text((ROOT / "env.sh").read_text())
    other = {".venv/.setup-ok", "ros2_ws/install/.build-ok"} - {marker}
    for path in other:
        (fake / path).parent.mkdir(parents=True, exist_ok=True)
        (fake / path).write_text("ok\n")
    result = subprocess.run(
        ["bash", "-c", f"source {fake / 'env.sh'} && echo sourced"],
        capture_output=True,
        text=True,
    )
    assert result.returncode == 1
    assert "sourced" not in result.stdout
    assert "run 'make setup'" in result.stderr
