"""Strict checks of the YAML specs (campaigns, sweeps): one error type and the checks every spec
loader shares. A loader reads each key through these so that an unknown key, a wrong type or a
bad value fails at load time with a message that names the key (``where``)."""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import Any

__all__ = ["NAME_CHARS", "SpecError", "check_mapping", "check_name", "check_number"]

#: the characters of a name (of a set, filter, trial …); a loader may allow more
NAME_CHARS = frozenset("abcdefghijklmnopqrstuvwxyzABCDEFGHIJKLMNOPQRSTUVWXYZ0123456789_-")


class SpecError(ValueError):
    """A spec or a command-line selection is malformed; the message names the key. ``argument`` is
    the command-line argument it is about (the spec file unless the message starts with an option)."""

    @property
    def argument(self) -> str:
        msg = str(self)
        if msg.startswith("--"):
            return msg.split(" ", 1)[0].rstrip(":")
        return "SPEC.yaml"

    @property
    def message(self) -> str:
        msg = str(self)
        return msg.split(" ", 1)[1].lstrip(": ") if msg.startswith("--") and " " in msg else msg


def check_mapping(data: Any, where: str, allowed: Sequence[str]) -> Mapping[str, Any]:
    """`data` itself if it is a mapping whose keys are all in `allowed`."""
    if not isinstance(data, Mapping):
        raise SpecError(f"{where} must be a mapping, got {type(data).__name__}")
    for key in data:
        if key not in allowed:
            raise SpecError(f"{where}: unknown key {key!r} (known keys: {', '.join(allowed)})")
    return data


def check_name(value: Any, where: str, *, dots: bool = False) -> str:
    """`value` if it is a non-empty name of letters, digits, '_' and '-' (and '.' but not first,
    with ``dots``)."""
    chars = NAME_CHARS | {"."} if dots else NAME_CHARS
    if not isinstance(value, str) or not value or not set(value) <= chars or value.startswith("."):
        allowed = "letters, digits, '_', '-' or '.'" if dots else "letters, digits, '_' or '-'"
        raise SpecError(f"{where} must be a name of {allowed}, got {value!r}")
    return value


def check_number(value: Any, where: str) -> float:
    """`value` as a float if it is an int or a float (not a bool) and not NaN (±inf passes)."""
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise SpecError(f"{where} must be a number, got {value!r}")
    x = float(value)
    if math.isnan(x):
        raise SpecError(f"{where} must be a number, got NaN")
    return x
