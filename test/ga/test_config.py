import json

import pytest

from npc_ga.errors import ConfigError
from npc_ga.ga import GAConfig


def test_defaults_are_the_papers():
    cfg = GAConfig()
    assert cfg.population_size == 100 and cfg.keep_best == 0.4 and cfg.keep_random == 0.1
    assert cfg.selection.name == "roulette" and cfg.crossover.name == "base" and cfg.mutation.name == "reset"
    assert 0.1 <= cfg.crossover.rate <= 0.4 and 0.04 <= cfg.mutation.rate <= 0.2
    assert cfg.target_fitness == 60 and (cfg.n_best, cfg.n_random) == (40, 10)


def test_round_trip_through_json():
    cfg = GAConfig.from_dict(
        {
            "population_size": 30,
            "crossover": {"name": "uniform", "rate": 0.2, "indpb": 0.3},
            "mutation": {"name": "gaussian", "sigma": 5.0},
            "selection": "tournament",
            "stagnation": 7,
        }
    )
    data = json.loads(json.dumps(cfg.to_dict()))
    assert GAConfig.from_dict(data) == cfg
    assert cfg.crossover.kwargs == {"indpb": 0.3} and cfg.mutation.rate == 0.04
    assert cfg.selection.kwargs == {"size": 3}


@pytest.mark.parametrize(
    "data, field",
    [
        ({"population_size": 1}, "ga.population_size"),
        ({"population_size": 10.5}, "ga.population_size"),
        ({"keep_best": 0.8, "keep_random": 0.3}, "ga.keep_best+keep_random"),
        ({"keep_best": 0}, "ga.keep_best"),
        ({"crossover": {"name": "base", "rate": 1.5}}, "ga.crossover.rate"),
        ({"mutation": {"name": "reset", "rate": -0.1}}, "ga.mutation.rate"),
        ({"mutation": "flip"}, "ga.mutation.name"),
        ({"crossover": {"name": "base", "cut": "three_point"}}, "ga.crossover.cut"),
        ({"crossover": {"name": "one_point", "indpb": 0.5}}, "ga.crossover.indpb"),
        ({"popsize": 10}, "ga.popsize"),
        ({"elitism": 100}, "ga.elitism"),
        ({"target_fitness": float("nan")}, "ga.target_fitness"),
        ({"max_generations": 0}, "ga.max_generations"),
        ({"wall_time": -1}, "ga.wall_time"),
    ],
)
def test_bad_values_name_the_key(data, field):
    with pytest.raises(ConfigError) as info:
        GAConfig.from_dict(data)
    assert info.value.field == field
    assert field in str(info.value) and "must be" in str(info.value)
