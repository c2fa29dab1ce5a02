"""Operator registries: name -> function plus the parameters the config may set."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

from npc_ga.errors import ConfigError


@dataclass(frozen=True)
class Param:
    """One operator parameter: its default, a check and the allowed range in words."""

    default: Any
    check: Callable[[Any], bool]
    allowed: str


@dataclass(frozen=True)
class Operator:
    """A registered operator: the function, its parameters, and extra role data."""

    name: str
    func: Callable
    params: dict[str, Param] = field(default_factory=dict)
    partner: str = "mate"  # crossover only: 'mate' (a second roulette parent) or 'base'

    def resolve(self, given: dict, field_name: str) -> dict:
        """Return the full parameter dict: defaults filled in, every value checked.

        Args:
            given: parameters from the config (may be partial).
            field_name: config path used in error messages, e.g. 'ga.crossover'.

        Returns:
            A new dict with one entry per declared parameter.

        Raises:
            ConfigError: for an unknown parameter or a value outside its range.
        """
        out = {}
        for key in given:
            if key not in self.params:
                raise ConfigError(
                    f"{field_name}.{key}",
                    given[key],
                    f"a parameter of {self.name!r}: one of {sorted(self.params) or 'none'}",
                )
        for key, param in self.params.items():
            value = given.get(key, param.default)
            if not _safe_check(param.check, value):
                raise ConfigError(f"{field_name}.{key}", value, param.allowed)
            out[key] = value
        return out


def _safe_check(check: Callable[[Any], bool], value: Any) -> bool:
    try:
        return bool(check(value))
    except (TypeError, ValueError):
        return False


def is_int(value: Any) -> bool:
    """Tell whether value is a true integer (bool excluded)."""
    return isinstance(value, int) and not isinstance(value, bool)


def is_number(value: Any) -> bool:
    """Tell whether value is a real number (bool excluded)."""
    return isinstance(value, (int, float)) and not isinstance(value, bool)


def lookup(registry: dict[str, Operator], name: Any, field_name: str) -> Operator:
    """Return the operator registered under name, or raise ConfigError naming field_name."""
    if not isinstance(name, str) or name not in registry:
        raise ConfigError(field_name, name, f"one of {sorted(registry)}")
    return registry[name]
