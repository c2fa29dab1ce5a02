"""Re-simulation reproduces the recorded evaluation exactly, from a real run's bag and from genome files."""

import json

import numpy as np
import pytest

from npc_ga.errors import ConfigError
from npc_ga.record import BagReader
from npc_ga.record.genome_file import export_genome
from npc_ga.watch.resimulate import compare, from_bag, from_genome_file, load_individual, resimulate


def test_every_individual_of_a_real_run_reproduces_its_evaluation(real_bag):
    reader = BagReader(real_bag)
    gens = reader.complete_generations()
    assert len(gens) >= 2
    checked = 0
    for g in (gens[0], gens[-1]):
        for ev in reader.generation(g).evaluations:
            replay = resimulate(from_bag(real_bag, generation=g, individual=ev["individual"]))
            assert replay.check.reproduced, replay.check.describe()
            assert replay.result.fitness == ev["fitness"] and replay.result.steps == ev["steps"]
            assert replay.result.end_reason.value == ev["end_reason"]
            assert replay.trajectory.frames == ev["steps"] + 1 or ev["end_reason"] != "max_length"
            checked += 1
    assert checked >= 8


def test_best_of_the_run_and_of_a_generation(real_bag):
    reader = BagReader(real_bag)
    top = max(reader.summaries(), key=lambda s: s["best_fitness"])
    ind = from_bag(real_bag, best=True)
    assert (ind.generation, ind.individual) == (top["generation"], top["best_individual"])
    replay = resimulate(ind)
    assert replay.check.reproduced
    assert replay.result.fitness == top["best_fitness"]
    assert "exactly" in replay.check.describe()
    g0 = from_bag(real_bag, generation=0, best=True)
    assert g0.individual == reader.generation(0).summary["best_individual"]


def test_exported_genome_file_reproduces_the_bag(real_bag, tmp_path):
    export_genome(BagReader(real_bag), tmp_path / "best.json", best=True)
    from_file = resimulate(load_individual(tmp_path / "best.json"))
    from_record = resimulate(from_bag(real_bag, best=True))
    assert from_file.check.reproduced, from_file.check.describe()
    assert from_file.trajectory.equals(from_record.trajectory)


def test_genome_file_with_growth_reproduces(genome_file, episode):
    assert episode.genes_appended > 0  # the file's walk includes the appended genes
    replay = resimulate(from_genome_file(genome_file))
    assert replay.check.reproduced, replay.check.describe()
    assert replay.result.genes_appended == 0
    assert replay.trajectory.equals(episode.trajectory)


def test_a_different_record_is_reported_by_field(genome_file, tmp_path):
    doc = json.loads(genome_file.read_text())
    doc["fitness"] += 1e-9
    doc["end_reason"] = "flight"
    bad = tmp_path / "bad.json"
    bad.write_text(json.dumps(doc))
    check = resimulate(from_genome_file(bad)).check
    assert not check.reproduced
    assert check.mismatches == ("fitness", "end_reason")
    assert "DOES NOT" in check.describe() and "fitness" in check.describe()


def test_no_record_is_not_called_reproduced(episode):
    check = compare(None, episode)
    assert not check.reproduced and "no recorded evaluation" in check.describe()


def test_genome_file_refuses_bag_options(genome_file):
    with pytest.raises(ConfigError, match="genome file holds one individual"):
        load_individual(genome_file, best=True)


def test_individual_genes_are_float32_rows(real_bag):
    ind = from_bag(real_bag, generation=1, individual=0)
    assert ind.genes.dtype == np.float32 and ind.genes.shape[1] == 36
