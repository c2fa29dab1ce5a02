"""The whole run config: YAML in ROS parameter form, validation by name, JSON round trip."""

import pytest
import yaml

from npc_ga.config import RunConfig, load_yaml, unflatten
from npc_ga.errors import ConfigError


def test_shipped_configs_load(tmp_path):
    demo = load_yaml("config/demo.yaml")
    paper = load_yaml("config/paper.yaml")
    assert demo.ga.population_size == 40
    assert paper.ga.population_size == 100 and paper.ga.keep_best == 0.4 and paper.ga.keep_random == 0.1
    assert paper.ga.target_fitness == 60.0 and paper.sim.control_dt == 0.02
    assert paper.sim.total_mass == 60.0 and paper.sim.friction == 10.0
    walk = load_yaml("config/walk.yaml")
    assert walk.genome.kind == "controller" and walk.ga.optimizer == "cmaes"
    assert walk.ga.initial_genes == 23 and walk.controller.episodes == 2
    walk_ga = load_yaml("config/walk_ga.yaml")
    assert walk_ga.ga.optimizer == "ga" and walk_ga.ga.elitism == 2
    assert walk_ga.controller == walk.controller and walk_ga.ga.wall_time == walk.ga.wall_time
    for n, count in ((1, 11458), (2, 4377)):
        full, short = load_yaml(f"config/paper_series{n}_full.yaml"), load_yaml(f"config/paper_series{n}.yaml")
        assert full.ga.target_fitness is None and full.ga.max_generations == count
        assert full.ga.crossover == short.ga.crossover and full.sim == short.sim and full.genome == short.genome
    paper_mode = load_yaml("config/walk_paper_mode.yaml")
    assert paper_mode.sim == paper.sim and paper_mode.genome == paper.genome
    assert paper_mode.ga.target_fitness is None and paper_mode.ga.wall_time == walk.ga.wall_time
    walk_mlp = load_yaml("config/walk_mlp.yaml")
    assert walk_mlp.controller.family == "mlp" and walk_mlp.ga.initial_genes == 252 and walk_mlp.ga.cma_mean == "center"
    assert walk_mlp.controller.episodes == walk.controller.episodes and walk_mlp.ga.wall_time == walk.ga.wall_time
    # each ablation is series 2's full-length run with one change and 1,000 generations
    full2 = load_yaml("config/paper_series2_full.yaml")
    changes = {
        "elitism1": lambda c: c.ga.elitism == 1,
        "mutation20": lambda c: c.ga.mutation.rate == 0.2,
        "distance": lambda c: c.sim.fitness == "distance",
    }
    for name, changed in changes.items():
        ablation = load_yaml(f"config/paper_series2_{name}.yaml")
        assert changed(ablation) and not changed(full2) and ablation.ga.max_generations == 1000
        assert ablation.genome == full2.genome and ablation.seed == full2.seed
        same = [ablation.ga.selection == full2.ga.selection, ablation.ga.crossover == full2.ga.crossover]
        assert all(same) and (name == "distance" or ablation.sim == full2.sim)


def test_json_round_trip_is_exact():
    config = load_yaml("config/paper.yaml")
    assert RunConfig.from_json(config.to_json()) == config
    assert RunConfig.from_json(config.to_json()).to_json() == config.to_json()


def test_unflatten_turns_ros_names_into_sections():
    assert unflatten({"ga.population_size": 5, "seed": 1, "ga.crossover.rate": 0.2}) == {
        "ga": {"population_size": 5, "crossover": {"rate": 0.2}},
        "seed": 1,
    }


@pytest.mark.parametrize(
    "data,field",
    [
        ({"sed": 1}, "sed"),
        ({"seed": -1}, "seed"),
        ({"genome": {"encodng": "int"}}, "genome.encodng"),
        ({"coordinator": {"in_flight_per_worker": 0}}, "coordinator.in_flight_per_worker"),
        ({"coordinator": {"worker_timeout": 0.1, "heartbeat_period": 0.5}}, "coordinator.worker_timeout"),
        ({"coordinator": {"storage": "tape"}}, "coordinator.storage"),
        ({"ga": {"population_size": 1}}, "ga.population_size"),
        ({"sim": {"friction": -1.0}}, "sim.friction"),
        # valid alone, not together: every worker would refuse or never finish these runs
        ({"ga": {"initial_genes": 300}, "sim": {"max_genes": 250}}, "ga.initial_genes"),
        ({"genome": {"bodies": 11}}, "genome.bodies"),
        ({"ga": {"population_size": 1_000_000_000}}, "ga.population_size"),
    ],
)
def test_bad_values_are_refused_by_name(data, field):
    with pytest.raises(ConfigError) as err:
        RunConfig.from_dict(data)
    assert str(err.value).startswith(field + "=")


def test_the_memory_check_names_what_is_needed():
    with pytest.raises(ConfigError, match=r"GiB needed for 3 copies of 1000000000 genomes of up to 500 genes"):
        RunConfig.from_dict({"ga": {"population_size": 1_000_000_000}, "sim": {"max_genes": 500}})
    RunConfig.from_dict({"ga": {"population_size": 10_000}})  # the GA bench's largest population fits


@pytest.mark.parametrize(
    "data, problem",
    [
        (b"\xff\xfe binary", "must be UTF-8 text (byte 0 is not)"),
        (b"a: [unclosed\nb: 2\n", "must be valid YAML (expected ',' or ']', but got ':' at line 2, column 2)"),
        (b"a: " + b"[" * 5000 + b"]" * 5000 + b"\n", "must be YAML nested at most 100 deep (line 1)"),
    ],
)
def test_a_bad_config_file_is_named_in_one_line(tmp_path, data, problem):
    path = tmp_path / "bad.yaml"
    path.write_bytes(data)
    with pytest.raises(ConfigError) as err:
        load_yaml(path)
    assert str(path) in str(err.value) and problem in str(err.value) and "\n" not in str(err.value)


def test_load_yaml_names_the_file_problem(tmp_path):
    with pytest.raises(ConfigError, match="readable file"):
        load_yaml(tmp_path / "missing.yaml")
    bad = tmp_path / "bad.yaml"
    bad.write_text("a: [unclosed")
    with pytest.raises(ConfigError, match="valid YAML"):
        load_yaml(bad)
    plain = tmp_path / "plain.yaml"
    plain.write_text(yaml.safe_dump({"seed": 3, "ga": {"population_size": 7}}))
    assert load_yaml(plain).ga.population_size == 7


def test_batch_size_defaults_to_half_the_window_and_never_exceeds_it():
    assert RunConfig.from_dict({"coordinator": {"in_flight_per_worker": 2}}).coordinator.batch == 1
    assert RunConfig.from_dict({"coordinator": {"in_flight_per_worker": 12}}).coordinator.batch == 6
    assert RunConfig.from_dict({"coordinator": {"batch_size": 3}}).coordinator.batch == 3
    with pytest.raises(ConfigError, match="coordinator.batch_size"):
        RunConfig.from_dict({"coordinator": {"in_flight_per_worker": 2, "batch_size": 4}})


def test_recipes_allow_larger_windows_and_batches_than_full_genomes():
    big = {"in_flight_per_worker": 512, "batch_size": 256}
    recipes = RunConfig.from_dict({"coordinator": {**big, "genomes_on_wire": "recipes"}}).coordinator
    assert (recipes.in_flight_per_worker, recipes.batch) == (512, 256)
    with pytest.raises(
        ConfigError, match=r"coordinator.in_flight_per_worker.*\[1, 64\] with coordinator.genomes_on_wire: full"
    ):
        RunConfig.from_dict({"coordinator": big})
    with pytest.raises(ConfigError, match=r"coordinator.batch_size.*\[0, 1024\]"):
        RunConfig.from_dict(
            {"coordinator": {"in_flight_per_worker": 1024, "batch_size": 1025, "genomes_on_wire": "recipes"}}
        )
    with pytest.raises(ConfigError, match="coordinator.genomes_on_wire"):
        RunConfig.from_dict({"coordinator": {"genomes_on_wire": "seeds"}})


def test_exponent_floats_read_as_ros_reads_them(tmp_path):
    path = tmp_path / "exp.yaml"
    path.write_text("/**:\n  ros__parameters:\n    ga: {target_fitness: 1.0e9, population_size: 10}\n")
    config = load_yaml(path)
    assert config.ga.target_fitness == 1.0e9 and config.ga.population_size == 10


def test_every_bad_value_is_named_at_once():
    from npc_ga.errors import ConfigErrors

    data = {
        "seed": -1,
        "sim": {"friction": -1.0, "max_genes": 0},
        "ga": {"population_size": 1},
        "coordinator": {"storage": "tape"},
        "genome": {"encoding": "q"},
    }
    with pytest.raises(ConfigErrors) as err:
        RunConfig.from_dict(data)
    fields = [e.field for e in err.value.errors]
    assert sorted(fields) == sorted(
        ["seed", "sim.friction", "sim.max_genes", "ga.population_size", "coordinator.storage", "genome.encoding"]
    )
    assert all(f"{f}=" in str(err.value) for f in fields)
    assert isinstance(err.value, ConfigError) and err.value.field == fields[0]


def test_a_value_valid_with_the_others_given_is_not_named():
    # physics_dt 0.03 is wrong beside the default control_dt but right beside the one given
    from npc_ga.errors import ConfigErrors

    with pytest.raises(ConfigError) as err:
        RunConfig.from_dict({"sim": {"control_dt": 0.06, "physics_dt": 0.03, "friction": -1.0}})
    assert not isinstance(err.value, ConfigErrors) and err.value.field == "sim.friction"


@pytest.mark.parametrize(
    ("data", "field"),
    [
        (
            {"model": {"urdf": "package://example-robot-data/robots/g1_description/urdf/g1_29dof_rev_1_0.urdf"}},
            "model.urdf",
        ),
        (
            {
                "genome": {"kind": "controller"},
                "ga": {"initial_genes": 23},
                "model": {"urdf": "package://example-robot-data/robots/g1_description/urdf/g1_29dof_rev_1_0.urdf"},
            },
            "controller.family",
        ),
        ({"model": {"urdf": "a.urdf", "sdf": "b.sdf"}}, "model.sdf"),
        ({"model": {"collision": "some"}}, "model.collision"),
        ({"model": {"colour": "red"}}, "model.colour"),
    ],
)
def test_a_model_the_run_cannot_drive_is_refused_by_name(data, field):
    with pytest.raises(ConfigError) as info:
        RunConfig.from_dict(data)
    assert field in str(info.value)
