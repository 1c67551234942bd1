"""Exception types of dgnav.

Every error caused by bad input (a malformed file, an impossible configuration, a scene with
no path) is one of these, and its message names the file, episode, field or scene involved.
"""


class DgnavError(Exception):
    """Base class of every error dgnav raises on purpose."""


class ConfigError(DgnavError, ValueError):
    """A configuration value is invalid; the message names the field."""


class DatasetError(DgnavError):
    """An episode or dataset file is malformed; the message names file, episode and field."""


class SceneError(DgnavError):
    """A scene is invalid or a query on it cannot be answered (e.g. no path exists)."""
