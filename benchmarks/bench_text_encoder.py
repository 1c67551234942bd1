"""Instruction-encoding benchmark: MiniLM word features per second, by the hidden state asked for.

Run: .venv/bin/python benchmarks/bench_text_encoder.py [--texts 512] [--batch 32] [--threads 2] [--layers 0 3 -1]

Encodes ``--texts`` generated-style instructions (~25 word pieces each) in batches of ``--batch``
with :class:`~dgnav.model.encoders.InstructionEncoder` at each ``--layers`` value (0 = the
embedding layer, the planner's ``text_layer``; -1 = the last of six) after one untimed batch, and
prints instructions per second and the ratio to the last layer. The encoder runs only the layers
up to the one asked for, so layer 0 is an embedding lookup; before that it ran all six, at the
last layer's speed. Stage A and the relabelled goals encode every instruction once (quick,
``experiments/configs/dgnav_relabel_aug20.yaml``: 59k instructions) into the on-disk cache.
"""

from __future__ import annotations

import argparse
import time

import torch

from dgnav.model.encoders import InstructionEncoder, InstructionEncoderConfig

WORDS = ("Walk past the red sofa, turn left at the second door and stop by the white fridge in the kitchen",
         "Exit the bedroom, go down the hallway and wait at the top of the stairs next to the plant")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--texts", type=int, default=512)
    ap.add_argument("--batch", type=int, default=32)
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--layers", type=int, nargs="+", default=[0, 3, -1])
    args = ap.parse_args()
    torch.set_num_threads(args.threads)
    texts = [f"{WORDS[i % 2]} {i}." for i in range(args.texts)]  # distinct texts, as the cache sees them
    rates = {}
    for layer in args.layers:
        enc = InstructionEncoder(InstructionEncoderConfig(layer=layer))
        enc.encode(texts[:args.batch], args.batch)  # warm-up
        t = time.perf_counter()
        enc.encode(texts, args.batch)
        rates[layer] = args.texts / (time.perf_counter() - t)
    last = rates.get(-1)
    for layer, rate in rates.items():
        ratio = f", {rate / last:.1f}x the last layer's" if last and layer != -1 else ""
        print(f"layer {layer:>2}: {rate:7.0f} instructions/s{ratio}")


if __name__ == "__main__":
    main()
