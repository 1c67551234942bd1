"""Training logs: ``metrics.jsonl`` (one JSON line per epoch / iteration) and TensorBoard scalars.

TensorBoard event files go to ``<run>/tensorboard/``; view them with
``tensorboard --logdir runs/<profile>``. A resumed run appends to both.
"""

from __future__ import annotations

import numbers
from pathlib import Path

from dgnav.io import dumps_json, json_safe


class RunLog:
    def __init__(self, out_dir: str | Path, tensorboard: bool = True):
        self.dir = Path(out_dir)
        self.dir.mkdir(parents=True, exist_ok=True)
        self._writer = None
        if tensorboard:
            from torch.utils.tensorboard import SummaryWriter

            self._writer = SummaryWriter(str(self.dir / "tensorboard"))

    def log(self, step: int, row: dict) -> None:
        with open(self.dir / "metrics.jsonl", "a") as f:
            f.write(dumps_json(json_safe({"step": step, **row})) + "\n")
        if self._writer is not None:
            for k, v in row.items():
                if isinstance(v, numbers.Real) and not isinstance(v, bool):
                    self._writer.add_scalar(k, float(v), step)
            self._writer.flush()

    def close(self) -> None:
        if self._writer is not None:
            self._writer.close()
