import hashlib

import numpy as np
import pytest
import torch

from dgnav.errors import ConfigError
from dgnav.model.encoders import InstructionCache, InstructionEncoder, InstructionEncoderConfig, bundled_minilm_path

TEXTS = ["Walk past the red sofa and stop at the second door on the left.", "Turn right.",
         "Go down the hallway, enter the kitchen and wait by the white fridge."]


@pytest.fixture(scope="module")
def encoder():
    return InstructionEncoder()


@pytest.mark.slow
def test_minilm_features_equal_a_direct_transformers_call(encoder):
    from transformers import AutoModel, AutoTokenizer

    path = bundled_minilm_path()
    tok = AutoTokenizer.from_pretrained(path, local_files_only=True)
    model = AutoModel.from_pretrained(path, local_files_only=True).eval()
    ours = encoder.encode(TEXTS)
    for text, enc in zip(TEXTS, ours):
        batch = tok(text, return_tensors="pt")
        with torch.no_grad():
            ref = model(**batch).last_hidden_state[0].numpy()
        assert enc.words.shape == ref.shape == (batch["input_ids"].shape[1], 384)
        assert np.allclose(enc.words, ref, atol=1e-4)  # padding in our batch changes nothing
    assert encoder.feature_dim == 384
    assert not any(p.requires_grad for p in encoder.model.parameters())


@pytest.mark.slow
def test_cache_encodes_each_text_once(encoder, tmp_path, monkeypatch):
    cache = InstructionCache(encoder, tmp_path)
    first = cache.get_many(TEXTS + TEXTS[:1])
    assert len(list(tmp_path.rglob("*.npy"))) == 3
    monkeypatch.setattr(encoder, "encode", lambda *a, **k: pytest.fail("re-encoded a cached instruction"))
    again = cache.get_many(TEXTS)
    for a, b in zip(first, again):
        assert np.array_equal(a.words, b.words) and a.mask.all()
    assert np.allclose(first[0].words, encoder.__class__.encode(encoder, TEXTS[:1])[0].words, atol=2e-2)


@pytest.mark.slow
def test_an_unreadable_cache_entry_is_encoded_again(encoder, tmp_path):
    cache = InstructionCache(encoder, tmp_path)
    first = cache.get_many(TEXTS)
    emptied = cache._path(encoder.cache_key(TEXTS[1]))
    emptied.write_bytes(b"")  # what a power loss can leave of an entry that was not fsynced
    again = cache.get_many(TEXTS)
    for a, b in zip(first, again):  # the re-encoded one alone, not padded in a batch: to float16 precision
        assert a.words.shape == b.words.shape and np.allclose(a.words, b.words, atol=2e-2)
    assert np.array_equal(np.load(emptied).astype(np.float32), again[1].words)  # and stored again


@pytest.mark.slow
def test_cached_instructions_need_no_model(encoder, tmp_path):
    InstructionCache(encoder, tmp_path).get_many(TEXTS)
    fresh = InstructionEncoder()  # as an evaluation worker builds it
    words = InstructionCache(fresh, tmp_path).get_many(TEXTS)
    assert "model" not in vars(fresh) and "tokenizer" not in vars(fresh)  # never loaded
    assert [w.words.shape for w in words] == [(len(encoder.tokenizer(t)["input_ids"]), 384) for t in TEXTS]
    assert fresh.cache_key(TEXTS[0]) == encoder.cache_key(TEXTS[0])


def test_a_model_folder_without_its_config_is_refused(tmp_path):
    with pytest.raises(ConfigError, match="config.json"):
        InstructionEncoder(InstructionEncoderConfig(model_path=str(tmp_path)))
    (tmp_path / "config.json").write_text('{"hidden_size": 384}')
    with pytest.raises(ConfigError, match="num_hidden_layers"):
        InstructionEncoder(InstructionEncoderConfig(model_path=str(tmp_path)))


@pytest.mark.slow
def test_layer_picks_the_hidden_state_and_keys_the_cache(encoder, tmp_path):
    from transformers import AutoModel, AutoTokenizer

    path = bundled_minilm_path()
    tok = AutoTokenizer.from_pretrained(path, local_files_only=True)
    model = AutoModel.from_pretrained(path, local_files_only=True).eval()
    batch = tok(TEXTS[0], return_tensors="pt")
    with torch.no_grad():
        states = model(**batch, output_hidden_states=True).hidden_states  # embeddings + 6 layers
    first = InstructionEncoder(InstructionEncoderConfig(layer=0))
    assert np.allclose(first.encode(TEXTS[:1])[0].words, states[0][0].numpy(), atol=1e-5)
    assert len(first.model.encoder.layer) == 0  # the layers above the one asked for are not run
    third = InstructionEncoder(InstructionEncoderConfig(layer=3))
    assert len(third.model.encoder.layer) == 3
    assert np.allclose(third.encode(TEXTS[:1])[0].words, states[3][0].numpy(), atol=1e-5)
    assert np.allclose(InstructionEncoder(InstructionEncoderConfig(layer=6)).encode(TEXTS[:1])[0].words,
                       encoder.encode(TEXTS[:1])[0].words, atol=1e-6)  # 6 is the last layer, as -1
    assert first.cache_key(TEXTS[0]) != encoder.cache_key(TEXTS[0])
    cached = InstructionCache(first, tmp_path).get(TEXTS[0]).words
    assert np.allclose(cached, states[0][0].numpy(), atol=2e-2)  # float16 on disk
    with pytest.raises(ConfigError, match="has 6 layers"):
        InstructionEncoder(InstructionEncoderConfig(layer=7))


def test_config_validation(tmp_path):
    with pytest.raises(ConfigError, match="not a folder"):
        InstructionEncoderConfig(model_path=str(tmp_path / "missing"))
    with pytest.raises(ConfigError, match="max_tokens"):
        InstructionEncoderConfig(max_tokens=2)
    with pytest.raises(ConfigError, match="layer"):
        InstructionEncoderConfig(layer=-2)


def test_token_spans_index_the_word_pieces_of_each_clause(encoder):
    text = "Face right, then go left. Exit the kitchen and go into the bedroom."
    spans = encoder.token_spans(text, [(0, 10), (17, 24), (26, 66)])
    pieces = encoder.tokenizer.convert_ids_to_tokens(encoder.tokenizer(text)["input_ids"])  # [CLS] ... [SEP]
    assert len(pieces) == len(encoder.encode([text])[0].words)  # the features' indexing
    assert [pieces[a:b] for a, b in spans] == [["face", "right"], ["go", "left"],
                                               ["exit", "the", "kitchen", "and", "go", "into", "the", "bedroom"]]
    short = InstructionEncoder(InstructionEncoderConfig(max_tokens=6))
    assert short.token_spans(text, [(0, 10), (26, 66)]).tolist() == [[1, 3], [-1, -1]]  # cut off by truncation


def test_token_spans_of_many_texts_are_each_texts_own(encoder):
    """Batched tokenization and the vectorised span search (across batch boundaries, any number of
    spans) give what the tokenizer's offsets give one text and one span at a time."""
    texts = ["Face right, then go left.", "Exit the kitchen and go into the bedroom.", "Stop.", "Walk past the sofa."]
    spans = [[(0, 10), (17, 24)], [(0, 16), (21, 40), (100, 120)], [], [(5, 18)]]
    many = encoder.token_spans_many(texts, spans, batch_size=3)
    for text, sp, got in zip(texts, spans, many):
        offsets = np.asarray(encoder.tokenizer(text, return_offsets_mapping=True)["offset_mapping"]).reshape(-1, 2)
        want = []
        for a, b in sp:  # the first and last real word piece inside [a, b)
            inside = [k for k, (s0, s1) in enumerate(offsets) if s1 > s0 and s0 >= a and s1 <= b]
            want.append([inside[0], inside[-1] + 1] if inside else [-1, -1])
        assert got.shape == (len(sp), 2) and got.tolist() == want
    assert many[1][2].tolist() == [-1, -1]  # a span past the text's end holds no word piece


def test_cache_keys_name_the_model_the_token_cap_and_any_layer_below_the_last(tmp_path):
    """sha256("<model>|<max_tokens>|<text>") at the last layer (the keys from before layers could be
    picked, so old caches stay valid) and sha256("<model>|<max_tokens>|layer<k>|<text>") below it: an
    instruction cached at one layer or token cap is never served at another. A model folder with only
    its config.json is enough (nothing is loaded for a key)."""
    (tmp_path / "config.json").write_text('{"hidden_size": 8, "num_hidden_layers": 2}')
    path = str(tmp_path)

    def key(**kw):
        return InstructionEncoder(InstructionEncoderConfig(model_path=path, **kw)).cache_key("Turn left.")

    def sha(s):
        return hashlib.sha256(s.encode()).hexdigest()

    assert key() == key(layer=2) == sha(f"{path}|200|Turn left.")
    assert key(layer=0) == sha(f"{path}|200|layer0|Turn left.") and key(layer=1) == sha(f"{path}|200|layer1|Turn left.")
    assert key(max_tokens=50) == sha(f"{path}|50|Turn left.")
