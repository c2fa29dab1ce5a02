"""The genomes of a bag's generations recorded as recipes (coordinator.record_genomes: recipes).

Such a bag holds, for each generation the GA bred, the ParentPool it was bred from
and every genome's hash, in place of the genomes. A generation is rebuilt from the
one before it with the engine's own operators (npc_ga/ga/recipes.py), so a reader
rebuilds forward from a generation it can hold: generation 0 drawn from the seed,
or one whose genomes the bag holds in full. The chain is kept: reading the
generations in order rebuilds each once. Every rebuilt genome is checked against
its recorded hash, and the genome dicts are those a full bag gives.
"""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np

from npc_ga.config import RunConfig
from npc_ga.errors import ConfigError
from npc_ga.ga import rng as keys
from npc_ga.ga.breed import RANDOM_KIND, ParentPool, operator_names
from npc_ga.ga.population import Population, code_dtype
from npc_ga.ga.recipes import Rebuilder, parents_from_message
from npc_ga.record.errors import BagError


class GenerationChain:
    """Rebuilds the recipe-recorded generations of one bag, forward from what it can hold.

    Args:
        path: the bag (for errors).
        pools: generation -> its recorded ParentPool (decoded), for every generation recorded as recipes.
        full_genomes: full_genomes(g) -> the recorded genome dicts of generation g (none if it has none).
        run_of: run_of(g) -> the RunDescription (dict) of generation g's run.
    """

    def __init__(self, path, pools: dict, full_genomes, run_of):
        self.path = path
        self.pools = pools
        self._full = full_genomes
        self._run_of = run_of
        self._chain: Rebuilder | None = None
        self._chain_key = None  # _key of the generations the chain holds
        self._configs: dict = {}  # config JSON -> RunConfig

    def genomes(self, g: int, run_id: str, evaluations: list) -> list[dict]:
        """Return generation g's genome dicts, rebuilt and checked; worker and attempt from `evaluations`."""
        chain = self._reach(g)
        seed, config = self._config(g)
        seeds = keys.growth_seeds(seed, g, chain.population.count).tolist()
        parent_a, parent_b, ops = (x.tolist() for x in chain.lineage)
        names = operator_names(config.ga)
        answers = {e["individual"]: e for e in evaluations}
        bodies = config.genome.message_bodies
        out = []
        for i, genome in enumerate(chain.population.genomes()):
            answer = answers.get(i, {})
            parents = [p for p in (parent_a[i], parent_b[i]) if p >= 0]
            out.append(
                {
                    "run_id": run_id,
                    "generation": g,
                    "individual": i,
                    "worker": answer.get("worker", ""),
                    "attempt": int(answer.get("attempt", 0)),
                    "gene_count": int(genome.shape[0]),
                    "body_count": bodies,
                    "growth_seed": seeds[i],
                    "forces": genome.astype(np.float32),
                    "parents": parents,
                    "origin": names[ops[i]],
                }
            )
        return out

    def _reach(self, g: int) -> Rebuilder:
        """Return the chain holding generation g, rebuilt forward from the nearest generation it can hold."""
        chain = self._chain
        if chain is not None and chain.generation == g and self._key(g) == self._chain_key:
            return chain
        s = g  # walk back to a generation that the chain holds, or is drawn from the seed, or is in full
        while True:
            if chain is not None and chain.generation == s - 1 and self._key(s) == self._chain_key:
                first = s
                break
            pool = self.pools.get(s)
            if pool is None or pool["kind"] == RANDOM_KIND:
                chain = self._new_chain(s)
                if pool is None:
                    chain.hold(s, self._population(s, chain))
                else:
                    chain.random()
                first = s + 1
                break
            s -= 1
        if first > s:
            self._check(s, chain)  # drawn from the seed
        for k in range(first, g + 1):
            try:
                chain.breed(self._parents(k))
            except ConfigError as exc:
                raise BagError(self.path, f"the recorded parents of generation {k} do not fit: {exc}") from None
            self._check(k, chain)
        self._chain = chain
        return chain

    def _check(self, g: int, chain: Rebuilder) -> None:
        """Refuse a rebuilt generation g whose genomes are not those whose hashes the bag holds."""
        if g not in self.pools:
            return  # held from the genomes the bag holds
        recorded = np.asarray(self.pools[g]["hashes"], dtype=np.uint64)
        if recorded.size == chain.hashes.size and np.array_equal(recorded, chain.hashes):
            return
        bad = int(np.flatnonzero(recorded != chain.hashes)[0]) if recorded.size == chain.hashes.size else -1
        which = f"genome {bad}" if bad >= 0 else f"{recorded.size} hashes for {chain.hashes.size} genomes"
        self._chain = None
        raise BagError(
            self.path,
            f"the genomes of generation {g} rebuilt from its recorded parents do not match the recorded "
            f"hashes ({which}): another npc_ga version, or a corrupt bag",
        )

    def _parents(self, g: int) -> ParentPool:
        """Return the parents that generation g's recorded ParentPool names, checked as a worker checks them."""
        _, config = self._config(g)
        return parents_from_message(SimpleNamespace(**self.pools[g]), config.genome, config.sim.max_genes)

    def _config(self, g: int) -> tuple:
        """Return (run seed, RunConfig) of generation g's run."""
        run = self._run_of(g)
        text = run["config_json"]
        if text not in self._configs:
            self._configs[text] = RunConfig.from_json(text)
        return int(run["seed"]), self._configs[text]

    def _key(self, g: int) -> tuple:
        """What fixes generation g's breeding: the run seed, GA settings and genes (equal along a resume chain)."""
        seed, config = self._config(g)
        return (seed, config.ga, config.genome)

    def _new_chain(self, g: int) -> Rebuilder:
        self._chain_key = key = self._key(g)
        seed, ga, genome = key
        return Rebuilder(ga, genome, seed)

    def _population(self, g: int, chain: Rebuilder) -> Population:
        genomes = self._full(g)
        if len(genomes) != chain.config.population_size:
            raise BagError(
                self.path,
                f"generation {g + 1} is recorded as recipes, but generation {g} holds {len(genomes)} genomes "
                f"of {chain.config.population_size}: it cannot be rebuilt",
            )
        dtype = code_dtype(chain.spec)
        return Population.from_genomes([np.asarray(x["forces"]) for x in genomes], chain.spec.size, dtype)
