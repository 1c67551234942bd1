"""dgnav.validation: what a stored config and a new one disagree on."""

from dgnav.validation import differing_keys


def test_differing_keys_names_each_nested_key_that_differs_or_only_one_side_holds():
    a = {"lr": 1e-3, "model": {"hidden": 16, "heads": 2}, "data": "x", "seed": 0}
    b = {"lr": 1e-3, "model": {"hidden": 32, "heads": 2, "layers": 1}, "data": {"sha": "y"}, "new": 1, "seed": 0}
    assert differing_keys(a, b) == ["model.hidden", "model.layers", "data", "new"]
    assert differing_keys(a, dict(a)) == []
    assert differing_keys(1, 2) == ["(the whole config)"]
