"""Resume refuses a bag it cannot continue with a BagError that names the bag, never another error."""

import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).parent / "record"))  # bagdata

from bagdata import TYPES, generation_messages, run_description  # noqa: E402

from npc_ga.config import RunConfig  # noqa: E402
from npc_ga.record import BagWriter  # noqa: E402
from npc_ga.record.errors import BagError  # noqa: E402
from npc_ga.record.msgtypes import encode  # noqa: E402
from npc_ga.record.topics import TOPIC_RUN, TYPE_RUN  # noqa: E402
from npc_ga.resume import rebuild_engine  # noqa: E402

CONFIG = RunConfig.from_dict({"seed": 7, "ga": {"population_size": 4, "initial_genes": 20}})


def _bag(path: Path, config: RunConfig, generations) -> Path:
    """Write a bag as the coordinator does, with random genomes (not what the engine breeds)."""
    description = dict(run_description(), config_json=config.to_json())
    with BagWriter(path) as w:
        w.write(TOPIC_RUN, encode(description, TYPE_RUN), 1)
        w.end_generation()
        for g in generations:
            for topic, fields, t in generation_messages(g, 4, 20):
                w.write(topic, encode(fields, TYPES[topic]), t)
            w.end_generation()
    return path


@pytest.mark.parametrize(
    ("generations", "config", "problem"),
    [
        ([0, 1], RunConfig.from_dict({**CONFIG.to_dict(), "seed": 8}), "another config or seed"),
        ([], CONFIG, "no complete generation"),
        ([0, 1], CONFIG, "generation 0 individual 0 differs"),
        ([3], CONFIG, "generation 0 is missing"),
    ],
)
def test_a_bag_that_cannot_be_resumed_raises_bag_error(tmp_path, generations, config, problem):
    bag = _bag(tmp_path / "bag", CONFIG, generations)
    with pytest.raises(BagError, match=problem) as info:
        rebuild_engine(bag, config)
    assert info.value.path == str(bag)
