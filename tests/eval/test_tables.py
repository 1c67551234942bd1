import pytest

from dgnav.errors import ConfigError
from dgnav.eval.tables import PAPER_COLUMNS, ColumnGroup, ResultTable


def summary(sr):
    return {"SR": {"mean": sr, "low": sr - 5, "high": sr + 5}, "SPL": {"mean": sr / 2, "low": 0.0, "high": sr},
            "num_nodes": {"mean": 23.5, "low": 22.0, "high": 25.0}}


def test_markdown_and_latex_have_one_row_per_entry_with_cis(tmp_path):
    t = ResultTable("Table IV", ("Model", "gamma"), (ColumnGroup("R2R", ("num_nodes", "SR", "SPL")),
                                                     ColumnGroup("RxR", ("SR",))))
    t.add(("DGNav", "0.25"), summary(40.0), None).add(("paper", "0.25"), {"SR": 56.39}, {"SR": 53.07})
    md = t.markdown()
    assert "| DGNav | 0.25 | 23.50 [22.00, 25.00] | 40.00 [35.00, 45.00] | 20.00 [0.00, 40.00] | - |" in md
    assert "| paper | 0.25 | - | 56.39 | - | 53.07 |" in md
    tex = t.latex()
    assert "\\multicolumn{3}{c}{R2R}" in tex and "40.00\\,{\\tiny [35.00, 45.00]}" in tex
    assert tex.count("\\\\") == 4  # two header lines, two rows
    md_path, tex_path = t.save(tmp_path / "t4")
    assert md_path.read_text() == md and tex_path.read_text() == tex


def test_rows_and_columns_are_checked():
    with pytest.raises(ConfigError, match="unknown"):
        ColumnGroup("x", ("SR", "accuracy"))
    t = ResultTable("T", ("Model",), (ColumnGroup("val", PAPER_COLUMNS["VI"]),))
    with pytest.raises(ConfigError, match="needs 1 labels and 1 summaries"):
        t.add(("a", "b"), summary(1.0))
