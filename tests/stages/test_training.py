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
