import subprocess
import sys

import nbformat
import pytest

from dgnav.cli import build_parser, main
from dgnav.cli.arguments import resolve_profile
from dgnav.errors import ConfigError, DgnavError
from dgnav.notebook_runner import run_notebooks
from dgnav.profiles import get_profile


def test_house_command_writes_png_and_json(tmp_path, capsys):
    args = ["house", "--seed", "1", "--out", str(tmp_path / "h.png"), "--json", str(tmp_path / "h.json")]
    assert main(args) == 0
    assert (tmp_path / "h.png").stat().st_size > 10_000
    assert (tmp_path / "h.json").read_text().startswith("{")
    assert "house_000001" in capsys.readouterr().out


def test_survey_command(capsys):
    assert main(["survey-houses", "--n", "2", "--start", "40"]) == 0
    out = capsys.readouterr().out
    assert "2/2 with one navigable component" in out and "junctions" in out


def test_profiles(monkeypatch, tmp_path):
    monkeypatch.setenv("DGNAV_PROFILE", "smoke")
    assert get_profile().name == "smoke"
    assert get_profile("full").name == "full"
    assert get_profile("quick").run_dir(tmp_path) == tmp_path / "quick"
    monkeypatch.setenv("DGNAV_PROFILE", "huge")
    with pytest.raises(ConfigError, match="DGNAV_PROFILE"):
        get_profile()


def test_every_subcommand_takes_its_profile_from_the_flag_or_else_dgnav_profile(monkeypatch, capsys):
    monkeypatch.setenv("DGNAV_PROFILE", "smoke")
    for argv in (["build-benchmark"], ["dataset-stats"], ["train", "--config", "configs/dgnav.yaml"], ["eval"],
                 ["results"], ["notebooks"]):
        assert resolve_profile(build_parser().parse_args(argv)).profile == "smoke", argv
        assert resolve_profile(build_parser().parse_args(argv + ["--profile", "full"])).profile == "full", argv
    monkeypatch.delenv("DGNAV_PROFILE")
    assert resolve_profile(build_parser().parse_args(["eval"])).profile == "quick"
    monkeypatch.setenv("DGNAV_PROFILE", "huge")
    assert main(["dataset-stats"]) == 1 and "DGNAV_PROFILE" in capsys.readouterr().err


def test_the_command_leaves_torchruns_process_group_when_it_ends_even_on_an_error(monkeypatch, tmp_path, capsys):
    """A rank that exits with its process group up may abort at exit (dgnav.train.distributed.teardown)."""
    import torch.distributed as dist

    import dgnav.train.distributed  # noqa: F401  (what marks a command that may have joined a group)

    dist.init_process_group("gloo", init_method=f"file://{tmp_path / 'group'}", rank=0, world_size=1)
    monkeypatch.setenv("DGNAV_PROFILE", "huge")
    assert main(["dataset-stats"]) == 1 and "DGNAV_PROFILE" in capsys.readouterr().err
    assert not dist.is_initialized()


def test_runner_executes_in_order_and_reports_failures(tmp_path):
    nb_dir = tmp_path / "notebooks"
    nb_dir.mkdir()
    good = nbformat.v4.new_notebook(cells=[nbformat.v4.new_code_cell("x = 1 + 1\nprint(x)")])
    bad = nbformat.v4.new_notebook(cells=[nbformat.v4.new_code_cell("raise ValueError('boom')")])
    nbformat.write(good, nb_dir / "01_good.ipynb")
    nbformat.write(bad, nb_dir / "02_bad.ipynb")
    runs = tmp_path / "runs"
    done = run_notebooks("smoke", nb_dir, runs_root=runs, cell_timeout_s=60, only=["01"])
    assert [p.name for p in done] == ["01_good.ipynb"]
    assert "2" in nbformat.read(done[0], as_version=4).cells[0].outputs[0]["text"]
    with pytest.raises(DgnavError, match="02_bad.ipynb"):
        run_notebooks("smoke", nb_dir, runs_root=runs, cell_timeout_s=60)


def test_notebooks_are_thin_and_numbered():
    import json
    import re
    from pathlib import Path

    paths = sorted(Path("notebooks").glob("*.ipynb"))
    assert [p.name[:2] for p in paths] == [f"{k:02d}" for k in range(1, len(paths) + 1)]
    for p in paths:
        cells = json.loads(p.read_text())["cells"]
        code = ["".join(c["source"]) for c in cells if c["cell_type"] == "code"]
        assert code and code[0].startswith("PROFILE = None"), f"{p.name}: first code cell sets the profile"
        for src in code:
            assert not re.search(r"^\s*(def|class)\s", src, re.M), f"{p.name} defines a function or class"


def test_the_help_loads_no_torch():
    """`dgnav --help` and every command's help answer at once: building the parser imports no torch
    (it took 2.5 s when the device options' help text lived beside the torch code)."""
    code = "\n".join(["import sys", "from dgnav.cli import main",
                      "for argv in (['--help'], ['train', '--help'], ['eval', '--help']):",
                      "    try:", "        main(argv)", "    except SystemExit:", "        pass",
                      "assert 'torch' not in sys.modules, 'torch was imported'"])
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert done.returncode == 0, done.stderr[-2000:]
    assert "--device DEVICE" in done.stdout and "cuda or cuda:N" in done.stdout


def test_calibrate_writes_the_stats_that_eval_then_reads_by_default(monkeypatch, tmp_path, capsys):
    """`dgnav calibrate` is notebook 04's stage; `dgnav eval --gamma <adaptive>` reads its file unless
    --sigma-stats names another, and says which command writes it when it is missing."""
    import dgnav.stages as stages
    from dgnav.mapping.adaptive import calibrate

    monkeypatch.chdir(tmp_path)  # runs/ is relative to the working directory
    stats = calibrate([0.1, 0.2, 0.3, 0.4, 0.5] * 20)
    calls = []

    def fake_calibrate(profile, name, dataset, mode, max_quantile, workers=1):
        calls.append((profile, name, dataset, mode, max_quantile, workers))
        path = stages.sigma_stats_path(profile, mode)
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(stats.to_json())
        return stats, [0.1] * 100

    evaluated = []
    monkeypatch.setattr(stages, "calibrate_sigma", fake_calibrate)
    monkeypatch.setattr(stages, "evaluate_run", lambda profile, name, policy, gamma, *a, **k: evaluated.append(gamma)
                        or ({"SR": 0.0}, tmp_path))
    monkeypatch.setattr("dgnav.eval.summary.format_summary", lambda summary: "SR 0")

    assert main(["eval", "--profile", "smoke", "--gamma", "conditional_linear", "--device", "cpu"]) == 1
    err = capsys.readouterr().err
    assert "runs/smoke/sigma_stats.json is missing" in err and "dgnav calibrate --profile smoke" in err
    assert evaluated == []

    assert main(["calibrate", "--profile", "smoke", "--name", "dgnav", "--workers", "1"]) == 0
    assert calls == [("smoke", "dgnav", "R2R_CE", "linear", 0.99, 1)]
    out = capsys.readouterr().out
    assert "100 steps" in out and f"gamma = {stats.alpha:.3f} - {stats.beta:.3f} * sigma" in out
    assert main(["eval", "--profile", "smoke", "--gamma", "conditional_linear", "--device", "cpu"]) == 0
    assert evaluated[-1].strategy == "conditional_linear" and evaluated[-1].sigma_med == stats.sigma_med

    other = tmp_path / "other.json"
    other.write_text(calibrate([1.0, 2.0, 3.0] * 20).to_json())
    assert main(["eval", "--profile", "smoke", "--gamma", "sigmoid", "--sigma-stats", str(other),
                 "--device", "cpu"]) == 0
    assert evaluated[-1].sigma_med == 2.0

    # --gamma-fix is the fixed rule's gamma (0.5 m unless given); any other rule refuses it
    capsys.readouterr()
    for rule in ("conditional_linear", "random"):
        assert main(["eval", "--profile", "smoke", "--gamma", rule, "--gamma-fix", "0.4", "--device", "cpu"]) == 1
        assert f"--gamma-fix sets the fixed rule's gamma; --gamma {rule} takes " in capsys.readouterr().err
    assert main(["eval", "--profile", "smoke", "--gamma", "fixed", "--gamma-fix", "0.4", "--device", "cpu"]) == 0
    assert (evaluated[-1].strategy, evaluated[-1].gamma_fix) == ("fixed", 0.4)
    assert main(["eval", "--profile", "smoke", "--device", "cpu"]) == 0
    assert (evaluated[-1].strategy, evaluated[-1].gamma_fix) == ("fixed", 0.5)


def test_compare_pairs_two_evaluation_folders_by_path_or_by_house(tmp_path, capsys):
    from dgnav.eval.records import write_records

    for name, srs in (("a", [0, 0, 1, 1]), ("b", [1, 1, 1, 0])):
        (tmp_path / name).mkdir()
        write_records(tmp_path / name / "records.jsonl", [
            {"episode_id": str(k), "trajectory_id": str(k), "scene_id": f"h{k // 2}",
             "metrics": {"SR": s, "SPL": s, "nDTW": s, "NE": 1.0 - s}} for k, s in enumerate(srs)])
    assert main(["compare", str(tmp_path / "a"), str(tmp_path / "b")]) == 0
    out = capsys.readouterr().out
    assert "B - A on 4 shared episodes, 4 paths, 2 houses" in out and "over whole paths" in out
    assert "  SR      +25.00" in out
    assert main(["compare", str(tmp_path / "a"), str(tmp_path / "b"), "--by", "house"]) == 0
    assert "over whole houses" in capsys.readouterr().out
    assert main(["compare", str(tmp_path / "a"), str(tmp_path / "missing")]) == 1
    assert "missing: no records.jsonl (run dgnav eval first)" in capsys.readouterr().err
