"""The training stage's record of a run (``config.yaml``)."""

import dataclasses

import yaml

from dgnav.config import load_run_config
from dgnav.stages.training import record_run


def test_the_record_is_the_run_as_trained_and_a_resume_keeps_it(tmp_path):
    run = load_run_config("configs/dgnav.yaml")
    trained = dataclasses.replace(run, train=dataclasses.replace(run.train, epochs=1))  # e.g. smoke's size
    out = tmp_path / "planner"
    record_run(out, trained, "smoke", "cpu", "fp32")
    record = yaml.safe_load((out / "config.yaml").read_text())
    assert record["train"]["epochs"] == 1 != run.train.epochs
    assert (record["profile"], record["device"], record["precision"]) == ("smoke", "cpu", "fp32")
    assert "ranks" not in record and "planner" not in record["train"]
    (out / "last.pt").write_bytes(b"an unfinished run")
    record_run(out, run, "quick", "cpu", "fp32", ranks=2)  # resuming it: the record stays
    assert yaml.safe_load((out / "config.yaml").read_text()) == record
    (out / "last.pt").unlink()
    record_run(out, run, "quick", "cpu", "fp32", ranks=2)  # a new run: a new record
    again = yaml.safe_load((out / "config.yaml").read_text())
    assert (again["train"]["epochs"], again["profile"], again["ranks"]) == (run.train.epochs, "quick", 2)
    assert not list(out.glob("*.tmp*"))


def test_an_unfinished_run_is_not_restarted_over_without_resume(tmp_path, monkeypatch):
    """A planner folder with last.pt and no planner.pt holds an unfinished run: train_run refuses to
    start afresh over it unless told to resume."""
    import pytest

    from dgnav.errors import ConfigError
    from dgnav.stages.training import train_run

    monkeypatch.chdir(tmp_path)
    (tmp_path / "x.yaml").write_text("name: x\n")
    out = tmp_path / "runs" / "smoke" / "planners" / "x"
    out.mkdir(parents=True)
    (out / "last.pt").write_bytes(b"an unfinished run")
    with pytest.raises(ConfigError, match=r"planners/x holds an unfinished run; pass resume=True"):
        train_run("smoke", tmp_path / "x.yaml", device="cpu", progress=False)


def _finished(tmp_path, monkeypatch, profile, text, train_cfg):
    """A finished planner folder for run config ``text`` whose history was trained with ``train_cfg``,
    on stand-in Stage A data; a collection would fail (nothing is to be trained)."""
    import json

    import dgnav.stages.training as training

    monkeypatch.chdir(tmp_path)
    (tmp_path / "x.yaml").write_text(text)
    out = tmp_path / "runs" / profile / "planners" / "x"
    out.mkdir(parents=True)
    data = {"train": "sha-a", "val_seen": "sha-b"}
    monkeypatch.setattr(training, "stage_a_fingerprint", lambda paths, dataset, seed, augment: data)

    def no_collection(*args, **kwargs):
        raise AssertionError("a finished run was trained again")

    monkeypatch.setattr(training, "stage_a_samples", no_collection)
    (out / "planner.pt").write_bytes(b"")
    epochs = [{"epoch": e + 1, "val_loss": 0.5} for e in range(train_cfg.epochs)]
    (out / "history.json").write_text(json.dumps({"config": train_cfg.to_dict() | {"data": data}, "epochs": epochs}))
    return training.train_run(profile, tmp_path / "x.yaml", device="cpu", progress=False)


def _run_config(tmp_path, text):
    (tmp_path / "spec.yaml").write_text(text)
    return load_run_config(tmp_path / "spec.yaml")


def test_a_finished_run_is_matched_on_the_config_with_the_profiles_sizes_applied(tmp_path, monkeypatch):
    """smoke trains 1 epoch whatever the config says: a finished smoke run of a 3-epoch config was
    trained with epochs=1, and is reused as such."""
    run = _run_config(tmp_path, "name: x\ntrain: {epochs: 3}\n")
    result = _finished(tmp_path, monkeypatch, "smoke", "name: x\ntrain: {epochs: 3}\n",
                       dataclasses.replace(run.train, epochs=1))
    assert result == {"name": "x", "reused": True, "epoch": 1, "val_loss": 0.5}


def test_the_full_profile_caps_the_paraphrases_before_matching(tmp_path, monkeypatch):
    """full draws at most 4 generated instructions per path: a config asking for 20 was trained with 4."""
    run = _run_config(tmp_path, "name: x\ntrain: {epochs: 2, paraphrases: 20}\n")
    result = _finished(tmp_path, monkeypatch, "full", "name: x\ntrain: {epochs: 2, paraphrases: 20}\n",
                       dataclasses.replace(run.train, paraphrases=4))
    assert result == {"name": "x", "reused": True, "epoch": 2, "val_loss": 0.5}



def test_a_history_short_of_the_configs_epochs_is_no_finished_run(tmp_path):
    """_finished_history needs every configured epoch in the history, not just the same config."""
    import json

    from dgnav.stages.training import _finished_history
    from dgnav.train.stage_a_training import PlannerTrainConfig

    cfg, data = PlannerTrainConfig(epochs=2), {"train": "sha-a"}
    (tmp_path / "planner.pt").write_bytes(b"")
    (tmp_path / "history.json").write_text(json.dumps({"config": cfg.to_dict() | {"data": data},
                                                       "epochs": [{"epoch": 1}]}))
    assert _finished_history(tmp_path, cfg, data) is None


def test_stage_a_options_are_stage_a_samples_arguments_in_its_order():
    """stage_a_options is passed positionally after (paths, dataset, workers, seed, progress): each value
    must land on the parameter of its name."""
    import inspect

    from dgnav.model.policy import PlannerConfig
    from dgnav.stages.training import stage_a_options
    from dgnav.train.stage_a_data import stage_a_samples
    from dgnav.train.stage_a_training import PlannerTrainConfig

    planner = dataclasses.replace(PlannerConfig(), text_layer=2, sub_instruction_pointer=True)
    cfg = PlannerTrainConfig(planner=planner, paraphrases=7, relabel_share=0.5, relabel_goals_per_step=3,
                             augment_paths=9)
    names = list(inspect.signature(stage_a_samples).parameters)[5:11]
    assert dict(zip(names, stage_a_options(cfg))) == {
        "text_layer": 2, "paraphrases": 7, "sub_instructions": True, "relabel_share": 0.5,
        "relabel_goals_per_step": 3, "augment_paths": 9}
