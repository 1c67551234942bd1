"""Training logs: ``metrics.jsonl`` (one JSON line per epoch / iteration) and TensorBoard scalars.

TensorBoard event files go to ``<run>/tensorboard/``; view them with
``tensorboard --logdir runs/<profile>``. A resumed run appends to both.
"""

from __future__ import annotations

import json
import numbers
from pathlib import Path

from dgnav.io import dumps_json, json_safe


class RunLog:
    def __init__(self, out_dir: str | Path, tensorboard: bool = True):
        self.dir = Path(out_dir)
        self.dir.mkdir(parents=True, exist_ok=True)
        self._cut_torn_line()
        self._writer = None
        if tensorboard:
            from torch.utils.tensorboard import SummaryWriter

            self._writer = SummaryWriter(str(self.dir / "tensorboard"))

    def _cut_torn_line(self) -> None:
        """A kill mid-append leaves a last line without its line end: cut it, else the next append
        would glue a line onto it and neither would parse."""
        path = self.dir / "metrics.jsonl"
        data = path.read_bytes() if path.exists() else b""
        if data and not data.endswith(b"\n"):
            with open(path, "r+b") as f:
                f.truncate(data.rfind(b"\n") + 1)

    def log(self, step: int, row: dict) -> None:
        with open(self.dir / "metrics.jsonl", "a") as f:
            f.write(dumps_json(json_safe({"step": step, **row})) + "\n")
        if self._writer is not None:
            for k, v in row.items():
                if isinstance(v, numbers.Real) and not isinstance(v, bool):
                    self._writer.add_scalar(k, float(v), step)
            self._writer.flush()

    def logged_steps(self) -> set[int]:
        """The steps ``metrics.jsonl`` holds."""
        path = self.dir / "metrics.jsonl"
        steps = set()
        for line in path.read_text().splitlines() if path.exists() else ():
            try:
                steps.add(json.loads(line)["step"])
            except (ValueError, KeyError, TypeError):
                continue
        return steps

    def catch_up(self, rows) -> None:
        """Log each ``(step, row)`` that ``metrics.jsonl`` does not hold yet, in order (a resumed
        run's last checkpointed step, when a kill came between the checkpoint and the log)."""
        done = self.logged_steps()
        for step, row in rows:
            if step not in done:
                self.log(step, row)

    def close(self) -> None:
        if self._writer is not None:
            self._writer.close()
