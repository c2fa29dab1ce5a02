"""Numeric settings checked against a table of ranges, and read from plain dicts: shared by the config records."""

from __future__ import annotations

import dataclasses
import math

from npc_ga.errors import ConfigError

# name: (low, high, low_open): the allowed values are [low, high], or (low, high] when low_open


def check_ranges(prefix: str, record, ranges: dict, integers: tuple = ()) -> None:
    """Raise ConfigError naming '<prefix>.<name>' for the first field of `record` outside its range in `ranges`."""
    for name, (low, high, low_open) in ranges.items():
        value = getattr(record, name)
        if name in integers:
            allowed = f"an integer in [{low}, {high}]"
            ok = isinstance(value, int) and not isinstance(value, bool)
        else:
            allowed = f"a finite number in {'(' if low_open else '['}{low}, {high}]"
            ok = isinstance(value, (int, float)) and not isinstance(value, bool)
        if not ok or not math.isfinite(value) or value > high or value < low or (low_open and value == low):
            raise ConfigError(f"{prefix}.{name}", value, allowed)


def record_from_dict(cls, prefix: str, data, ranges: dict, integers: tuple = ()):
    """Build the frozen record `cls` from a plain dict; missing keys keep their defaults.

    Whole floats of integer fields become ints (YAML and ROS may hand over 500.0)
    and ints of float fields become floats (so that to_dict is typed the same
    after a round trip).

    Raises:
        ConfigError: an unknown key or a bad value, named '<prefix>.<key>'.
    """
    if not isinstance(data, dict):
        raise ConfigError(prefix, data, "a mapping of setting names to values")
    known = {f.name for f in dataclasses.fields(cls)}
    values = {}
    for key, value in data.items():
        if key not in known:
            raise ConfigError(f"{prefix}.{key}", value, f"a known key, one of {sorted(known)}")
        if key in integers and isinstance(value, float) and value.is_integer():
            value = int(value)
        elif key in ranges and key not in integers and isinstance(value, int) and not isinstance(value, bool):
            value = float(value)
        values[key] = value
    return cls(**values)
