"""Two CPU ranks under torchrun (gloo): disjoint shares of each batch, identical final weights."""

import json
import subprocess
import sys

import pytest

SCRIPT = r'''
import json, sys
from pathlib import Path
import torch
from dgnav.train import distributed
from dgnav.train.loop import FitSpec, fit

distributed.setup()
torch.manual_seed(0)
out = Path(sys.argv[1])
x, y = torch.randn(40, 3), torch.randn(40, 1)
model = torch.nn.Linear(3, 1)
seen = []

def batch_loss(idx):
    seen.extend(idx.tolist())
    return torch.nn.functional.mse_loss(model(x[idx]), y[idx])

spec = FitSpec("toy", {}, {"n": 40}, epochs=2, batch_size=4, lr=0.05, weight_decay=0.0, seed=0,
               final_name="toy.pt")
history = fit(model, 40, batch_loss, lambda: {}, out, spec, progress=False)
r = distributed.rank()
(out / f"rank{r}.json").write_text(json.dumps({"seen": seen, "world": distributed.world_size(),
                                               "weight": model.weight.detach().tolist()}))
'''


@pytest.mark.slow
def test_two_cpu_ranks(tmp_path):
    cmd = [sys.executable, "-m", "torch.distributed.run", "--standalone", "--nproc_per_node", "2",
           str(tmp_path / "script.py"), str(tmp_path)]
    (tmp_path / "script.py").write_text(SCRIPT)
    subprocess.run(cmd, check=True, timeout=240, capture_output=True)
    ranks = [json.loads((tmp_path / f"rank{r}.json").read_text()) for r in (0, 1)]
    assert all(r["world"] == 2 for r in ranks)
    assert len(ranks[0]["seen"]) == len(ranks[1]["seen"]) == 40  # 20 per rank per epoch
    for epoch in (0, 1):  # each epoch's samples are split between the ranks
        a, b = (set(r["seen"][20 * epoch:20 * (epoch + 1)]) for r in ranks)
        assert not a & b and a | b == set(range(40))
    assert ranks[0]["weight"] == ranks[1]["weight"]  # averaged gradients keep the replicas equal
    assert (tmp_path / "toy.pt").exists() and (tmp_path / "last.pt").exists()
