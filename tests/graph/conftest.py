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
    the report, its bags and its checkpoint folders (`graph/demo_story.phases`). Stopped
    with SIGINT if it overruns, so the demo stops its graph's nodes too."""
    root = tmp_path_factory.mktemp("demo")
    report = root / "report"
    with ros_graph(root) as graph:
        demo = graph.spawn(["demo", "--out", str(report)], name="demo")
        try:
            status = demo.popen.wait(DEMO_TIMEOUT_S)
        except subprocess.TimeoutExpired:
            demo.stop()
            raise
        log = demo.log()
    assert status == 0, log[-8000:]
    assert f"Report: {report.resolve()}" in log
    return report
