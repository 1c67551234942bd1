"""dgnav.profiles is the one home of the per-profile sizes; the components read it."""

import pytest

from dgnav.data.benchmark import BenchmarkConfig
from dgnav.errors import ConfigError
from dgnav.profiles import PROFILES, get_profile
from dgnav.train.view_encoder import ViewTrainConfig
from dgnav.train.waypoints import WaypointTrainConfig


def test_the_components_defaults_are_the_quick_profiles():
    quick = get_profile("quick")
    assert BenchmarkConfig() == BenchmarkConfig.for_profile("quick")
    assert WaypointTrainConfig().epochs == quick.waypoint_epochs
    assert ViewTrainConfig().epochs == quick.view_encoder_epochs


def test_every_reader_takes_the_profiles_sizes_and_refuses_an_unknown_one():
    for name in PROFILES:
        profile = get_profile(name)
        assert BenchmarkConfig.for_profile(name).train_scenes == profile.benchmark.train_scenes
        assert WaypointTrainConfig.for_profile(name, epochs=3).epochs == 3
    for read in (get_profile, BenchmarkConfig.for_profile, WaypointTrainConfig.for_profile,
                 ViewTrainConfig.for_profile):
        with pytest.raises(ConfigError, match="profile"):
            read("huge")


def test_the_profile_comes_from_dgnav_profile_default_quick(monkeypatch):
    """No name: DGNAV_PROFILE picks the profile, "quick" when it is unset; a bad value is an error
    naming the variable."""
    monkeypatch.delenv("DGNAV_PROFILE", raising=False)
    assert get_profile().name == "quick" and get_profile("").name == "quick"
    monkeypatch.setenv("DGNAV_PROFILE", "smoke")
    assert get_profile().name == "smoke" and get_profile("full").name == "full"
    monkeypatch.setenv("DGNAV_PROFILE", "huge")
    with pytest.raises(ConfigError, match="DGNAV_PROFILE must be one of"):
        get_profile()
