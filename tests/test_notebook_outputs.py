"""What the notebook sequence must leave behind: every figure as a non-blank PNG and every
table as markdown and LaTeX. ``make smoke`` (and so CI) runs this right after executing the
notebooks in the smoke profile; the default test run skips it (marker ``notebook_outputs``)."""

import os
from pathlib import Path

import numpy as np
import pytest
from matplotlib.image import imread

pytestmark = pytest.mark.notebook_outputs

RUN = Path("runs") / os.environ.get("DGNAV_PROFILE", "smoke")
FIGURES = {
    "01": ["episode.png", "start_panorama.png"],
    "02": ["waypoint_heatmap.png"],
    "04": ["fig3_sigma_histogram.png", "fig3_sigma_histogram_circular.png"],
    "06": ["fig5_gamma_global_vs_conditional.png", "fig6_gamma_sigmoid_vs_exponential.png", "fig7_gamma_mappings.png"],
    "09": ["fig8_fixed_vs_dynamic_gamma.png", "fig9_geometry_vs_dgnav.png", "omegas.png"],
}
TABLES = ["table1", "table1_test", "table3", "table4", "table_sigma_modes", "table5", "table6"]


@pytest.mark.parametrize("name", [f for names in FIGURES.values() for f in names])
def test_figure_exists_and_is_not_blank(name):
    path = RUN / "figures" / name
    assert path.exists(), f"{path} missing: the notebook that draws it did not run"
    img = imread(path)[..., :3]
    assert img.shape[0] > 100 and img.shape[1] > 100
    assert img.std() > 0.05, f"{path} is blank"
    assert (np.abs(img - img.mean(axis=(0, 1))).sum(-1) > 0.1).mean() > 0.02  # some content, not one colour


@pytest.mark.parametrize("name", TABLES)
def test_table_exists_as_markdown_and_latex(name):
    md, tex = RUN / "tables" / f"{name}.md", RUN / "tables" / f"{name}.tex"
    assert md.exists() and tex.exists(), f"{md} / {tex} missing"
    assert md.read_text().count("\n|") >= 3  # header, rule and at least one row
    assert "\\begin{tabular}" in tex.read_text()
