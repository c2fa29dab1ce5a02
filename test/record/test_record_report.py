"""Reports, CSV, plot and the genome file round trip."""

import csv
import json

import numpy as np
import pytest
from bagdata import RUN_ID, T0, TYPES, encode, generation_messages, run_description, summary

from npc_ga.record import BagReader, BagWriter
from npc_ga.record.errors import GenomeFileError
from npc_ga.record.genome_file import export_genome, load_genome
from npc_ga.record.report import (
    end_reason_counts,
    fitness_label,
    format_report,
    key_generations,
    plot_fitness,
    summary_fields,
    write_csv,
    write_ends_csv,
)
from npc_ga.record.topics import TOPIC_EVALUATIONS, TOPIC_RUN


def test_key_generations_follow_changes_of_best_fitness():
    best = [3.05, 3.05, 11.21, 11.21, 11.21, 13.78, 12.0, 12.0]
    rows = key_generations([summary(g, [b, 0.0], 0) for g, b in enumerate(best)])
    assert [(r["generation"], r["best_fitness"]) for r in rows] == [(0, 3.05), (2, 11.21), (5, 13.78), (6, 12.0)]
    assert key_generations([]) == []


def test_report_csv_and_plot_agree_with_summaries(small_bag, tmp_path):
    path, written = small_bag
    with BagReader(path) as r:
        summaries = r.summaries()
        text = format_report(r)
    assert RUN_ID in text and "seed 7" in text and "5 complete (0..4)" in text
    best = max(summaries, key=lambda s: s["best_fitness"])
    assert f"{best['best_fitness']:.4f} in generation {best['generation']}" in text
    for row in key_generations(summaries):
        assert f"{row['best_fitness']:>12.4f}" in text
    write_csv(summaries, tmp_path / "s.csv")
    with open(tmp_path / "s.csv", newline="") as f:
        rows = list(csv.DictReader(f))
    assert list(rows[0]) == summary_fields()
    for row, s in zip(rows, summaries, strict=True):
        for k, v in s.items():
            assert type(v)(row[k]) == v
    plot_fitness(summaries, tmp_path / "f.png")
    assert (tmp_path / "f.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_export_then_load_genome(small_bag, tmp_path):
    path, _ = small_bag
    with BagReader(path) as r:
        doc = export_genome(r, tmp_path / "best.json", best=True)
        best = max(r.summaries(), key=lambda s: s["best_fitness"])
        gen = r.generation(best["generation"])
        genes, meta = load_genome(tmp_path / "best.json")
        assert (meta["generation"], meta["individual"]) == (best["generation"], best["best_individual"])
        np.testing.assert_array_equal(genes, gen.genomes[best["best_individual"]]["forces"])
        assert genes.dtype == np.float32 and genes.shape[1] == 36
        assert meta["fitness"] == best["best_fitness"]
        assert json.loads(meta["config_json"])["genome"]["bodies"] == 12
        assert meta["gene_spec"] == {"bodies": 12, "low": -100.0, "high": 100.0, "encoding": "int", "kind": "forces"}
        export_genome(r, tmp_path / "g2i3.json", generation=2, individual=3)
        genes, meta = load_genome(tmp_path / "g2i3.json")
        np.testing.assert_array_equal(genes, r.generation(2).genomes[3]["forces"])
        with pytest.raises(FileExistsError):
            export_genome(r, tmp_path / "best.json", best=True)
    assert doc["format"] == "npc_ga.genome"


@pytest.mark.parametrize(
    "change, field",
    [
        (lambda d: d.pop("genes"), "genes"),
        (lambda d: d.update(format="other"), "format"),
        (lambda d: d.update(version=2), "version"),
        (lambda d: d.update(gene_count=1), "genes"),
        (lambda d: d["genes"][1].pop(), "genes[1]"),
        (lambda d: d["genes"][0].__setitem__(4, 500.0), "genes[0,4]"),
        (lambda d: d["genes"][0].__setitem__(4, "x"), "genes[0][4]"),
        (lambda d: d.update(generation="2"), "generation"),
        (lambda d: d["gene_spec"].pop("low"), "gene_spec.low"),
    ],
)
def test_load_genome_names_the_bad_field(small_bag, tmp_path, change, field):
    path, _ = small_bag
    with BagReader(path) as r:
        export_genome(r, tmp_path / "g.json", best=True)
    doc = json.loads((tmp_path / "g.json").read_text())
    change(doc)
    (tmp_path / "g.json").write_text(json.dumps(doc))
    with pytest.raises(GenomeFileError) as info:
        load_genome(tmp_path / "g.json")
    assert info.value.field == field and "g.json" in str(info.value)


def test_npc_ga_export_takes_the_best_by_default_and_never_overwrites(small_bag, tmp_path, capsys):
    from npc_ga.cli import main

    path, _ = small_bag
    out = tmp_path / "best.json"
    assert main(["export", str(path), "-o", str(out)]) == 0
    with BagReader(path) as r:
        best = max(r.summaries(), key=lambda s: s["best_fitness"])
    _genes, meta = load_genome(out)
    assert (meta["generation"], meta["individual"]) == (best["generation"], best["best_individual"])
    assert f"generation {best['generation']} individual {best['best_individual']}" in capsys.readouterr().out
    before = out.read_bytes()
    assert main(["export", str(path), "--generation", "1", "--individual", "0", "-o", str(out)]) == 2
    assert capsys.readouterr().err.strip() == f"npc-ga export: {out} exists (never overwritten)"
    assert out.read_bytes() == before


def test_report_names_the_repair_command(tmp_path):
    from bagdata import write_run

    path = tmp_path / "bag"
    w = BagWriter(path)
    write_run(w, 2)
    w.end_generation()  # left open, as by a killed coordinator
    with BagReader(path) as r:
        assert r.needs_repair
        assert "`npc-ga repair`" in format_report(r).splitlines()[0]
    w.close()


def test_end_reasons_are_counted_per_generation(tmp_path):
    """Each generation's answers by end reason: a re-sent answer counts once, the later one; a
    foreign run's answer not at all."""
    path = tmp_path / "bag"
    reasons = ["fall", "flight", "max_length", "fall"]
    with BagWriter(path) as w:
        w.write(TOPIC_RUN, encode(run_description(), TYPES[TOPIC_RUN]), T0)
        for g in range(3):
            for topic, fields, t in generation_messages(g, 4, 10):
                if topic == TOPIC_EVALUATIONS:
                    fields = {**fields, "end_reason": reasons[(fields["individual"] + g) % 4]}
                w.write(topic, encode(fields, TYPES[topic]), t)
                if topic == TOPIC_EVALUATIONS and fields["individual"] == 0:
                    w.write(topic, encode({**fields, "end_reason": "unstable", "attempt": 1}, TYPES[topic]), t + 1)
                    w.write(topic, encode({**fields, "run_id": "other", "end_reason": "flight"}, TYPES[topic]), t + 2)
            w.end_generation()
    with BagReader(path) as r:
        rows = end_reason_counts(r)
        label = fitness_label(r)
    assert [row["generation"] for row in rows] == [0, 1, 2]
    for g, row in enumerate(rows):
        expected = {"fall": 0, "flight": 0, "unstable": 1, "max_length": 0}
        for i in range(1, 4):
            expected[reasons[(i + g) % 4]] += 1
        assert {k: row[k] for k in expected} == expected
        assert sum(row[k] for k in expected) == 4
    write_ends_csv(rows, tmp_path / "ends.csv")
    with open(tmp_path / "ends.csv", newline="") as f:
        back = list(csv.DictReader(f))
    assert [int(b["unstable"]) for b in back] == [1, 1, 1]
    assert label == "fitness R = L * T"
