"""npc-ga audit: every recorded evaluation of a real run re-simulates; a changed one is named with its worker."""

from __future__ import annotations

from npc_ga.cli import main
from npc_ga.record import BagReader, BagWriter
from npc_ga.record.msgtypes import decode, encode
from npc_ga.record.topics import TOPIC_EVALUATIONS, TOPIC_GENERATIONS, TOPIC_RUN, TYPE_EVALUATION


def forged_copy(src, dst, generation: int, individual: int, worker: str):
    """Copy a bag, with the fitness of one evaluation raised and its worker renamed: a liar's answer."""
    with BagReader(src) as reader, BagWriter(dst) as writer:
        for topic, _msgtype, t, data in reader.messages():
            if topic == TOPIC_EVALUATIONS:
                ev = decode(data, TYPE_EVALUATION)
                if (ev["generation"], ev["individual"]) == (generation, individual):
                    ev.update(fitness=ev["fitness"] + 1000.0, worker=worker)
                    data = encode(ev, TYPE_EVALUATION)
            writer.write(topic, data, t)
            if topic in (TOPIC_RUN, TOPIC_GENERATIONS):
                writer.end_generation()
    return dst


def test_every_evaluation_of_a_real_run_matches_its_genome(real_bag, capsys):
    assert main(["audit", str(real_bag)]) == 0
    out = capsys.readouterr().out.strip().splitlines()
    total = sum(len(BagReader(real_bag).generation(g).evaluations) for g in BagReader(real_bag).complete_generations())
    assert out == [f"audited {total} of {total} recorded evaluations: every one matches"]


def test_a_forged_evaluation_is_named_with_its_worker(real_bag, tmp_path, capsys):
    bag = forged_copy(real_bag, tmp_path / "forged", 1, 2, "liar")
    assert main(["audit", str(bag)]) == 1
    out = capsys.readouterr().out.strip().splitlines()
    assert out[0].startswith("generation 1 individual 2 (worker liar): fitness recorded")
    assert out[1] == "worker liar: 1 of 1 audited evaluations do not match"
    assert out[-1].endswith(": 1 do not match their genome")


def test_a_sample_audits_fewer_but_always_each_generations_best(real_bag, tmp_path, capsys):
    reader = BagReader(real_bag)
    generations = reader.complete_generations()
    total = sum(len(reader.generation(g).evaluations) for g in generations)
    best = reader.generation(1).summary["best_individual"]
    bag = forged_copy(real_bag, tmp_path / "forged_best", 1, best, "liar")
    assert main(["audit", str(bag), "--sample", "0.01"]) == 1
    out = capsys.readouterr().out.strip().splitlines()
    assert out[0].startswith(f"generation 1 individual {best} (worker liar)")
    audited = int(out[-1].split()[1])
    assert len(generations) <= audited < total
    assert main(["audit", str(real_bag), "--sample", "1.5"]) == 2
    assert "--sample" in capsys.readouterr().err
