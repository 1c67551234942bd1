from dataclasses import replace

import numpy as np
import pytest
import torch

from dgnav.errors import ConfigError
from dgnav.model.planner_inputs import NODE_GHOST, NODE_PAD, NODE_STOP, NODE_VISITED, PlannerInputs
from dgnav.model.policy import DGNavPlanner, PlannerConfig

SMALL = PlannerConfig(hidden=32, heads=4, graph_layers=2, text_layers=1, pano_layers=1, text_dim=12, view_dim=10,
                      dropout=0.0)


def make_inputs(b=2, p=3, g=4, s=2, pad_ghosts=0, seed=0):
    gen = torch.Generator().manual_seed(seed)
    n = 1 + p + g
    node_type = torch.tensor([NODE_STOP] + [NODE_VISITED] * p + [NODE_GHOST] * (g - pad_ghosts)
                             + [NODE_PAD] * pad_ghosts).repeat(b, 1)
    dist = torch.rand(b, n, n, generator=gen) * 20
    dist = (dist + dist.transpose(1, 2)) / 2
    views = torch.randn(b * p, 12, 10, generator=gen)  # each step its own p panoramas
    visited = torch.arange(b * p).reshape(b, p)
    sources = visited[:, :1, None] * 12 + torch.randint(0, p * 12, (b, g, s), generator=gen)
    return PlannerInputs(torch.randn(b, 6, 12, generator=gen), torch.ones(b, 6, dtype=torch.bool), torch.arange(b),
                         views, visited, sources, torch.ones(b, g, s, dtype=torch.bool), node_type,
                         torch.randn(b, n, 7, generator=gen), dist)


def permute(x: PlannerInputs, perm: torch.Tensor) -> PlannerInputs:
    """Reorder the ghosts (tokens 1 + P ...) by ``perm``."""
    p = x.visited_index.shape[1]
    order = torch.cat([torch.arange(1 + p), 1 + p + perm])
    return PlannerInputs(x.words, x.word_valid, x.step_group, x.views, x.visited_index, x.ghost_sources[:, perm],
                         x.ghost_source_valid[:, perm], x.node_type[:, order], x.pos_features[:, order],
                         x.dist_m[:, order][:, :, order])


def test_only_stop_and_ghosts_can_be_chosen():
    torch.manual_seed(0)
    x = make_inputs(pad_ghosts=1)
    logits = DGNavPlanner(SMALL).eval()(x)["logits"]
    assert torch.isfinite(logits[:, 0]).all()
    assert torch.isinf(logits[:, 1:4]).all()  # visited
    assert torch.isfinite(logits[:, 4:7]).all() and torch.isinf(logits[:, 7]).all()  # ghosts, padding


@pytest.mark.parametrize("preset", ["dgnav", "baseline"])
def test_permutation_equivariance_over_ghost_order(preset):
    torch.manual_seed(1)
    model = DGNavPlanner(PlannerConfig.preset(preset, **{k: v for k, v in SMALL.to_dict().items()
                                                          if k not in ("use_esem", "use_einst")})).eval()
    x = make_inputs()
    perm = torch.tensor([2, 0, 3, 1])
    a = model(x)["logits"]
    b = model(permute(x, perm))["logits"]
    assert torch.allclose(b[:, 4:], a[:, 4:][:, perm], atol=1e-5)
    assert torch.allclose(b[:, 0], a[:, 0], atol=1e-5)


def test_padding_never_receives_attention_and_does_not_change_outputs():
    torch.manual_seed(2)
    model = DGNavPlanner(SMALL).eval()
    x = make_inputs(pad_ghosts=2)
    out = model(x, return_maps=True)
    for layer in out["maps"]:
        assert torch.all(layer["attention"][..., -2:] == 0)
        assert torch.allclose(layer["attention"].sum(-1), torch.ones(()))
        assert set(layer) == {"attention", "E_geo", "E_sem", "E_inst", "E"}
    y = make_inputs(pad_ghosts=2)
    y.pos_features[:, -2:] += 100.0  # garbage in the padding slots
    y.dist_m[:, -2:, :] = 1e3
    y.dist_m[:, :, -2:] = 1e3
    assert torch.allclose(model(y)["logits"][:, :-2], out["logits"][:, :-2], atol=1e-5)


def test_omegas_have_their_own_parameter_group():
    model = DGNavPlanner(SMALL)
    groups = model.param_groups(1e-4, 1e-3)
    assert [g["lr"] for g in groups] == [1e-4, 1e-3]
    assert len(groups[1]["params"]) == SMALL.graph_layers
    n = sum(p.numel() for g in groups for p in g["params"])
    assert n == model.num_parameters()
    assert all(torch.allclose(o, torch.full((2,), 0.1)) for o in model.graph.omegas())


def test_gradients_reach_every_trainable_part():
    torch.manual_seed(0)
    model = DGNavPlanner(SMALL)
    out = model(make_inputs())["logits"]
    torch.log_softmax(out, -1)[:, 4].sum().neg().backward()
    trainable = [(name, p) for name, p in model.named_parameters() if p.requires_grad]
    assert sum(p.numel() for _, p in trainable) == model.num_parameters()  # nothing frozen in this preset
    no_grad = [name for name, p in trainable if p.grad is None or not torch.any(p.grad != 0)]
    assert no_grad == []  # e.g. a detached input part, an unused layer, the omegas, the STOP token
    assert all(torch.isfinite(p.grad).all() for _, p in trainable)


def test_presets_and_validation():
    assert PlannerConfig.preset("paper").hidden == 768
    base = PlannerConfig.preset("baseline")
    assert not base.use_esem and not base.use_einst
    with pytest.raises(ConfigError, match="hidden"):
        PlannerConfig(hidden=30, heads=4)
    with pytest.raises(ConfigError, match="preset"):
        PlannerConfig.preset("huge")


def test_shared_group_inputs_equal_per_step_copies():
    """Two steps of one rollout: storing its panoramas and words once gives the same logits."""
    from dgnav.model.batch import StepRecord, collate

    torch.manual_seed(5)
    model = DGNavPlanner(SMALL).eval()
    rng = np.random.default_rng(0)

    def rec(p, g):
        n = 1 + p + g
        return StepRecord(p, list(range(g)), [[k] for k in range(g)], rng.normal(size=(n, 7)).astype("f4"),
                          rng.uniform(0, 9, (n, n)).astype("f4"), label=1 + p)

    views, words = rng.normal(size=(3, 12, 10)).astype("f4"), rng.normal(size=(4, 12)).astype("f4")
    records = [rec(2, 2), rec(3, 1)]
    shared, _ = collate(records, {7: views}, {7: words}, groups=[7, 7])
    copies, _ = collate(records, [views, views], [words, words])
    assert shared.views.shape[0] == 3 and copies.views.shape[0] == 6
    assert torch.allclose(model(shared)["logits"], model(copies)["logits"], atol=1e-5)


def test_episode_cache_gives_the_uncached_scores():
    """A policy's cache encodes the instruction once and each panorama once; scores are unchanged."""
    from dgnav.model.batch import StepRecord, collate

    torch.manual_seed(3)
    model = DGNavPlanner(SMALL).eval()
    rng = np.random.default_rng(0)
    words = rng.normal(size=(6, 12)).astype(np.float32)
    views = rng.normal(size=(4, 12, 10)).astype(np.float32)
    cache = {}
    for p in range(1, 5):  # step p: p visited panoramas, 3 ghosts
        n = 1 + p + 3
        record = StepRecord(p, [0, 1, 2], [[0], [p * 12 - 1], [5, 6]], rng.normal(size=(n, 7)).astype(np.float32),
                            rng.uniform(0, 9, size=(n, n)).astype(np.float32))
        x, _ = collate([record], [views[:p]], [words])
        with torch.no_grad():
            cached = model(x, cache=cache)["logits"]
            fresh = model(x)["logits"]
        assert torch.allclose(cached, fresh, atol=1e-5)
        assert cache["pano"].shape[0] == p


def test_metric_positions_rescale_distances_and_drop_the_bearing_at_the_own_place():
    from dgnav.model.planner_inputs import metric_positions

    pos = torch.zeros(1, 4, 7)  # STOP, the current node (1 mm away), a ghost 1.5 m away, padding
    pos[0, 1] = torch.tensor([0.6, -0.8, 0.0, 1.0, 0.001 / 30, 0.0, 0.2])  # bearing = -heading: a world heading
    pos[0, 2] = torch.tensor([1.0, 0.0, 0.0, 1.0, 1.5 / 30, 2.4 / 30, 0.0])
    out = metric_positions(pos)
    assert out[0, 1, :2].tolist() == [0.0, 0.0] and out[0, 1, 6] == pytest.approx(0.2)
    assert out[0, 2].tolist() == pytest.approx([1.0, 0.0, 0.0, 1.0, 0.5, 0.8, 0.0])  # 1.5 m / 3, 2.4 m / 3
    assert not out[0, [0, 3]].any() and pos[0, 1, 0] == pytest.approx(0.6)  # the input is left as it was


def test_metric_positions_make_the_planner_blind_to_the_world_heading_at_the_own_place():
    torch.manual_seed(6)
    plain = DGNavPlanner(SMALL).eval()
    metric = DGNavPlanner(replace(SMALL, metric_positions=True)).eval()
    metric.load_state_dict(plain.state_dict())  # no new weights
    x = make_inputs()
    x.pos_features[:, 1, 4:6] = 0.0  # visited node 1 is the agent's own place
    turned = make_inputs()
    turned.pos_features[:, 1, 4:6] = 0.0
    turned.pos_features[:, 1, :2] = torch.tensor([0.0, -1.0])  # the same place, another world heading
    assert torch.allclose(metric(x)["logits"], metric(turned)["logits"], atol=1e-6, equal_nan=True)
    assert not torch.allclose(plain(x)["logits"][:, 4:], plain(turned)["logits"][:, 4:], atol=1e-4)
    assert "metric_positions" not in SMALL.to_dict() and metric.config.to_dict()["metric_positions"] is True


def test_each_step_of_a_mixed_batch_scores_as_it_does_alone():
    """Steps of two rollouts (instructions of 3 and 5 words, 1 and 3 panoramas, 2 and 1 ghosts) in one
    padded batch: each step reads its own group's words, mask and pooled words, so its STOP and
    ghost scores are the ones it gets in a batch of its own."""
    from dgnav.model.batch import StepRecord, collate

    torch.manual_seed(4)
    model = DGNavPlanner(SMALL).eval()
    rng = np.random.default_rng(1)

    def rec(p, g):
        n = 1 + p + g
        return StepRecord(p, list(range(g)), [[k, p * 12 - 1] for k in range(g)], rng.normal(size=(n, 7)).astype("f4"),
                          rng.uniform(0, 9, (n, n)).astype("f4"))

    records = [rec(1, 2), rec(3, 1)]
    views = [rng.normal(size=(p, 12, 10)).astype("f4") for p in (1, 3)]
    words = [rng.normal(size=(L, 12)).astype("f4") for L in (3, 5)]
    with torch.no_grad():
        both = model(collate(records, views, words)[0])["logits"]  # padded: STOP, 3 visited, 2 ghosts
        alone = [model(collate([r], [v], [w])[0])["logits"][0] for r, v, w in zip(records, views, words)]
    assert torch.allclose(both[0, [0, 4, 5]], alone[0][[0, 2, 3]], atol=1e-5)
    assert torch.allclose(both[1, [0, 4]], alone[1][[0, 4]], atol=1e-5)


def test_config_bounds():
    """hidden even and divisible by heads; dropout in [0, 1), geo_dropout_p in [0, 1]; zero text or
    panorama layers are allowed (the projections alone) and give a working planner."""
    for bad in ({"hidden": 9, "heads": 3}, {"dropout": 1.0}, {"geo_dropout_p": 1.5}, {"text_layers": -1}):
        with pytest.raises(ConfigError):
            replace(SMALL, **bad)
    assert replace(SMALL, geo_dropout_p=1.0).geo_dropout_p == 1.0
    bare = DGNavPlanner(replace(SMALL, text_layers=0, pano_layers=0)).eval()
    assert bare.text is None and torch.isfinite(bare(make_inputs())["logits"][:, 0]).all()
