"""The paper's genetic algorithm as a pure, seeded ask/tell engine (numpy only), and CMA-ES beside it.

cfg = GAConfig()                       # the paper's settings
eng = Engine(cfg, GeneSpec(), seed=42)
while eng.stop_reason is None:
    cands = eng.ask()
    stats = eng.tell([evaluate(c.genome) for c in cands])
"""

from npc_ga.ga.config import GAConfig, OperatorChoice
from npc_ga.ga.engine import STOP_REASONS, Candidate, Engine
from npc_ga.ga.operators import CROSSOVER, MUTATION, SELECTION
from npc_ga.ga.population import Population
from npc_ga.ga.stats import GenerationStats

__all__ = [
    "GAConfig",
    "OperatorChoice",
    "Engine",
    "Candidate",
    "GenerationStats",
    "Population",
    "STOP_REASONS",
    "SELECTION",
    "CROSSOVER",
    "MUTATION",
    "make_engine",
]


def make_engine(config: GAConfig, spec, seed: int = 0, initial=None):
    """Return the engine that `config.optimizer` names: the paper's GA, or CMA-ES (npc_ga.ga.cmaes).

    Both have ask(), tell(fitness, genes_appended, wall_time), generation, stop_reason,
    best_fitness and best_genome; their callers do not know which they drive.
    """
    if config.optimizer == "cmaes":
        from npc_ga.ga.cmaes import CMAEngine  # the cma package loads only for runs that use it

        return CMAEngine(config, spec, seed=seed, initial=initial)
    return Engine(config, spec, seed=seed, initial=initial)
