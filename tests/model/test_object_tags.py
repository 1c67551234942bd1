from dataclasses import replace
from types import SimpleNamespace

import numpy as np
import pytest
import torch
from torch import nn

from dgnav.errors import ConfigError
from dgnav.model.object_tags import TAG_NAMES, ObjectTags, name_words
from dgnav.model.policy import DGNavPlanner
from tests.model.test_policy import SMALL, make_inputs

T = len(TAG_NAMES)
DESK, GREY = TAG_NAMES.index("desk"), TAG_NAMES.index("grey")


def view_encoder(view_dim: int, on: float = 20.0):
    """Heads that see tag k (p ~ 1) exactly when view feature k is 1 (a feature row is one-hot)."""
    cat, col = nn.Linear(view_dim, 18), nn.Linear(view_dim, 11)
    with torch.no_grad():
        weight = torch.eye(T, view_dim) * on  # view_dim >= T
        cat.weight.copy_(weight[:18]), col.weight.copy_(weight[18:])
        cat.bias.fill_(-on / 2), col.bias.fill_(-on / 2)
    return SimpleNamespace(category_head=cat, color_head=col)


def loaded_tags(dim: int = 32) -> ObjectTags:
    tags = ObjectTags(dim, dim, 8)
    tags.load(view_encoder(dim), torch.eye(T, dim) * 3.0)  # name features are normalised on load
    return tags


def test_a_named_tag_is_found_with_where_it_is_named():
    tags = loaded_tags()
    words = torch.randn(1, 6, 32) * 0.01
    words[0, 4] = torch.eye(T, 32)[DESK]  # "desk" is the 5th of 6 words
    words[0, 1] = torch.eye(T, 32)[GREY] * 0.8 + torch.eye(T, 32)[0] * 0.6  # cos 0.8 with grey: ramps in
    m, r = tags.named(words, torch.ones(1, 6, dtype=torch.bool))
    assert m[0, DESK] == pytest.approx(1.0) and r[0, DESK] == pytest.approx(4 / 5)
    assert m[0, GREY] == pytest.approx((0.8 - 0.6) / 0.3, abs=1e-4) and r[0, GREY] == pytest.approx(1 / 5)
    others = [k for k in range(T) if k not in (DESK, GREY, 0)]
    assert m[0, others].abs().max() == 0
    valid = torch.ones(1, 6, dtype=torch.bool)
    valid[0, 4:] = False  # a padded "desk" is not named
    assert tags.named(words, valid)[0][0, DESK] == 0


def test_tokens_get_what_their_views_show_and_which_of_it_is_named():
    tags = loaded_tags()
    views = torch.zeros(1, 12, 32)
    views[0, 0, DESK] = 1.0  # view 0 shows a desk, view 1 something grey, the rest nothing
    views[0, 1, GREY] = 1.0
    visited = torch.zeros(1, 1, dtype=torch.long)
    sources = torch.tensor([[[0, 0], [1, 5]]])  # ghost 0: view 0; ghost 1: views 1 and 5
    valid = torch.tensor([[[True, False], [True, True]]])
    m = torch.zeros(1, T)
    m[0, DESK] = 1.0
    r = torch.full((1, T), 0.5)
    f = tags.features(views, visited, sources, valid, m, r)  # (1, 1 + 1 + 2, 3T)
    assert f.shape == (1, 4, 3 * T)
    assert f[0, 0].abs().max() == 0  # STOP
    assert f[0, 1, DESK] == pytest.approx(1 / 12, abs=1e-3)  # the visited node: its 12 views' mean
    assert f[0, 2, DESK] == pytest.approx(1.0, abs=1e-3) and f[0, 2, T + DESK] == pytest.approx(1.0, abs=1e-3)
    assert f[0, 2, 2 * T + DESK] == pytest.approx(0.5, abs=1e-3)
    assert f[0, 3, GREY] == pytest.approx(0.5, abs=1e-3) and f[0, 3, T:].abs().max() < 1e-3  # grey is not named


def test_name_words_leave_out_cls_and_sep():
    encoded = [np.stack([np.full(4, 9.0), np.full(4, float(k)), np.full(4, k + 2.0), np.full(4, -9.0)])
               for k in range(T)]
    assert torch.allclose(name_words(encoded)[3], torch.full((4,), 4.0))
    with pytest.raises(ValueError):
        name_words(encoded[:-1])


def test_a_new_planner_scores_as_without_tags_and_the_tags_are_saved():
    cfg = replace(SMALL, view_dim=32)
    torch.manual_seed(0)
    plain = DGNavPlanner(cfg).eval()
    tagged = DGNavPlanner(replace(cfg, object_tags=True)).eval()
    missing = tagged.load_state_dict(plain.state_dict(), strict=False).missing_keys
    assert sorted(missing) == ["tags.head_bias", "tags.head_weight", "tags.name_words", "tags.proj.bias",
                               "tags.proj.weight"]
    tagged.tags.load(view_encoder(32), torch.randn(T, cfg.text_dim))
    x = make_inputs()
    x.views = torch.randn(len(x.views), 12, 32)
    assert torch.allclose(tagged(x)["logits"], plain(x)["logits"])
    with torch.no_grad():
        tagged.tags.proj.weight.normal_()
    assert not torch.allclose(tagged(x)["logits"], plain(x)["logits"])
    again = DGNavPlanner(replace(cfg, object_tags=True))
    again.load_state_dict(tagged.state_dict())  # strict: the frozen heads travel with the planner
    assert torch.equal(again.tags.head_weight, tagged.tags.head_weight)
    assert "object_tags" not in cfg.to_dict() and replace(cfg, object_tags=True).to_dict()["object_tags"]
    assert [n for n, _ in tagged.tags.named_parameters()] == ["proj.weight", "proj.bias"]  # the rest is frozen


def test_training_a_tagged_planner_needs_its_tag_sources(tmp_path):
    from dgnav.train.planner import PlannerTrainConfig, train_planner

    cfg = PlannerTrainConfig(planner=replace(SMALL, object_tags=True), epochs=1)
    with pytest.raises(ConfigError, match="tags_from"):
        train_planner(None, None, tmp_path, cfg, progress=False)
