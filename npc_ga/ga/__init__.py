"""The paper's genetic algorithm as a pure, seeded ask/tell engine (numpy only).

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

__all__ = ["GAConfig", "OperatorChoice", "Engine", "Candidate", "GenerationStats", "Population",
           "STOP_REASONS", "SELECTION", "CROSSOVER", "MUTATION"]
