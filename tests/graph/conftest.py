"""The demo's graph runs, shared: the demo test reads its report, and the end-to-end tests judge
its taught and reused models, so each task is taught through the graph once per session."""

from __future__ import annotations

import subprocess
from pathlib import Path

import pytest

from tests.graph.e2e import DEMO_TIMEOUT_S
from tests.rosgraph import ros_graph


@pytest.fixture(scope="session")
def demo_report(tmp_path_factory) -> Path:
    """`demo --out DIR`, the whole story a user runs (every phase in lockstep, fixed seeds):
    the report, its bags and its checkpoint folders (`graph/demo_story.phases`)."""
    root = tmp_path_factory.mktemp("demo")
    report = root / "report"
    with ros_graph(root) as graph:
        run = subprocess.run(
            ["demo", "--out", str(report)],
            env=graph.env,
            capture_output=True,
            text=True,
            timeout=DEMO_TIMEOUT_S,
        )
    assert run.returncode == 0, run.stdout[-3000:] + run.stderr[-6000:]
    assert f"Report: {report.resolve()}" in run.stdout
    return report
