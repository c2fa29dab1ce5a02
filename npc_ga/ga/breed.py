"""A generation's children as a pure function of its possible parents and the run seed.

A child of generation g + 1 depends on generation g only through the individuals
that can be parents (the selection pool and the elite), their fitness, and the
keyed draws of g + 1. ParentPool holds exactly that. The engine breeds through
Breeder.children, and so does anyone who rebuilds a generation from recipes (a
worker, a bag reader): the same ParentPool gives the same genes, bit for bit.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from npc_ga.ga import rng as keys
from npc_ga.ga.config import GAConfig
from npc_ga.ga.operators import CROSSOVER, MUTATION, SELECTION
from npc_ga.ga.operators.base import base_levels, dequantize
from npc_ga.ga.operators.crossover import SEGMENTS
from npc_ga.ga.population import Population, code_dtype, splice
from npc_ga.genes import GeneSpec

# How each individual came about; the engine stores codes, candidates show names.
RANDOM, SEEDED, SEEDED_MUTATED, ELITE, MUTATED, CROSSED = range(6)
# How a generation can be rebuilt (Engine.rebuildable, a ParentPool message's kind):
# drawn from the run seed, or bred from a ParentPool
RANDOM_KIND, BRED_KIND = "random", "bred"


def operator_names(config: GAConfig) -> tuple[str, ...]:
    """Return the name of each of the codes above in a run of `config` (a Genome's `origin`)."""
    m, c = config.mutation.name, config.crossover.name
    return ("random", "initial", f"initial+{m}", "elite", m, f"{c}+{m}")


@dataclass(frozen=True)
class ParentPool:
    """The individuals of one generation that can be parents of the next, and what breeding reads of them.

    A ParentPool message carries one (nodes/recipe_wire.py), with or without `population`.

    Attributes:
        generation: the generation they belong to (their children are generation + 1).
        count: the genomes in that generation (the population size).
        indices: (p,) int64, ascending: their indices in that generation.
        population: their genomes (after growth), in the order of `indices`, in the engine's
            codes; None where they are named only, by `indices` into a generation held elsewhere.
        fitness: (p,) float64, their fitness.
        pool: int64 positions in `indices` of the selection pool, in sel_pool's order.
        elite: int64 positions in `indices` of the elite, best first.
        uniform_length: the genes of every genome of the whole generation when all are
            equally long, else 0 (it picks the crossover's fast path, as in the engine).
        appended: (p,) int64, the genes each one's episode appended (in `population` already).
    """

    generation: int
    count: int
    indices: np.ndarray
    population: Population | None
    fitness: np.ndarray
    pool: np.ndarray
    elite: np.ndarray
    uniform_length: int
    appended: np.ndarray


def subset(pop: Population, rows: np.ndarray) -> Population:
    """Return the genomes `rows` (indices into pop) of `pop`, copied, in that order."""
    rows = np.asarray(rows, dtype=np.int64)
    length = pop.uniform_length
    size = pop.genes.shape[1]
    if length is not None:
        genes = np.take(pop.genes.reshape(pop.count, length * size), rows, axis=0).reshape(-1, size)
        return Population(genes, np.full(rows.size, length, np.int64))
    starts, lengths = pop.starts, pop.lengths
    parts = [pop.genes[s : s + n] for s, n in zip(starts[rows].tolist(), lengths[rows].tolist())]
    genes = np.concatenate(parts) if parts else np.zeros((0, size), pop.genes.dtype)
    return Population(genes, lengths[rows].copy())


def parent_pool(
    pop: Population, fitness: np.ndarray, pool: np.ndarray, elite: np.ndarray, generation: int, appended=None
) -> ParentPool:
    """Return the ParentPool of generation `generation`: population `pop` (grown by `appended`
    genes per genome, zeros if None) with `fitness`, its selection pool and its elite (indices into pop)."""
    keep = np.union1d(pool, elite).astype(np.int64)
    appended = np.zeros(pop.count, np.int64) if appended is None else np.asarray(appended, dtype=np.int64)
    return ParentPool(
        generation=int(generation),
        count=pop.count,
        indices=keep,
        population=subset(pop, keep),
        fitness=np.asarray(fitness, dtype=np.float64)[keep],
        pool=np.searchsorted(keep, pool).astype(np.int64),
        elite=np.searchsorted(keep, elite).astype(np.int64),
        uniform_length=pop.uniform_length or 0,
        appended=appended[keep],
    )


def grown(pop: Population, seeds, counts, spec: GeneSpec, dtype) -> Population:
    """Return `pop` with counts[i] genes appended to genome i, drawn from its growth seed seeds[i]
    (the genes the simulator appended when the NPC outlived its genome)."""
    counts = np.asarray(counts)
    if not counts.any():
        return pop  # nothing appended: the genomes as they are, not copied one by one
    genomes = pop.genomes()
    seeds = [int(s) for s in seeds]
    out = [
        np.concatenate((g, spec.growth_genes(seeds[i], int(k)))) if k else g
        for i, (g, k) in enumerate(zip(genomes, counts.tolist()))
    ]
    return Population.from_genomes(out, spec.size, dtype)


class Breeder:
    """The engine's generation 0 and breeding, for one run (config, gene spec, seed).

    Args:
        config: the run's GA settings.
        spec: its gene shape, range and encoding.
        seed: the run seed.
    """

    def __init__(self, config: GAConfig, spec: GeneSpec, seed: int):
        self.config = config
        self.spec = spec
        self.seed = int(seed)
        self.dtype = code_dtype(spec)
        self._cx = CROSSOVER[config.crossover.name]
        self._mut = MUTATION[config.mutation.name]
        self._sel = SELECTION[config.selection.name]

    def initial(self) -> Population:
        """Return generation 0 of a run from random individuals, in the engine's codes."""
        cfg = self.config
        n = cfg.population_size
        genes = self.spec.draw(keys.keyed(self.seed, 0, keys.INIT), n * cfg.initial_genes)
        return Population(genes.astype(self.dtype, copy=False), np.full(n, cfg.initial_genes, np.int64))

    def children(self, parents: ParentPool, fresh: Callable | None = None):
        """Breed generation parents.generation + 1.

        Args:
            parents: the possible parents (parent_pool), with their genomes.
            fresh: fresh(shape) -> a writable array of the codes' dtype for the children's
                genes (the engine reuses a spare one); np.empty if None.

        Returns:
            (children, parent_a, parent_b, ops): the Population, and per child its first
            and second parent (indices in generation parents.generation, -1 for none)
            and how it came about (ELITE, MUTATED or CROSSED).
        """
        cfg, spec, g = self.config, self.spec, parents.generation + 1
        pop, fit, pool, kept = parents.population, parents.fitness, parents.pool, parents.indices
        n = cfg.population_size
        n_elite = cfg.elitism
        n_kids = n - n_elite
        draw = self._sel.func
        sel_kw = cfg.selection.kwargs
        parents_rng = keys.keyed(self.seed, g, keys.PARENTS)
        ia = pool[draw(fit[pool], n_kids, parents_rng, **sel_kw)]
        cross = keys.keyed(self.seed, g, keys.CROSS).random(n_kids) < cfg.crossover.rate
        cx_kw = cfg.crossover.kwargs
        with_base = self._cx.partner == "base"
        if with_base:
            if cross.any():
                mode, n_base = base_levels(
                    pop, pool, spec, keys.keyed(self.seed, g, keys.BASE), length=cx_kw["length"], bins=cx_kw["bins"]
                )
                base = self._levels_to_codes(mode, cx_kw["bins"]).reshape(n_base, spec.size)
            else:
                base = pop.genome(int(pool[0]))  # unused: no pair crosses
            partner = Population(base, np.array([base.shape[0]], np.int64))
            ib = np.zeros(n_kids, np.int64)
            plan_kw = {"cut": cx_kw["cut"], "indpb": cx_kw["indpb"]}
            segments = SEGMENTS.get(cx_kw["cut"])
        else:
            partner = pop
            ib = pool[draw(fit[pool], n_kids, parents_rng, **sel_kw)]
            plan_kw = cx_kw
            segments = SEGMENTS.get(self._cx.name)
        all_a = np.concatenate((parents.elite[:n_elite], ia))
        all_b = np.concatenate((np.zeros(n_elite, np.int64), ib))
        all_cross = np.concatenate((np.zeros(n_elite, bool), cross))
        len_a, len_b = pop.lengths[all_a], partner.lengths[all_b]
        plan_rng = keys.keyed(self.seed, g, keys.PLAN)
        length = parents.uniform_length or None
        if segments is not None and length is not None and partner.uniform_length == length:
            # Equal lengths and a one-segment plan: copy whole parents, then patch the segments.
            lengths, can, lo, hi, b_inside = segments(len_a, len_b, all_cross, plan_rng)
            child = self._splice_segments(pop.genes, partner.genes, all_a, all_b, can, lo, hi, b_inside, length, fresh)
            first = n_elite * length
        else:
            lengths, from_b = self._cx.func(len_a, len_b, all_cross, plan_rng, **plan_kw)
            child = splice(pop, all_a, partner, all_b, lengths, from_b).genes
            first = int(lengths[:n_elite].sum())
        tail = child[first:]
        self._mut.func(
            tail, cfg.mutation.rate, keys.keyed(self.seed, g, keys.MUTATE), spec, **cfg.mutation.kwargs, out=tail
        )
        parent_b = np.full(n, -1, np.int64)
        if not with_base:
            parent_b[n_elite:] = np.where(cross, kept[ib], -1)
        ops = np.full(n, MUTATED, np.int8)
        ops[:n_elite] = ELITE
        ops[n_elite:][cross] = CROSSED
        lengths = np.asarray(lengths, dtype=np.int64)
        return Population(child, lengths), kept[all_a].astype(np.int64), parent_b, ops

    def _levels_to_codes(self, mode: np.ndarray, bins: int) -> np.ndarray:
        spec = self.spec
        if spec.encoding == "int":
            return (mode + int(spec.low)).astype(self.dtype)
        return dequantize(mode, spec, bins)

    def _splice_segments(self, codes, partner_codes, ia, ib, can, lo, hi, b_inside, length, fresh) -> np.ndarray:
        """Children of equal-length parents: a copy of a, with genes [lo, hi) from b (b_inside) or the rest from b."""
        size = self.spec.size
        cols = length * size
        src = codes.reshape(-1, cols)
        other = partner_codes.reshape(-1, cols)
        shape = (ia.size * length, size)
        child = np.empty(shape, self.dtype) if fresh is None else fresh(shape)
        rows = child.reshape(ia.size, cols)
        np.take(src, ia, axis=0, out=rows, mode="clip")  # indices are valid; 'clip' avoids a buffered copy
        crossing = np.flatnonzero(can)
        if crossing.size:
            for k, j, a, b, inside in zip(
                crossing.tolist(),
                ib[crossing].tolist(),
                (lo[crossing] * size).tolist(),
                (hi[crossing] * size).tolist(),
                b_inside[crossing].tolist(),
            ):
                row, partner = rows[k], other[j]
                if inside:
                    row[a:b] = partner[a:b]
                else:
                    row[:a] = partner[:a]
                    row[b:] = partner[b:]
        return child
