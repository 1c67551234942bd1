import numpy as np
import pytest
import torch

from dgnav.data.view_labels import view_labels
from dgnav.errors import ConfigError
from dgnav.model.view_encoder import EncodeMemo, ViewEncoder, ViewEncoderConfig, pretraining_loss
from dgnav.sim import semantics
from dgnav.sim.world import World, WorldConfig
from tests.conftest import make_box_object, make_scene


def test_features_heads_and_loss():
    torch.manual_seed(0)
    model = ViewEncoder(ViewEncoderConfig(channels=(8, 16), feature_dim=12))
    rgb = torch.randint(0, 255, (5, 32, 32, 3), dtype=torch.uint8)
    depth = torch.rand(5, 32, 32) * 20
    f = model(rgb, depth)
    assert f.shape == (5, 12)
    heads = model.heads(f)
    assert heads["categories"].shape == (5, 18) and heads["colors"].shape == (5, 11) and heads["room"].shape == (5, 8)
    loss = pretraining_loss(heads, torch.zeros(5, 18), torch.zeros(5, 11), torch.zeros(5, dtype=torch.long))
    assert torch.isfinite(loss) and loss > 0
    enc = model.encode(rgb.numpy(), depth.numpy(), batch_size=2)
    assert enc.shape == (5, 12) and model.training  # encode() restores the mode
    assert np.allclose(enc, model.eval()(rgb, depth).detach().numpy(), atol=1e-5)


def test_labels_of_a_view_facing_a_red_cabinet():
    scene = make_scene(objects=[make_box_object(0, (3.0, 2.0), half=(0.4, 0.4, 0.8))])  # a red cabinet
    with World(scene, WorldConfig(resolution_px=32)) as world:
        views = world.render_panorama((1.5, 2.0), 0.0)
    cats, cols, room = view_labels(views, scene, (1.5, 2.0))
    cabinet = semantics.OBJECT_CATEGORIES.index("cabinet")
    red = list(semantics.COLORS).index("red")
    assert cats[0, cabinet] and cols[0, red]  # view 0 looks at it
    assert not cats[6].any() and not cols[6].any()  # view 6 looks away
    assert room == semantics.ROOM_TYPES.index("living room")


def test_config_validation():
    with pytest.raises(ConfigError):
        ViewEncoderConfig(channels=())
    assert ViewEncoderConfig.from_dict(ViewEncoderConfig().to_dict()) == ViewEncoderConfig()


def test_the_encode_memo_gives_the_encoders_features_and_encodes_a_panorama_once():
    encoder = ViewEncoder(ViewEncoderConfig(channels=(4, 8), feature_dim=6)).eval()
    rng = np.random.default_rng(0)
    rgb = rng.integers(0, 256, (3, 2, 12, 12, 3), dtype=np.uint8)  # three panoramas of 2 views
    depth = rng.uniform(0, 5, (3, 2, 12, 12)).astype(np.float32)
    memo = EncodeMemo(encoder, size=2)
    for k in (0, 1, 0, 2, 1):  # 1 is evicted by 2 (two kept), then encoded again
        out = memo.encode(rgb[k], depth[k])
        assert np.array_equal(out, encoder.encode(rgb[k], depth[k]))
        out[:] = 0  # a copy: the memo is untouched
    assert memo.hits == 1
    assert EncodeMemo(encoder, size=0).encode(rgb[0], depth[0]).shape == (2, 6)
