import json

from dgnav.train.run_log import RunLog


def steps_in(path):
    return [json.loads(line)["step"] for line in path.read_text().splitlines()]


def test_a_resumed_log_cuts_a_torn_last_line_and_catches_up_what_it_lost(tmp_path):
    """A kill mid-append left epoch 2's line without its end; the resumed run's log cuts it, catches
    epoch 2 up from the checkpoint's history once, and appends epoch 3 on its own line."""
    (tmp_path / "metrics.jsonl").write_bytes(b'{"step": 1, "loss": 0.5}\n{"step": 2, "lo')
    log = RunLog(tmp_path, tensorboard=False)
    assert (tmp_path / "metrics.jsonl").read_bytes() == b'{"step": 1, "loss": 0.5}\n'
    log.catch_up([(1, {"loss": 0.5}), (2, {"loss": 0.4})])
    log.log(3, {"loss": 0.3})
    assert steps_in(tmp_path / "metrics.jsonl") == [1, 2, 3]
    RunLog(tmp_path, tensorboard=False).catch_up([(1, {"loss": 0.5}), (2, {"loss": 0.4})])
    assert steps_in(tmp_path / "metrics.jsonl") == [1, 2, 3]


def test_a_last_line_that_parses_but_has_no_line_end_is_cut_too(tmp_path):
    """It may be a line cut just before its end, so it is not trusted: the epoch is logged again."""
    (tmp_path / "metrics.jsonl").write_bytes(b'{"step": 1}')
    log = RunLog(tmp_path, tensorboard=False)
    assert log.logged_steps() == set()
    log.log(1, {"loss": 0.5})
    data = (tmp_path / "metrics.jsonl").read_bytes()
    assert data.count(b"\n") == 1 and data.endswith(b"\n") and steps_in(tmp_path / "metrics.jsonl") == [1]
