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
    assert "(mean [95 % CI, bootstrap over paths])" in md  # no row says how many episodes it holds
    assert "| DGNav | 0.25 | 23.50 [22.00, 25.00] | 40.00 [35.00, 45.00] | 20.00 [0.00, 40.00] | - |" in md
    assert "| paper | 0.25 | - | 56.39 | - | 53.07 |" in md
    tex = t.latex()
    assert "\\multicolumn{3}{c}{R2R}" in tex and "40.00\\,{\\tiny [35.00, 45.00]}" in tex
    assert tex.count("\\\\") == 4  # two header lines, two rows
    md_path, tex_path = t.save(tmp_path / "t4")
    assert md_path.read_text() == md and tex_path.read_text() == tex


def test_the_subtitle_names_each_column_groups_episode_count():
    t = ResultTable("Table IV", ("Model",), (ColumnGroup("R2R", ("SR",)), ColumnGroup("RxR", ("SR",))))
    t.add(("DGNav",), {**summary(40.0), "episodes": 120, "paths": 40, "houses": 4},
          {**summary(3.0), "episodes": 32, "paths": 32, "houses": 4})
    t.add(("paper",), {"SR": 56.39}, {"SR": 53.07})
    assert ("(R2R: 120 episodes, 40 paths, 4 houses; RxR: 32 episodes, 32 paths, 4 houses; "
            "mean [95 % CI, bootstrap over paths])") in t.markdown()
    one = ResultTable("Table V", ("Model",), (ColumnGroup("val_unseen", ("SR",)),))
    one.add(("a",), {**summary(1.0), "episodes": 7})
    one.note("").note("Power: 9 points.")
    md = one.markdown()
    assert "(val_unseen, 7 episodes; mean [95 % CI, bootstrap over paths])" in md
    assert md.endswith("| a | 1.00 [-4.00, 6.00] |\n\nPower: 9 points.\n")


def test_rows_and_columns_are_checked():
    with pytest.raises(ConfigError, match="unknown"):
        ColumnGroup("x", ("SR", "accuracy"))
    t = ResultTable("T", ("Model",), (ColumnGroup("val", PAPER_COLUMNS["VI"]),))
    with pytest.raises(ConfigError, match="needs 1 labels and 1 summaries"):
        t.add(("a", "b"), summary(1.0))


def test_rows_over_several_training_seeds_print_mean_and_std():
    from dgnav.eval.summary import summarise_seeds

    seeds = [{"episodes": 10, "SR": {"mean": m, "low": 0.0, "high": 100.0}, "gamma_mean": 0.4}
             for m in (40.0, 50.0, 60.0)]
    s = summarise_seeds(seeds)
    assert s["seeds"] == 3 and s["episodes"] == 10 and s["gamma_mean"] == pytest.approx(0.4)
    assert s["SR"] == {"mean": pytest.approx(50.0), "std": pytest.approx(10.0), "seeds": 3}
    assert summarise_seeds(seeds[:1]) is seeds[0]  # one seed keeps its bootstrap CI
    with pytest.raises(ConfigError):
        summarise_seeds([])
    t = ResultTable("T", ("Model",), (ColumnGroup("val", ("SR",)),)).add(("a",), s).add(("b",), seeds[0])
    assert "| a | 50.00 ± 10.00 |" in t.markdown() and "| b | 40.00 [0.00, 100.00] |" in t.markdown()
    assert "mean ± std across training seeds" in t.markdown()
    assert "50.00 $\\pm$ 10.00" in t.latex()


def test_each_note_is_its_own_paragraph_under_the_table():
    t = ResultTable("T", ("Model",), (ColumnGroup("val", ("SR",)),)).add(("a",), {"SR": 0.5})
    t.note("Power: first.").note("").note("SR minus a: second.")  # an empty note is dropped
    assert t.markdown().endswith("| a | 0.50 |\n\nPower: first.\n\nSR minus a: second.\n")


def test_one_column_group_has_plain_headers_and_several_name_their_group():
    """Headers carry the group's title only where there are several groups to tell apart."""
    one = ResultTable("T", ("Model",), (ColumnGroup("val", ("NE", "SR")),)).add(("a",), {"SR": 1.0})
    assert "| Model | NE ↓ | SR ↑ |" in one.markdown()
    two = ResultTable("T", ("Model",), (ColumnGroup("R2R", ("SR",)), ColumnGroup("RxR", ("SR",))))
    assert "| Model | SR ↑ (R2R) | SR ↑ (RxR) |" in two.add(("a",), None, None).markdown()


def test_the_latex_rule_under_the_group_titles_spans_the_metric_columns_only():
    """Two label columns and 3 + 1 metric columns: \\cline{3-6}, and the column spec c|c|ccc|c."""
    t = ResultTable("T", ("Model", "gamma"), (ColumnGroup("R2R", ("NE", "SR", "SPL")), ColumnGroup("RxR", ("SR",))))
    tex = t.add(("a", "0.5"), None, None).latex()
    assert "\\cline{3-6}" in tex and "\\begin{tabular}{c|c|ccc|c}" in tex


def test_latex_escapes_underscores_percent_ampersand_hash_and_backslash_once():
    """_tex: \\ first (so the escapes it adds are not escaped again), then _ % & #; gamma and sigma in math."""
    t = ResultTable("R2R_CE 95% A&B #1 a\\b gamma", ("Model",), (ColumnGroup("val_unseen", ("SR",)),))
    tex = t.add(("x_y",), {"SR": 1.0}).latex()
    assert "\\caption{R2R\\_CE 95\\% A\\&B \\#1 a\\textbackslash{}b $\\gamma$}" in tex
    assert "x\\_y & 1.00 \\\\" in tex and "{val\\_unseen}" in tex


def test_a_column_group_needs_at_least_one_column():
    with pytest.raises(ConfigError, match="no columns"):
        ColumnGroup("x", ())
