"""npc-ga select: the most robust of a run's best controllers, on held-out episodes, whatever their fitness."""

from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).parents[1] / "record"))  # bagdata

from bagdata import TYPES, generation_messages, run_description  # noqa: E402

from npc_ga.cli import main  # noqa: E402
from npc_ga.config import RunConfig  # noqa: E402
from npc_ga.record import BagWriter  # noqa: E402
from npc_ga.record.genome_file import load_genome  # noqa: E402
from npc_ga.record.msgtypes import encode  # noqa: E402
from npc_ga.record.topics import TOPIC_EVALUATIONS, TOPIC_GENOMES, TOPIC_RUN, TYPE_RUN  # noqa: E402

ROOT = Path(__file__).resolve().parents[2]
WALKER = ROOT / "docs" / "walking" / "cma_seed2_best.json"  # a controller that walks, pushed or not


def controller_bag(path: Path) -> tuple[Path, np.ndarray]:
    """A two-generation controller run whose best recorded fitness is a controller that falls.

    Generation 0: the walker (fitness 1) and one that falls at once (fitness 9); generation 1
    keeps both (elitism), with other fitness: the same genomes, to be tried once each.
    """
    walker = np.asarray(json.loads(WALKER.read_text())["genes"], dtype=np.float32).reshape(-1)
    faller = np.zeros_like(walker)
    config = RunConfig.from_json(json.loads(WALKER.read_text())["config_json"])
    description = dict(run_description(seed=config.seed), config_json=config.to_json(), body_count=0, gene_size=1)
    fitness = {0: (1.0, 9.0), 1: (2.0, 8.0)}
    with BagWriter(path) as w:
        w.write(TOPIC_RUN, encode(description, TYPE_RUN), 1)
        w.end_generation()
        for g in (0, 1):
            for topic, fields, t in generation_messages(g, 2, len(walker)):
                i = fields.get("individual")
                if topic == TOPIC_GENOMES:
                    fields.update(gene_count=len(walker), body_count=0, forces=(walker, faller)[i].copy())
                elif topic == TOPIC_EVALUATIONS:
                    fields.update(fitness=fitness[g][i])
                else:
                    fields.update(best_fitness=max(fitness[g]), best_individual=1)
                w.write(topic, encode(fields, TYPES[topic]), t)
            w.end_generation()
    return path, walker


def test_select_picks_the_walker_over_a_fitter_faller_and_writes_it(tmp_path, capsys):
    bag, walker = controller_bag(tmp_path / "bag")
    out = tmp_path / "pick.json"
    argv = ["select", str(bag), "--top", "3", "--episodes", "2", "--seconds", "10", "-o", str(out)]
    assert main(argv) == 0
    lines = capsys.readouterr().out.strip().splitlines()
    pick = json.loads(lines[-1])
    # two distinct genomes only, though four were recorded; the walker first
    assert len([line for line in lines if line.strip()[:1].isdigit()]) == 2
    assert (pick["generation"], pick["individual"]) == (1, 0)  # its best-scoring record
    assert pick["nominal_walked"] is True and pick["walked"] == 2
    assert "falls" in lines[2] and lines[1].endswith("<- picked")
    genes, meta = load_genome(out)
    assert np.array_equal(genes.reshape(-1), walker) and (meta["generation"], meta["individual"]) == (1, 0)
    # the pick is never written over an existing file
    assert main(argv) == 2 and "exists (never overwritten)" in capsys.readouterr().err


@pytest.mark.parametrize(("flag", "value"), [("--top", "0"), ("--episodes", "-1"), ("--jobs", "0")])
def test_select_refuses_bad_counts_by_name(tmp_path, capsys, flag, value):
    bag, _ = controller_bag(tmp_path / "bag")
    assert main(["select", str(bag), flag, value]) != 0
    assert flag in capsys.readouterr().err


def test_select_gives_the_same_table_on_any_number_of_processes(tmp_path, capsys):
    bag, _ = controller_bag(tmp_path / "bag")
    argv = ["select", str(bag), "--top", "3", "--episodes", "2", "--seconds", "10"]
    outputs = []
    for jobs in ("1", "2"):
        assert main([*argv, "--jobs", jobs]) == 0
        outputs.append(capsys.readouterr().out)
    assert outputs[0] == outputs[1] and "<- picked" in outputs[0]
