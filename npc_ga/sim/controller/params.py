"""Parameter tables of the controller families: name, range and meaning of every gene."""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from npc_ga.errors import ConfigError


class Param(NamedTuple):
    """One controller parameter: a gene in [0, 1] maps linearly onto [low, high]."""

    name: str
    low: float
    high: float
    meaning: str


def decode(table: tuple[Param, ...], genes, field: str = "controller.genes") -> np.ndarray:
    """Map genes in [0, 1] onto the table's ranges.

    Args:
        table: the family's parameters, in gene order.
        genes: one value per parameter, each finite and in [0, 1].
        field: the name given in an error.

    Returns:
        The parameters in their physical units, float64, shape (len(table),).

    Raises:
        ConfigError: wrong length, not finite or outside [0, 1].
    """
    arr = np.asarray(genes, dtype=np.float64)
    if arr.shape != (len(table),):
        raise ConfigError(f"{field}.shape", tuple(arr.shape), f"({len(table)},): one gene per parameter")
    if not np.all(np.isfinite(arr)) or arr.min() < 0.0 or arr.max() > 1.0:
        bad = int(np.flatnonzero(~(np.isfinite(arr) & (arr >= 0.0) & (arr <= 1.0)))[0])
        raise ConfigError(f"{field}[{bad}] ({table[bad].name})", float(arr[bad]), "a finite number in [0, 1]")
    low = np.array([p.low for p in table])
    high = np.array([p.high for p in table])
    return low + arr * (high - low)


def encode(table: tuple[Param, ...], values: dict) -> np.ndarray:
    """Return the genes in [0, 1] of physical values {name: value}; missing names take the middle.

    Raises:
        ConfigError: an unknown name, or a value outside its range.
    """
    names = [p.name for p in table]
    genes = np.full(len(table), 0.5)
    for name, value in values.items():
        if name not in names:
            raise ConfigError("controller.params", name, f"one of {names}")
        p = table[names.index(name)]
        if not p.low <= value <= p.high:
            raise ConfigError(f"controller.params.{name}", value, f"a number in [{p.low}, {p.high}]")
        genes[names.index(name)] = (value - p.low) / (p.high - p.low)
    return genes


def table_markdown(table: tuple[Param, ...]) -> str:
    """Return the table as a Markdown table (for docs and reports)."""
    rows = ["| # | name | low | high | meaning |", "|---|---|---|---|---|"]
    rows += [f"| {i} | {p.name} | {p.low:g} | {p.high:g} | {p.meaning} |" for i, p in enumerate(table)]
    return "\n".join(rows)
