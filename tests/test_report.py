import json
from pathlib import Path

import pytest

from dgnav.mapping.adaptive import GammaConfig
from dgnav.report import PAGE_RUNS, _training_commits, language_check, row_comparison
from dgnav.stages import eval_tag


def write_records(folder, srs):
    folder.mkdir(parents=True)
    lines = [json.dumps({"episode_id": str(i), "trajectory_id": str(i), "scene_id": f"h{i % 4}",
                         "metrics": {"SR": s, "SPL": s / 2, "nDTW": 0.5, "NE": 3 - s}}) for i, s in enumerate(srs)]
    (folder / "records.jsonl").write_text("\n".join(lines) + "\n")


def test_language_check_reads_notebook_05s_evaluations_and_states_a_verdict(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    base = tmp_path / "runs" / "smoke" / "eval" / "dgnav"
    tag = eval_tag("R2R_CE", "val_unseen", GammaConfig())
    write_records(base / tag, [1] * 30 + [0] * 10)
    write_records(base / eval_tag("R2R_CE", "val_unseen", GammaConfig(), shuffle=True), [1] * 5 + [0] * 35)
    text = language_check("smoke")
    assert "val_unseen (40 episodes, 40 paths, 4 houses): SR +62.50" in text
    assert "the planner uses the instruction" in text and "detectable at 80 % power" in text
    write_records(base / "other", [0])  # an unrelated folder changes nothing
    (base / tag / "records.jsonl").write_text((base / eval_tag("R2R_CE", "val_unseen", GammaConfig(), shuffle=True)
                                               / "records.jsonl").read_text())
    assert "no evidence" in language_check("smoke")
    reading = tmp_path / "runs" / "smoke" / "eval" / "dgnav_reading"
    write_records(reading / tag, [1] * 20 + [0] * 20)
    write_records(reading / eval_tag("R2R_CE", "val_unseen", GammaConfig(), shuffle=True), [0] * 40)
    text = language_check("smoke", "dgnav_reading", "the reading recipe")
    assert text.startswith("the reading recipe with") and "SR +50.00" in text


def test_row_comparisons_pair_two_planners_on_the_same_episodes(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    tag = eval_tag("R2R_CE", "val_unseen", GammaConfig())
    write_records(tmp_path / "runs" / "smoke" / "eval" / "baseline" / tag, [1] * 10 + [0] * 30)
    write_records(tmp_path / "runs" / "smoke" / "eval" / "dgnav" / tag, [1] * 30 + [0] * 10)
    text = row_comparison("smoke", "baseline", "dgnav", "DGNav minus the baseline")
    assert text.startswith("DGNav minus the baseline, on the same val_unseen (40 episodes, 40 paths, 4 houses): "
                           "SR +50.00")
    assert "sign-flip p = " in text and "SPL +25.00" in text


def test_training_commits_name_only_the_pages_planners(tmp_path):
    for name, commit in (("dgnav", "aaaaaaa1"), ("baseline", "aaaaaaa1"), ("esem", "bbbbbbb2"),
                         ("dgnav_aug20", "ccccccc3"), ("dgnav_seed1", "ccccccc3")):  # a probe, another seed
        (tmp_path / "planners" / name).mkdir(parents=True)
        (tmp_path / "planners" / name / "config.yaml").write_text(f"name: {name}\ngit_commit: {commit}\n")
    assert _training_commits(tmp_path, "smoke") == "planners trained at aaaaaaa: baseline, dgnav; bbbbbbb: esem"
    assert _training_commits(tmp_path / "none", "smoke") == "no planner trained yet"


def test_page_runs_are_the_configs_the_notebooks_train():
    configs = Path(__file__).parents[1] / "configs"
    assert sorted(PAGE_RUNS) == sorted(p.stem for p in configs.glob("*.yaml"))


TABLE1 = """**Table I**
(val_unseen, 2 episodes)

| method | TL | NE ↓ | OSR ↑ | SR ↑ | SPL ↑ | N_node | Steps |
|---|---|---|---|---|---|---|---|
| DGNav | 1.00 [0.50, 1.50] | 2.00 | 3.00 | 4.00 | 5.00 | 6.00 | 7.00 |
| DGNav (paper) | 11.64 | 4.66 | 65.00 | 59.00 | 50.00 | - | - |

Power: a note.
"""


def test_the_readme_blocks_are_rewritten_from_their_tables_and_only_between_their_markers(tmp_path):
    from dgnav.errors import DgnavError
    from dgnav.report import readme_table, update_readme

    assert readme_table(TABLE1).splitlines() == [
        "| method | TL | NE ↓ | OSR ↑ | SR ↑ | SPL ↑ |", "|---|---|---|---|---|---|",
        "| DGNav | 1.00 [0.50, 1.50] | 2.00 | 3.00 | 4.00 | 5.00 |",
        "| DGNav (paper) | 11.64 | 4.66 | 65.00 | 59.00 | 50.00 |"]
    held_out = TABLE1.replace("| DGNav | 1.00", "| DGNav | 77.70")
    tables = {"table1": TABLE1, "table1_test": held_out}
    readme = tmp_path / "README.md"
    readme.write_text("intro\n<!-- results: table1 -->\n| old | table |\n<!-- /results -->\nmiddle\n"
                      "<!-- results: table1_test -->\n| older |\n<!-- /results -->\nafter\n")
    assert update_readme(readme, tables) == ["table1", "table1_test"]
    text = readme.read_text()
    first, second = text.split("middle\n")
    assert first.startswith("intro\n<!-- results: table1 -->\n| method | TL |") and "old" not in text
    assert "| DGNav | 1.00" in first and "77.70" not in first
    assert first.endswith("| 50.00 |\n<!-- /results -->\n")
    assert "| DGNav | 77.70" in second and second.endswith("| 50.00 |\n<!-- /results -->\nafter\n")
    assert update_readme(readme, tables) and readme.read_text() == text  # idempotent
    only_first = tmp_path / "ONE.md"
    only_first.write_text("<!-- results: table1 -->\n<!-- /results -->\n")
    assert update_readme(only_first, tables) == ["table1"]
    plain = tmp_path / "PLAIN.md"
    plain.write_text("no markers\n")
    assert not update_readme(plain, tables) and plain.read_text() == "no markers\n"
    unclosed = tmp_path / "UNCLOSED.md"
    unclosed.write_text("<!-- /results -->\n<!-- results: table1 -->\n| old |\n")
    with pytest.raises(DgnavError, match="UNCLOSED.md.*no <!-- /results --> before the next block"):
        update_readme(unclosed, tables)
    assert unclosed.read_text() == "<!-- /results -->\n<!-- results: table1 -->\n| old |\n"
    swallowing = tmp_path / "SWALLOWING.md"  # table1's end is lost: its rewrite must not eat table1_test's block
    swallowing.write_text(text := "<!-- results: table1 -->\nprose\n<!-- results: table1_test -->\n<!-- /results -->\n")
    with pytest.raises(DgnavError, match="SWALLOWING.md: <!-- results: table1 --> has no"):
        update_readme(swallowing, tables)
    assert swallowing.read_text() == text


def test_a_gain_whose_interval_includes_zero_is_no_evidence_of_using_the_words(tmp_path, monkeypatch):
    """The verdict rests on the interval's low end, not on the sign of the difference: one episode of 40
    won (SR +2.50) leaves 0 inside the paired bootstrap interval."""
    monkeypatch.chdir(tmp_path)
    base = tmp_path / "runs" / "smoke" / "eval" / "dgnav"
    write_records(base / eval_tag("R2R_CE", "val_unseen", GammaConfig()), [1] * 21 + [0] * 19)
    write_records(base / eval_tag("R2R_CE", "val_unseen", GammaConfig(), shuffle=True), [1] * 20 + [0] * 20)
    text = language_check("smoke")
    assert "SR +2.50" in text and "no evidence that the planner uses the instruction" in text


def test_the_spread_note_says_how_many_training_seeds_the_profile_trains():
    from dgnav.report import _spread_note

    assert _spread_note("smoke").startswith("Intervals are bootstrap 95 % over paths, with one training seed "
                                            "(0; the full profile trains 3: 0, 1, 2).")
    assert _spread_note("full").startswith("Trained models are run with 3 training seeds (0, 1, 2): their cells "
                                           "give the mean ± std across seeds")


def test_a_missing_readme_is_not_created(tmp_path):
    """update_readme writes only when it rewrote a block: a README that is not there stays absent."""
    from dgnav.report import update_readme

    assert update_readme(tmp_path / "MISSING.md", {"table1": TABLE1}) == []
    assert not (tmp_path / "MISSING.md").exists()
