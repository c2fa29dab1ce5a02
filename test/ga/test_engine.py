import io
import math

import numpy as np
import pytest

from npc_ga.errors import ConfigError
from npc_ga.ga import Engine, GAConfig, GenerationStats
from npc_ga.genes import GeneSpec


def small(**kw):
    base = dict(population_size=40, initial_genes=8, target_fitness=None)
    base.update(kw)
    return GAConfig(**base)


def sphere(cands):
    """Cheap synthetic fitness >= 0, optimum 100 at all-zero forces."""
    return [100.0 - float(np.abs(c.genome).mean()) for c in cands]


def run(eng, gens, fitness=sphere, grow=None):
    out = []
    for _ in range(gens):
        cands = eng.ask()
        out.append(eng.tell(fitness(cands), genes_appended=None if grow is None else grow(cands)))
    return out


def test_ask_shape_and_is_stable():
    eng = Engine(small(), GeneSpec(), seed=1)
    cands = eng.ask()
    assert len(cands) == 40 and eng.ask() is cands and eng.generation == 0
    c = cands[3]
    # the int encoding hands out its compact codes; they are the gene values themselves
    assert c.index == 3 and c.generation == 0 and c.genome.shape == (8, 36) and c.genome.dtype == np.int8
    assert not c.genome.flags.writeable and c.parents == () and c.operator == "random"
    assert isinstance(c.growth_seed, int) and 0 <= c.growth_seed < 2**64
    with pytest.raises(ValueError):
        c.genome[0, 0] = 1


@pytest.mark.parametrize(
    "low, high, encoding, dtype",
    [(-100, 100, "int", np.int8), (-1000, 1000, "int", np.int16), (-100, 100, "float", np.float32)],
)
def test_genomes_keep_one_dtype_through_breeding_growth_and_resume(low, high, encoding, dtype):
    spec = GeneSpec(low=low, high=high, encoding=encoding)
    eng = Engine(small(), spec, seed=3)
    for _ in range(3):
        cands = eng.ask()
        assert {c.genome.dtype for c in cands} == {np.dtype(dtype)}
        assert all(low <= c.genome.min() and c.genome.max() <= high for c in cands)
        eng.tell([float(i % 7) for i in range(len(cands))], genes_appended=[i % 3 for i in range(len(cands))])
    assert eng.best_genome.dtype == dtype and all(g.dtype == dtype for g in eng.population)
    again = Engine.from_bytes(eng.to_bytes())
    assert {c.genome.dtype for c in again.ask()} == {np.dtype(dtype)} and again.best_genome.dtype == dtype


def test_state_of_float32_genes_still_loads_into_int_codes():
    eng = Engine(small(), GeneSpec(), seed=4)
    eng.tell([float(i) for i in range(40)])
    expected = [c.genome.copy() for c in eng.ask()]
    data = np.load(io.BytesIO(eng.to_bytes()))
    arrays = {k: data[k] for k in data.files}
    arrays["genes"] = arrays["genes"].astype(np.float32)  # what earlier versions saved
    arrays["best"] = arrays["best"].astype(np.float32)
    buf = io.BytesIO()
    np.savez(buf, **arrays)
    restored = Engine.from_bytes(buf.getvalue())
    got = restored.ask()
    assert all(c.genome.dtype == np.int8 for c in got) and restored.best_genome.dtype == np.int8
    for c, e in zip(got, expected):
        np.testing.assert_array_equal(c.genome, e)


def test_same_seed_same_run_and_different_seed_differs():
    a = run(Engine(small(), GeneSpec(), seed=5), 5)
    b = run(Engine(small(), GeneSpec(), seed=5), 5)
    c = run(Engine(small(), GeneSpec(), seed=6), 5)
    assert [s.to_dict() for s in a] == [s.to_dict() for s in b]
    assert a[-1].best != c[-1].best


def test_evolves_synthetic_fitness_to_optimum():
    # OneMax-like: fitness counts values equal to a hidden target genome; optimum 36 = all match.
    spec = GeneSpec(bodies=2, low=-5, high=5)
    target = np.random.default_rng(0).integers(-5, 6, (6, 6)).astype(np.float32)

    def matches(cands):
        return [float((c.genome[:6] == target[: len(c.genome)]).sum()) for c in cands]

    cfg = GAConfig(
        population_size=100,
        initial_genes=6,
        elitism=1,
        target_fitness=36.0,
        max_generations=300,
        mutation={"name": "reset", "rate": 0.01},
    )
    eng = Engine(cfg, spec, seed=3)
    history = []
    while eng.stop_reason is None:
        history.append(run(eng, 1, fitness=matches)[0])
    assert eng.stop_reason == "target_fitness", (history[-1].best, len(history))
    assert eng.best_fitness == 36.0 and history[0].best < 20
    np.testing.assert_array_equal(eng.best_genome[:6], target)
    bests = [s.best for s in history]
    assert all(b2 >= b1 for b1, b2 in zip(bests, bests[1:]))  # elitism: never worse


@pytest.mark.parametrize(
    "cfg_kw", [{}, {"crossover": "two_point", "elitism": 2}, {"crossover": {"name": "uniform"}, "mutation": "gaussian"}]
)
def test_resume_is_bit_for_bit(cfg_kw):
    grow = lambda cands: [(c.index * 7 + c.generation) % 3 for c in cands]  # noqa: E731
    cfg = small(**cfg_kw)
    straight = Engine(cfg, GeneSpec(), seed=11)
    s1 = run(straight, 20, grow=grow)
    first = Engine(cfg, GeneSpec(), seed=11)
    s2 = run(first, 10, grow=grow)
    restored = Engine.from_bytes(first.to_bytes())
    s2 += run(restored, 10, grow=grow)
    assert [s.to_dict() for s in s1] == [s.to_dict() for s in s2]
    for x, y in zip(straight.ask(), restored.ask()):
        assert x[:2] == y[:2] and x.parents == y.parents and x.operator == y.operator and x.growth_seed == y.growth_seed
        np.testing.assert_array_equal(x.genome, y.genome)
    np.testing.assert_array_equal(straight.best_genome, restored.best_genome)
    assert restored.generation == 20 and restored.evaluations == 800


def test_nan_ranks_last_and_never_poisons():
    eng = Engine(small(), GeneSpec(), seed=2)
    for _ in range(3):
        fit = np.array(sphere(eng.ask()))
        fit[::3] = np.nan
        stats = eng.tell(fit)
        assert stats.failed == 14 and math.isfinite(stats.mean) and math.isfinite(stats.best)
        assert all(not math.isnan(fit[p]) for p in stats.selected[:16])
    stats = eng.tell([np.nan] * 40)
    assert math.isnan(stats.best) and stats.best_index == -1 and math.isfinite(eng.best_fitness)
    assert len(eng.ask()) == 40
    assert eng.tell([0.0] * 40).best == 0.0  # all-zero roulette still works


def test_growth_appends_the_simulators_genes():
    spec = GeneSpec()
    eng = Engine(small(elitism=1), spec, seed=4)
    cands = eng.ask()
    appended = [0] * 40
    appended[7] = 5
    fit = [1.0] * 40
    fit[7] = 50.0
    stats = eng.tell(fit, genes_appended=appended)
    expected = np.concatenate([cands[7].genome, spec.growth_genes(cands[7].growth_seed, 5)])
    np.testing.assert_array_equal(eng.best_genome, expected)
    assert stats.genes_max == 13 and stats.genes_min == 8
    np.testing.assert_array_equal(eng.ask()[0].genome, expected)  # the elite keeps its grown genome
    assert eng.ask()[0].operator == "elite" and eng.ask()[0].parents == (7,)


def test_lineage_and_stats_fields():
    eng = Engine(small(crossover={"name": "one_point", "rate": 0.5}), GeneSpec(), seed=9)
    stats = run(eng, 1)[0]
    assert isinstance(stats, GenerationStats) and len(stats.lineage) == 40
    nxt = eng.ask()
    for c, (parents, op) in zip(nxt, stats.lineage):
        assert c.parents == parents and c.operator == op and c.generation == 1
        assert op in ("reset", "one_point+reset") and len(parents) == (2 if "+" in op else 1)
    assert 0 < stats.diversity < 0.35 and stats.evaluations == 40
    d = stats.to_dict()
    assert d["lineage"][0]["index"] == 0 and set(d) >= {"best", "mean", "median", "worst", "diversity", "genes_mean"}


@pytest.mark.parametrize(
    "kw, reason, gens",
    [
        ({"max_generations": 3}, "max_generations", 3),
        ({"max_evaluations": 100}, "max_evaluations", 3),
        ({"stagnation": 2}, "stagnation", 3),
    ],
)
def test_stop_reasons(kw, reason, gens):
    eng = Engine(small(**kw), GeneSpec(), seed=1)
    count = 0
    while eng.stop_reason is None:
        run(eng, 1, fitness=lambda cands: [1.0] * len(cands))
        count += 1
    assert eng.stop_reason == reason and count == gens


def test_wall_time_and_target():
    eng = Engine(small(wall_time=10.0), GeneSpec(), seed=1)
    eng.tell([1.0] * 40, wall_time=3.0)
    assert eng.stop_reason is None
    eng.tell([1.0] * 40, wall_time=10.5)
    assert eng.stop_reason == "wall_time"
    eng = Engine(small(target_fitness=60.0), GeneSpec(), seed=1)
    eng.tell([60.0] + [0.0] * 39)
    assert eng.stop_reason == "target_fitness"


def test_bad_tell_input_is_named():
    eng = Engine(small(), GeneSpec(), seed=1)
    with pytest.raises(ConfigError, match="tell.fitness"):
        eng.tell([1.0] * 39)
    with pytest.raises(ConfigError, match=r"tell.fitness\[2\]"):
        eng.tell([1.0, 1.0, np.inf] + [1.0] * 37)
    with pytest.raises(ConfigError, match="tell.genes_appended"):
        eng.tell([1.0] * 40, genes_appended=[1] * 3)
    with pytest.raises(ConfigError, match=r"tell.genes_appended\[0\]"):
        eng.tell([1.0] * 40, genes_appended=[-1] + [0] * 39)
    assert eng.generation == 0


def test_initial_from_genome_and_population(rng):
    spec = GeneSpec()
    saved = spec.draw(rng, 12)
    eng = Engine(small(), spec, seed=1, initial=saved)
    cands = eng.ask()
    np.testing.assert_array_equal(cands[0].genome, saved)
    assert cands[0].operator == "initial" and cands[1].operator == "initial+reset"
    assert 0 < (cands[1].genome != saved).mean() < 0.1
    saved_pop = [spec.draw(rng, n) for n in (3, 5, 9)]
    cands = Engine(small(), spec, seed=1, initial=saved_pop).ask()
    assert [c.genome.shape[0] for c in cands[:4]] == [3, 5, 9, 3]
    with pytest.raises(ConfigError, match=r"initial\[1\]"):
        Engine(small(), spec, seed=1, initial=[saved, saved + 500])
    with pytest.raises(ConfigError, match="ga.seed"):
        Engine(small(), spec, seed=-1)


def test_float_encoding_runs_in_range():
    spec = GeneSpec(encoding="float")
    eng = Engine(small(crossover={"name": "base", "bins": 41}), spec, seed=1)
    run(eng, 5)
    genes = np.concatenate([c.genome for c in eng.ask()])
    assert genes.min() >= -100 and genes.max() <= 100
    assert Engine.from_bytes(eng.to_bytes()).spec == spec


def test_from_bytes_rejects_garbage():
    with pytest.raises(ConfigError, match="state"):
        Engine.from_bytes(b"not a state")


# ----- the fast breeding path and buffer reuse -------------------------------------------------


@pytest.mark.parametrize(
    "cfg_kw",
    [
        {},
        {"crossover": {"name": "base", "cut": "two_point"}, "elitism": 3},
        {"crossover": "one_point", "mutation": "gaussian"},
        {"crossover": {"name": "two_point", "rate": 0.9}, "elitism": 1},
    ],
)
@pytest.mark.parametrize(
    "spec", [GeneSpec(), GeneSpec(low=-1000, high=1000), GeneSpec(encoding="float")], ids=["int8", "int16", "float"]
)
def test_segment_fast_path_matches_general_splice(monkeypatch, cfg_kw, spec):
    import npc_ga.ga.breed as breed_module

    def history(eng):
        out = []
        for _ in range(6):
            cands = eng.ask()
            out.append((np.stack([c.genome for c in cands]).copy(), [(c.parents, c.operator) for c in cands]))
            eng.tell(sphere(cands))
        return out

    fast = history(Engine(small(**cfg_kw), spec, seed=21))
    monkeypatch.setattr(breed_module, "SEGMENTS", {})  # every plan through cx_* + splice
    slow = history(Engine(small(**cfg_kw), spec, seed=21))
    for (ga, la), (gb, lb) in zip(fast, slow):
        np.testing.assert_array_equal(ga, gb)
        assert la == lb


def test_held_genomes_are_never_overwritten():
    eng = Engine(small(), GeneSpec(), seed=3)
    held = eng.ask()
    snapshot = [c.genome.copy() for c in held]
    kept_view = eng.ask()[5].genome[2:4]  # a user slice of a later-dropped candidate list
    kept_copy = kept_view.copy()
    for _ in range(6):
        eng.tell(sphere(eng.ask()))
    for c, s in zip(held, snapshot):
        np.testing.assert_array_equal(c.genome, s)
    np.testing.assert_array_equal(kept_view, kept_copy)
    pop = eng.population
    pop_copy = [g.copy() for g in pop]
    for _ in range(3):
        eng.tell(sphere(eng.ask()))
    for g, s in zip(pop, pop_copy):
        np.testing.assert_array_equal(g, s)


def test_unreferenced_generation_buffers_are_reused():
    eng = Engine(small(), GeneSpec(), seed=3)
    owners = []
    for _ in range(5):
        cands = eng.ask()
        owners.append(id(cands[0].genome.base))
        eng.tell(sphere(cands))
        del cands
    assert len(set(owners[1:])) == 2  # two buffers alternate once nothing else holds them


def test_diversity_of_ragged_integer_codes_equals_the_float_path():
    from npc_ga.ga.population import Population
    from npc_ga.ga.stats import diversity

    spec = GeneSpec()
    rng = np.random.default_rng(5)
    lengths = rng.integers(1, 90, size=60).astype(np.int64)
    codes = rng.integers(-100, 101, size=(int(lengths.sum()), spec.size)).astype(np.int8)
    pop = Population(codes, lengths)
    exact = diversity(pop, spec, 256)
    assert exact == diversity(Population(codes.astype(np.float32), lengths), spec, 256)
    assert 0.25 < exact < 0.32  # uniform random values: about 0.29
    same = Population(np.repeat(codes[:1], int(lengths.sum()), axis=0), lengths)
    assert diversity(same, spec, 256) == 0.0


def test_diversity_of_int8_codes_equals_the_integer_path():
    """The compiled moments of int8 codes give the figure of numpy's integer sums (int16 codes), exactly."""
    from npc_ga.ga.population import Population
    from npc_ga.ga.stats import diversity

    spec = GeneSpec()
    rng = np.random.default_rng(6)
    codes = rng.integers(-100, 101, size=(400 * 30, spec.size)).astype(np.int8)
    lengths = np.full(400, 30, np.int64)
    for sample in (2, 256, 400, 1000):
        exact = diversity(Population(codes, lengths), spec, sample)
        assert exact == diversity(Population(codes.astype(np.int16), lengths), spec, sample)
    assert 0.25 < exact < 0.32
    same = Population(np.tile(codes[:30], (400, 1)), lengths)  # 400 copies of one genome
    assert diversity(same, spec, 256) == 0.0


@pytest.mark.parametrize("crossover", ["uniform", "one_point", "base"])
def test_controller_genomes_keep_their_length_range_and_dtype(crossover):
    """A controller genome is P parameters of one value each in [0, 1]: breeding never changes P."""
    spec = GeneSpec(kind="controller", encoding="float", low=0.0, high=1.0)
    config = GAConfig(
        population_size=20,
        initial_genes=23,
        elitism=1,
        target_fitness=None,
        crossover={"name": crossover, "rate": 0.9},
        mutation={"name": "gaussian", "rate": 0.2, "sigma": 0.1},
    )
    eng = Engine(config, spec, seed=3)
    target = np.linspace(0.0, 1.0, 23)
    first = None
    for _ in range(8):
        cands = eng.ask()
        assert {c.genome.shape for c in cands} == {(23, 1)} and {c.genome.dtype for c in cands} == {
            np.dtype(np.float32)
        }
        assert all(c.genome.min() >= 0.0 and c.genome.max() <= 1.0 for c in cands)
        fitness = [-float(np.sum((c.genome[:, 0] - target) ** 2)) for c in cands]
        first = first if first is not None else max(fitness)
        eng.tell(fitness)
    assert eng.best_fitness > first  # it searches: the parameters move toward the target
    with pytest.raises(ConfigError, match="genome.kind"):
        GeneSpec(kind="policy")
    with pytest.raises(ConfigError, match="'float' for genome.kind 'controller'"):
        GeneSpec(kind="controller", encoding="int", low=0.0, high=1.0)
