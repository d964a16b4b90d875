"""The demo report as one HTML page: every figure inside it, rendered in a real headless
browser (Chromium), the tables as tables."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import pytest

from taspl_core.graph.report import html_page
from tests.browser import rendered_images


def figure(path: Path) -> Path:
    fig, ax = plt.subplots(figsize=(4, 3))
    ax.plot([0, 1, 2], [2, 0, 1])
    fig.savefig(path)
    plt.close(fig)
    return path


def test_the_page_holds_every_figure_and_chromium_renders_them(tmp_path: Path) -> None:
    for name in ("a.png", "b.png"):
        figure(tmp_path / name)
    summary = "# Report\n\n| phase | result |\n|---|---|\n| car_teach | 14 episodes |\n\n"
    summary += "## Figures\n\n![a](a.png)\n\n![b](b.png)\n"
    page = tmp_path / "elsewhere" / "summary.html"  # the PNGs need not travel with it
    page.parent.mkdir()
    page.write_text(html_page(summary, tmp_path, "a report"))
    text = page.read_text()
    assert "<table>" in text and "<td>car_teach</td>" in text and "a.png" not in text
    images = rendered_images(page)
    assert [i["alt"] for i in images] == ["a", "b"]
    for image in images:
        assert image["complete"] and (image["width"], image["height"]) == (400, 300), image
        assert image["shown"] > 100, image


def test_a_figure_the_summary_names_but_the_run_lacks_is_an_error(tmp_path: Path) -> None:
    with pytest.raises(FileNotFoundError, match=r"missing\.png"):
        html_page("![m](missing.png)\n", tmp_path, "a report")
