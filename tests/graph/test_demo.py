"""The demo runs through, and its report holds the run's own figures and numbers, in
summary.md and in summary.html as Chromium renders it."""

from __future__ import annotations

import re
from pathlib import Path

import matplotlib.image
import numpy as np
import pytest

from tests.browser import rendered_images
from tests.graph.e2e import WITH_THE_DEMO

pytestmark = [pytest.mark.graph, pytest.mark.learning, WITH_THE_DEMO]
FIGURES = [
    "car_learning_curve.png",
    "car_variants.png",
    "puck_learning_curve.png",
    "puck_paths.png",
]


def test_the_demo_writes_its_report(demo_report: Path) -> None:
    report = demo_report
    for name in FIGURES:
        image = matplotlib.image.imread(report / name)
        assert image.shape[0] > 200 and image.shape[1] > 300, name
        assert np.std(image) > 0.05, f"{name} is blank"
    summary = (report / "summary.md").read_text()
    for phase in (
        "car_teach",
        "car_execute",
        "car_push",
        "car_pivot_moved",
        "puck_teach",
        "puck_long_string",
    ):
        row = next(line for line in summary.splitlines() if line.startswith(f"| {phase} |"))
        assert re.search(r"\d+ episodes, return -?\d+\.\d", row), row
        assert (report / "bags" / phase / "metadata.yaml").exists(), phase
    assert (report / "checkpoints" / "car_teach" / "policy.pt").exists()
    # the same report as one page, every figure rendered in a real browser
    images = rendered_images(report / "summary.html")
    assert sorted(i["alt"] for i in images) == sorted(Path(n).stem for n in FIGURES)
    for image in images:
        assert image["complete"] and image["width"] > 300 and image["shown"] > 100, image
