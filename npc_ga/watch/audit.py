"""`npc-ga audit`: re-simulate a bag's recorded evaluations and name those that do not match their genome.

An episode is a pure function of (config, genome, growth seed, generation), so
every recorded evaluation can be checked by simulating its genome again. An
evaluation that differs was not computed from that genome by this physics: a
worker that lied, a different build, or a bag changed after the fact. The audit
names each, and counts them per worker, so that a lying worker stands out.
"""

from __future__ import annotations

from collections import Counter
from dataclasses import dataclass, field

import numpy as np

from npc_ga.errors import ConfigError


@dataclass(frozen=True)
class Mismatch:
    """One recorded evaluation that its genome does not reproduce."""

    generation: int
    individual: int
    worker: str
    fields: tuple  # the differing fields
    recorded: dict
    got: dict

    def describe(self) -> str:
        diffs = ", ".join(f"{k} recorded {self.recorded[k]!r}, simulated {self.got[k]!r}" for k in self.fields)
        return f"generation {self.generation} individual {self.individual} (worker {self.worker}): {diffs}"


@dataclass
class AuditReport:
    """What `npc-ga audit` found."""

    audited: int = 0
    recorded: int = 0
    mismatches: list = field(default_factory=list)
    per_worker: Counter = field(default_factory=Counter)  # worker -> evaluations audited

    def lines(self) -> list[str]:
        """Every mismatch, the workers that sent them, then the total."""
        out = [m.describe() for m in self.mismatches]
        bad = Counter(m.worker for m in self.mismatches)
        for worker, count in sorted(bad.items()):
            out.append(f"worker {worker}: {count} of {self.per_worker[worker]} audited evaluations do not match")
        out.append(
            f"audited {self.audited} of {self.recorded} recorded evaluations: "
            + (f"{len(self.mismatches)} do not match their genome" if self.mismatches else "every one matches")
        )
        return out


def audit(reader, sample: float = 1.0, seed: int = 0) -> AuditReport:
    """Re-simulate the evaluations of every complete generation of `reader`'s bag, or a share of them.

    Args:
        reader: an open BagReader.
        sample: the share of each generation's evaluations to re-simulate, in (0, 1];
            the best of each generation is always among them.
        seed: seed of the sample's draw.

    Raises:
        ConfigError: a bad sample share.
        BagError: the bag is unreadable, or an evaluation's run is not described in it.
    """
    from npc_ga.config import RunConfig
    from npc_ga.sim.behaviour import make_simulator
    from npc_ga.watch.resimulate import CHECKED, compare

    if isinstance(sample, bool) or not isinstance(sample, (int, float)) or not 0 < sample <= 1:
        raise ConfigError("--sample", sample, "a share in (0, 1]")
    rng = np.random.default_rng(seed)
    simulators: dict = {}
    report = AuditReport()
    for g in reader.complete_generations():
        gen = reader.generation(g)
        evaluations = {e["individual"]: e for e in gen.evaluations}
        report.recorded += len(evaluations)
        genomes = [x for x in gen.genomes if x["individual"] in evaluations]
        if sample < 1:
            keep = rng.random(len(genomes)) < sample
            keep |= np.array([x["individual"] == gen.summary["best_individual"] for x in genomes], dtype=bool)
            genomes = [x for x, k in zip(genomes, keep) if k]
        for genome in genomes:
            run_id = genome["run_id"]
            if run_id not in simulators:
                config = RunConfig.from_json(reader.run_description(run_id)["config_json"])
                simulators[run_id] = make_simulator(config)
            ev = evaluations[genome["individual"]]
            result = simulators[run_id].evaluate(
                np.asarray(genome["forces"], dtype=np.float32), growth_seed=int(genome["growth_seed"]), generation=g
            )
            check = compare({k: ev[k] for k in CHECKED + ("genes_appended",)}, result)
            report.audited += 1
            report.per_worker[ev["worker"]] += 1
            # a failed episode's NaN is data: NaN recorded and NaN simulated agree
            fields_ = tuple(k for k in check.mismatches if not (_nan(check.recorded[k]) and _nan(check.got[k])))
            if fields_:
                report.mismatches.append(
                    Mismatch(g, genome["individual"], ev["worker"], fields_, check.recorded, check.got)
                )
    return report


def _nan(value) -> bool:
    return isinstance(value, float) and value != value
