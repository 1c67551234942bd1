"""dgnav.run_paths: where each stage reads and writes under runs/<profile>/."""

from pathlib import Path

import pytest

from dgnav.errors import DgnavError
from dgnav.run_paths import RunPaths


def test_stage_a_rollouts_have_a_folder_per_seed():
    """Stage A recordings of another data seed never share (and so never reuse) a folder."""
    paths = RunPaths("smoke", Path("r"))
    assert paths.rollouts("R2R_CE", "train") == Path("r/smoke/rollouts/R2R_CE/seed0/train")
    assert paths.rollouts("RxR_CE", "val_seen", seed=2) == Path("r/smoke/rollouts/RxR_CE/seed2/val_seen")
    assert paths.eval_dir("dgnav/dagger", "tag") == Path("r/smoke/eval/dgnav/dagger/tag")


def test_a_missing_input_names_its_file_and_the_command_that_makes_it(tmp_path, monkeypatch):
    paths = RunPaths("smoke", tmp_path)
    with pytest.raises(DgnavError, match=r"planners/esem/planner.pt is missing: run `dgnav train --config "
                                         r"configs/esem.yaml --profile smoke` first"):
        paths.planner("esem")
    with pytest.raises(DgnavError, match=r"run `dgnav train --config experiments/configs/esem_reading.yaml "):
        paths.planner("esem_reading")  # a probe's recipe
    with pytest.raises(DgnavError, match=r"run `dgnav train --config <the run config named 'mine'> "):
        paths.planner("mine")
    with pytest.raises(DgnavError, match=r"planners/dgnav_reading_seed2/planner.pt is missing: run `dgnav train "
                                         r"--config configs/dgnav_reading.yaml --seed 2 --profile smoke`"):
        paths.planner("dgnav_reading_seed2")  # another training seed of a config
    with pytest.raises(DgnavError, match=r"benchmark/manifest.json is missing: run `dgnav build-benchmark "
                                         r"--profile smoke` first$"):
        _ = paths.benchmark
    monkeypatch.chdir(tmp_path)  # runs/ is under the working directory: the message says where it looked
    with pytest.raises(DgnavError, match=rf"first \(a path relative to the working directory, {tmp_path}\)$"):
        _ = RunPaths("smoke").benchmark
    (tmp_path / "smoke" / "benchmark").mkdir(parents=True)
    (tmp_path / "smoke" / "benchmark" / "manifest.json").write_text("{}")
    assert paths.benchmark == tmp_path / "smoke" / "benchmark"  # the folder, not the manifest
