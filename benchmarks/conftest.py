"""Benchmarks run with pytest (`python -m pytest -q -s benchmarks/...`), outside the
test suite: speed targets are measured and printed here, never asserted in CI."""

from tests.conftest import graph  # noqa: F401  (the same private ROS graph fixture)
