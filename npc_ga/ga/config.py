"""The GA's typed, validated configuration, with the paper's settings as defaults."""

from __future__ import annotations

import math
from dataclasses import dataclass, field, fields
from typing import Any

from npc_ga.errors import ConfigError
from npc_ga.ga.operators import CROSSOVER, MUTATION, SELECTION
from npc_ga.ga.operators.registry import is_int, is_number, lookup

PREFIX = "ga"
OPTIMIZERS = ("ga", "cmaes")
# where a CMA-ES search starts: a random batch (or mean), 0.5 everywhere, or the controller family's
# default parameters (the first search only; restarts start at random)
CMA_MEANS = ("random", "center", "default")


@dataclass(frozen=True)
class OperatorChoice:
    """An operator picked by name, its rate (crossover, mutation) and its parameters."""

    name: str
    rate: float | None = None
    params: tuple[tuple[str, Any], ...] = ()  # sorted (key, value) pairs: hashable and order-free

    @property
    def kwargs(self) -> dict[str, Any]:
        """Return the parameters as a dict."""
        return dict(self.params)

    def to_dict(self) -> dict[str, Any]:
        """Return {'name': ..., 'rate': ..., <params>} (rate omitted when not used)."""
        out: dict[str, Any] = {"name": self.name}
        if self.rate is not None:
            out["rate"] = self.rate
        out.update(self.params)
        return out


def _choice(value: Any, registry: dict, key: str, rate_default: float | None) -> OperatorChoice:
    """Build an OperatorChoice from a name, a dict or an OperatorChoice, checking everything."""
    where = f"{PREFIX}.{key}"
    if isinstance(value, OperatorChoice):
        value = value.to_dict()
    if isinstance(value, str):
        value = {"name": value}
    if not isinstance(value, dict):
        raise ConfigError(where, value, "an operator name or a dict {name: ..., <params>}")
    given = dict(value)
    name = given.pop("name", None)
    op = lookup(registry, name, f"{where}.name")
    rate = None
    if rate_default is not None:
        rate = given.pop("rate", rate_default)
        if not is_number(rate) or not 0.0 <= rate <= 1.0:
            raise ConfigError(f"{where}.rate", rate, "a number in [0, 1]")
        rate = float(rate)
    params = op.resolve(given, where)
    return OperatorChoice(name, rate, tuple(sorted(params.items())))


def _check_optional(value, key, ok, allowed):
    if value is not None and not ok(value):
        raise ConfigError(f"{PREFIX}.{key}", value, allowed + " or null")


@dataclass(frozen=True)
class GAConfig:
    """GA settings. Defaults are the paper's (population 100, keep 40 % best + 10 % random, roulette,
    base-chromosome crossover, mutation, stop at fitness 60); see docs/ga.md for the mapping."""

    population_size: int = 100
    initial_genes: int = 50  # not given in the paper; 1 s of forces at its 0.02 s step
    keep_best: float = 0.4
    keep_random: float = 0.1
    elitism: int = 0  # the paper names none; 1 keeps the best unchanged
    selection: OperatorChoice = field(default_factory=lambda: OperatorChoice("roulette"))
    crossover: OperatorChoice = field(default_factory=lambda: _choice("base", CROSSOVER, "crossover", 0.4))
    mutation: OperatorChoice = field(default_factory=lambda: _choice("reset", MUTATION, "mutation", 0.04))
    target_fitness: float | None = 60.0
    max_generations: int | None = None
    max_evaluations: int | None = None
    wall_time: float | None = None  # seconds, as passed to Engine.tell
    stagnation: int | None = None  # generations without a new best
    diversity_sample: int = 256
    # 'ga': the paper's operators (above); 'cmaes': CMA-ES (the cma package) over
    # controller genomes, population_size its lambda, cma_sigma its initial step size.
    optimizer: str = "ga"
    cma_sigma: float = 0.2
    # CMA-ES starts at the best of cma_batch random genomes (0: at one random mean),
    # and restarts from a fresh batch when its best has not risen by cma_min_gain for
    # cma_stall generations or its step size fell below cma_min_sigma.
    cma_batch: int = 48
    # 'center': every search (the first, and each after a restart) starts at 0.5 in
    # every gene instead of from random genomes (the mlp family's zero network)
    cma_mean: str = "random"
    cma_stall: int = 25
    cma_min_gain: float = 0.05
    cma_min_sigma: float = 0.02

    def __post_init__(self):
        # Normalise operator choices (so that GAConfig(crossover='uniform') works) and check them.
        object.__setattr__(self, "selection", _choice(self.selection, SELECTION, "selection", None))
        object.__setattr__(self, "crossover", _choice(self.crossover, CROSSOVER, "crossover", 0.4))
        object.__setattr__(self, "mutation", _choice(self.mutation, MUTATION, "mutation", 0.04))
        n = self.population_size
        if not is_int(n) or n < 2:
            raise ConfigError(f"{PREFIX}.population_size", n, "an integer >= 2")
        if not is_int(self.initial_genes) or self.initial_genes < 1:
            raise ConfigError(f"{PREFIX}.initial_genes", self.initial_genes, "an integer >= 1")
        if not is_number(self.keep_best) or not 0.0 < self.keep_best <= 1.0:
            raise ConfigError(f"{PREFIX}.keep_best", self.keep_best, "a number in (0, 1]")
        if not is_number(self.keep_random) or not 0.0 <= self.keep_random < 1.0:
            raise ConfigError(f"{PREFIX}.keep_random", self.keep_random, "a number in [0, 1)")
        if self.keep_best + self.keep_random > 1.0 + 1e-12:
            raise ConfigError(
                f"{PREFIX}.keep_best+keep_random",
                (self.keep_best, self.keep_random),
                "fractions adding up to at most 1",
            )
        if not is_int(self.elitism) or not 0 <= self.elitism < n:
            raise ConfigError(f"{PREFIX}.elitism", self.elitism, f"an integer in [0, population_size - 1 = {n - 1}]")
        _check_optional(
            self.target_fitness, "target_fitness", lambda v: is_number(v) and math.isfinite(v), "a finite number"
        )
        _check_optional(self.max_generations, "max_generations", lambda v: is_int(v) and v >= 1, "an integer >= 1")
        _check_optional(self.max_evaluations, "max_evaluations", lambda v: is_int(v) and v >= 1, "an integer >= 1")
        _check_optional(self.wall_time, "wall_time", lambda v: is_number(v) and v > 0, "a number of seconds > 0")
        _check_optional(self.stagnation, "stagnation", lambda v: is_int(v) and v >= 1, "an integer >= 1")
        if self.optimizer not in OPTIMIZERS:
            raise ConfigError(f"{PREFIX}.optimizer", self.optimizer, f"one of {OPTIMIZERS}")
        if not is_number(self.cma_sigma) or not 0.0 < self.cma_sigma <= 1.0:
            raise ConfigError(f"{PREFIX}.cma_sigma", self.cma_sigma, "a number in (0, 1] (genes span [0, 1])")
        if not is_int(self.cma_batch) or not (self.cma_batch == 0 or 2 <= self.cma_batch <= 100_000):
            raise ConfigError(f"{PREFIX}.cma_batch", self.cma_batch, "0 or an integer in [2, 100000]")
        if self.cma_mean not in CMA_MEANS:
            raise ConfigError(f"{PREFIX}.cma_mean", self.cma_mean, f"one of {CMA_MEANS}")
        if not is_int(self.cma_stall) or self.cma_stall < 1:
            raise ConfigError(f"{PREFIX}.cma_stall", self.cma_stall, "an integer >= 1")
        if not is_number(self.cma_min_gain) or not 0.0 <= self.cma_min_gain < math.inf:
            raise ConfigError(f"{PREFIX}.cma_min_gain", self.cma_min_gain, "a finite number >= 0")
        if not is_number(self.cma_min_sigma) or not 0.0 <= self.cma_min_sigma < self.cma_sigma:
            raise ConfigError(
                f"{PREFIX}.cma_min_sigma", self.cma_min_sigma, f"a number in [0, cma_sigma={self.cma_sigma})"
            )
        if not is_int(self.diversity_sample) or self.diversity_sample < 2:
            raise ConfigError(f"{PREFIX}.diversity_sample", self.diversity_sample, "an integer >= 2")

    @property
    def n_best(self) -> int:
        """Number of best individuals kept as parents (at least 1)."""
        return max(1, int(round(self.keep_best * self.population_size)))

    @property
    def n_random(self) -> int:
        """Number of further parents picked at random from the rest."""
        return min(int(round(self.keep_random * self.population_size)), self.population_size - self.n_best)

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> GAConfig:
        """Build a config from plain data (YAML/JSON); operators as a name or a nested dict.

        Args:
            data: keys as the field names; missing keys take the defaults.

        Returns:
            The validated config.

        Raises:
            ConfigError: naming 'ga.<key>' for an unknown key or a bad value.
        """
        if not isinstance(data, dict):
            raise ConfigError(PREFIX, data, "a mapping of GA settings")
        known = {f.name for f in fields(cls)}
        for key in data:
            if key not in known:
                raise ConfigError(f"{PREFIX}.{key}", data[key], f"a known key: one of {sorted(known)}")
        return cls(**data)

    def to_dict(self) -> dict[str, Any]:
        """Return the config as plain JSON-able data; from_dict(to_dict()) == self."""
        out: dict[str, Any] = {}
        for f in fields(self):
            value = getattr(self, f.name)
            out[f.name] = value.to_dict() if isinstance(value, OperatorChoice) else value
        return out
