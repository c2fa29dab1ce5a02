"""GA operators (pure functions with an explicit numpy Generator) and their name registries.

The config picks operators by these names; DEAP's sel*/cx*/mut* prefixes name the functions.
"""

from npc_ga.ga.operators.base import LENGTHS, base_chromosome
from npc_ga.ga.operators.crossover import CUTS, cx_base, cx_one_point, cx_two_point, cx_uniform
from npc_ga.ga.operators.mutation import bernoulli_positions, mut_gaussian, mut_reset
from npc_ga.ga.operators.registry import Operator, Param, is_int, is_number, lookup
from npc_ga.ga.operators.selection import rank, roulette_weights, sel_pool, sel_random, sel_roulette, sel_tournament

_PROB = Param(0.5, lambda v: is_number(v) and 0.0 <= v <= 1.0, "a number in [0, 1]")

SELECTION: dict[str, Operator] = {
    "roulette": Operator("roulette", sel_roulette),
    "tournament": Operator(
        "tournament", sel_tournament, {"size": Param(3, lambda v: is_int(v) and v >= 1, "an integer >= 1")}
    ),
    "random": Operator("random", sel_random),
}

CROSSOVER: dict[str, Operator] = {
    "base": Operator(
        "base",
        cx_base,
        {
            "cut": Param("one_point", lambda v: v in CUTS, f"one of {sorted(CUTS)}"),
            "length": Param("max", lambda v: v in LENGTHS, f"one of {list(LENGTHS)}"),
            "bins": Param(201, lambda v: is_int(v) and v >= 2, "an integer >= 2 (float encoding levels)"),
            "indpb": _PROB,
        },
        partner="base",
    ),
    "one_point": Operator("one_point", cx_one_point),
    "two_point": Operator("two_point", cx_two_point),
    "uniform": Operator("uniform", cx_uniform, {"indpb": _PROB}),
}

MUTATION: dict[str, Operator] = {
    "reset": Operator("reset", mut_reset),
    "gaussian": Operator(
        "gaussian", mut_gaussian, {"sigma": Param(10.0, lambda v: is_number(v) and v > 0, "a number > 0")}
    ),
}

__all__ = [
    "SELECTION",
    "CROSSOVER",
    "MUTATION",
    "Operator",
    "Param",
    "lookup",
    "rank",
    "roulette_weights",
    "sel_pool",
    "sel_roulette",
    "sel_tournament",
    "sel_random",
    "cx_one_point",
    "cx_two_point",
    "cx_uniform",
    "cx_base",
    "base_chromosome",
    "mut_reset",
    "mut_gaussian",
    "bernoulli_positions",
]
