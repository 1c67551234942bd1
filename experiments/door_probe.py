"""Can a linear probe read 'a door is in view' from frozen view features?

    python experiments/door_probe.py ENCODER.pt [ENCODER.pt ...]

Renders 12 panoramas per house (train houses 0-11 to fit a logistic regression, the val_unseen
houses to test it) and prints the test AP for "a door frame covers >= 1 % of the view" and
"... of its centre third" (where a ghost reached through a door has it), beside chance.
"""
import sys

import numpy as np
import torch
from door_encoder import DOOR, door_thirds  # experiments/ is on sys.path when this script runs

from dgnav.data.store import Benchmark
from dgnav.mapping.waypoint_data import sample_poses
from dgnav.model.view_encoder import load_view_encoder
from dgnav.run_paths import RunPaths
from dgnav.sim.world import World, WorldConfig
from dgnav.train.view_encoder import average_precision


def render(bench, scenes, n):
    """rgb, depth, and per view: the door frame's share of its pixels; whether it covers >= 1 % of the
    centre third (:func:`door_thirds`)."""
    rgb, depth, share, centre = [], [], [], []
    for k, s in enumerate(scenes):
        with World(bench.scene(s), WorldConfig()) as world:
            for x, y, h in sample_poses(bench, s, n, 0.3, np.random.default_rng([5, k])):
                views = world.render_panorama((x, y), h)
                rgb.append(views.rgb)
                depth.append(views.depth.astype(np.float32))
                share.append((views.category == DOOR).mean((1, 2)))  # (12,)
                centre.append(door_thirds(views.category)[:, 1])
    return tuple(np.concatenate(a) for a in (rgb, depth, share, centre))


def fit_probe(x, y, steps=500):
    """L2-regularised logistic regression on standardised features; returns a scoring function."""
    x, y = torch.from_numpy(x), torch.from_numpy(y.astype(np.float32))
    mu, sd = x.mean(0), x.std(0) + 1e-6
    lin = torch.nn.Linear(x.shape[1], 1)
    opt = torch.optim.LBFGS(lin.parameters(), max_iter=steps)

    def closure():
        opt.zero_grad()
        loss = torch.nn.functional.binary_cross_entropy_with_logits(lin((x - mu) / sd)[:, 0], y)
        loss = loss + 1e-3 * lin.weight.square().sum()
        loss.backward()
        return loss

    opt.step(closure)
    return lambda z: lin((torch.from_numpy(z) - mu) / sd)[:, 0].detach().numpy()


def main():
    bench = Benchmark(RunPaths("quick").benchmark)
    train = render(bench, bench.scene_ids("train")[:12], 12)
    test = render(bench, bench.scene_ids("val_unseen"), 12)
    print(f"views: fit {len(train[2])}, test {len(test[2])}", flush=True)
    for path in sys.argv[1:]:
        encoder = load_view_encoder(path)
        feats = [encoder.encode(rgb, depth) for rgb, depth, *_ in (train, test)]
        for name, y_fit, y_test in (("door visible", train[2] >= 0.01, test[2] >= 0.01),
                                    ("door in the centre third", train[3], test[3])):
            score = fit_probe(feats[0], y_fit)
            print(f"{path}: {name}: AP {average_precision(score(feats[1]), y_test):.3f} "
                  f"(on the fitted views {average_precision(score(feats[0]), y_fit):.3f}; chance {y_test.mean():.3f})",
                  flush=True)


if __name__ == "__main__":
    main()
