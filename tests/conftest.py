"""Fixtures shared by every test directory."""

from __future__ import annotations

import os
from collections.abc import Iterator
from pathlib import Path

import pytest

from tests.rosgraph import RosGraph, ros_graph

# Nothing a test starts may discover, or be discovered by, anything off this machine.
os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
os.environ.setdefault("MUJOCO_GL", "egl")
# The models are small: one thread per process is fastest, and keeps the
# processes of a graph test from fighting over the two cores.
os.environ.setdefault("OMP_NUM_THREADS", "1")


@pytest.fixture
def graph(tmp_path: Path) -> Iterator[RosGraph]:
    """A private ROS 2 graph: spawn node processes, talk to them, tear them down."""
    with ros_graph(tmp_path) as g:
        yield g
