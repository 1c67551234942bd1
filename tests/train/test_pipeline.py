import shutil

import torch

from dgnav.model.object_tags import TAG_NAMES
from dgnav.model.view_encoder import load_view_encoder
from dgnav.train.pipeline import RunPaths, object_tag_sources


def test_object_tag_sources_are_the_runs_view_encoder_and_the_tag_names_words(models, tmp_path):
    (tmp_path / "smoke" / "view_encoder").mkdir(parents=True)
    shutil.copy(models[1], tmp_path / "smoke" / "view_encoder" / "view_encoder.pt")
    paths = RunPaths("smoke", root=tmp_path)
    encoder, names = object_tag_sources(paths, text_layer=0)
    assert torch.equal(encoder.category_head.weight, load_view_encoder(models[1]).category_head.weight)
    assert names.shape == (len(TAG_NAMES), 384)
    desk, armchair = TAG_NAMES.index("desk"), TAG_NAMES.index("armchair")
    cos = torch.nn.functional.normalize(names, dim=-1) @ torch.nn.functional.normalize(names, dim=-1).T
    assert cos[desk, armchair] < 0.9  # distinct names, distinct features
