"""Run profiles: one switch sizing all work (smoke for CI, quick for a laptop, full).

The profile comes from the ``DGNAV_PROFILE`` environment variable (default "quick") unless
given explicitly; every notebook reads and writes under ``runs/<profile>/``.
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path

from dgnav.errors import ConfigError

PROFILES = ("smoke", "quick", "full")
ENV_VAR = "DGNAV_PROFILE"


@dataclass(frozen=True)
class Profile:
    name: str
    survey_houses: int  # houses generated for the summary in notebook 01

    def __post_init__(self):
        if self.name not in PROFILES:
            raise ConfigError(f"profile must be one of {PROFILES}, got {self.name!r}")

    def run_dir(self, root: str | Path = "runs") -> Path:
        path = Path(root) / self.name
        path.mkdir(parents=True, exist_ok=True)
        return path


_SIZES = {"smoke": {"survey_houses": 4}, "quick": {"survey_houses": 100}, "full": {"survey_houses": 100}}


def get_profile(name: str | None = None) -> Profile:
    """The named profile, or the one ``DGNAV_PROFILE`` selects (default "quick")."""
    name = name or os.environ.get(ENV_VAR, "quick")
    if name not in PROFILES:
        raise ConfigError(f"{ENV_VAR} / profile must be one of {PROFILES}, got {name!r}")
    return Profile(name, **_SIZES[name])
