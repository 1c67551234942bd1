"""Type checks for the frozen configs: a value read from YAML must have its field's annotated type.

A run config comes from a YAML file, where ``hidden: "128"``, ``epochs: 2.5``, ``use_esem: "no"``
or ``lr: .inf`` parse without complaint; :func:`check_field_types`, called first in a config's
``__post_init__``, turns each into a :class:`~dgnav.errors.ConfigError` naming the field.
:func:`differing_keys` names what a stored config and a new one disagree on, for the errors that
refuse a run or evaluation folder written with another config.
"""

from __future__ import annotations

import functools
import math
import numbers
import types
import typing
from dataclasses import fields, is_dataclass

from dgnav.errors import ConfigError


@functools.cache
def _hints(cls) -> dict:
    return typing.get_type_hints(cls)


def _fits(value, kind) -> bool:
    """Whether ``value`` is of the annotated type ``kind``: int (not bool), float (a finite real,
    not bool), bool, str, a dataclass, ``X | None``; other annotations are not checked."""
    if typing.get_origin(kind) in (types.UnionType, typing.Union):
        return any(_fits(value, k) for k in typing.get_args(kind))
    if kind is type(None):
        return value is None
    if kind is bool:
        return isinstance(value, bool)
    if kind is int:
        return isinstance(value, numbers.Integral) and not isinstance(value, bool)
    if kind is float:
        return isinstance(value, numbers.Real) and not isinstance(value, bool) and math.isfinite(value)
    if kind is str:
        return isinstance(value, str)
    if isinstance(kind, type) and is_dataclass(kind):
        return isinstance(value, kind)
    return True


def check_field_types(config) -> None:
    """A :class:`ConfigError` naming ``<Class>.<field>``, its value and the type it needs, for the
    first field of the dataclass instance ``config`` whose value is not of its annotated type."""
    cls = type(config)
    hints = _hints(cls)
    for f in fields(config):
        value, kind = getattr(config, f.name), hints[f.name]
        if not _fits(value, kind):
            need = "a finite number" if kind is float else getattr(kind, "__name__", str(kind))
            raise ConfigError(f"{cls.__name__}.{f.name} must be {need}, got {value!r} ({type(value).__name__})")


def differing_keys(a, b, where: str = "") -> list[str]:
    """The dotted keys at which two nested dicts differ (a key only one holds counts), in order."""
    if not (isinstance(a, dict) and isinstance(b, dict)):
        return [] if a == b else [where or "(the whole config)"]
    out = []
    for k in list(a) + [k for k in b if k not in a]:
        name = f"{where}.{k}" if where else str(k)
        out += differing_keys(a[k], b[k], name) if k in a and k in b else [name]
    return out
