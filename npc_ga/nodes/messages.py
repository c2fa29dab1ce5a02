"""Conversions between npc_ga_msgs messages and the core's arrays and results.

Validation of what arrives on a topic lives here too: a message is checked field
by field, and a bad one raises ConfigError naming the field, never a crash in a
callback.
"""

from __future__ import annotations

import array
import math
from typing import NamedTuple

import numpy as np

from npc_ga.errors import ConfigError
from npc_ga.genes import GeneSpec
from npc_ga.nodes import cdr
from npc_ga.nodes.cdr import EvaluationFields
from npc_ga.sim.result import EndReason
from npc_ga_msgs.msg import Evaluation, GenerationSummary, Genome, Validation

UINT64_MAX = 2**64 - 1
END_REASONS = tuple(r.value for r in EndReason)


def genome_msg(run_id: str, generation: int, candidate, worker: str, attempt: int) -> Genome:
    """Return the Genome message that sends `candidate` to `worker`."""
    genome = np.ascontiguousarray(candidate.genome, dtype=np.float32)
    msg = Genome()
    msg.run_id = run_id
    msg.generation = int(generation)
    msg.individual = int(candidate.index)
    msg.worker = worker
    msg.attempt = int(attempt)
    msg.gene_count = int(genome.shape[0])
    msg.body_count = int(genome.shape[1] // 3)  # 0 for a controller: one parameter per gene
    msg.growth_seed = int(candidate.growth_seed) & UINT64_MAX
    # array.array from raw bytes costs microseconds; assigning an ndarray costs ~0.5 ms.
    msg.forces = array.array("f", genome.tobytes())
    msg.parents = array.array("i", [int(p) for p in candidate.parents])
    msg.origin = str(candidate.operator)
    return msg


class RebuiltGenome(NamedTuple):
    """A genome that a worker rebuilt from its recipe: the fields of a Genome message that
    the worker reads, with the genes in hand, not packed into a message to unpack again."""

    run_id: str
    generation: int
    individual: int
    worker: str
    attempt: int
    growth_seed: int
    genes: np.ndarray  # (gene_count, size) float32, as a Genome message carries them


def genome_from_msg(msg: Genome | RebuiltGenome, spec: GeneSpec, max_genes: int) -> np.ndarray:
    """Return the (gene_count, size) genome carried by `msg`, its sizes checked against `spec`.

    The values (finite, in range) are checked once, by Simulator.evaluate, which
    refuses a bad genome with the same ConfigError before DART sees it.

    Raises:
        ConfigError: naming the field whose size is inconsistent.
    """
    if isinstance(msg, RebuiltGenome):
        genes = msg.genes
        if genes.ndim != 2 or genes.shape[1] != spec.size or not 1 <= genes.shape[0] <= max_genes:
            raise ConfigError("genome", f"shape {genes.shape}", f"(1 to {max_genes}, {spec.size})")
        return genes
    if msg.body_count != spec.message_bodies:
        raise ConfigError(
            "Genome.body_count",
            msg.body_count,
            f"{spec.message_bodies} (the run's body count; 0 for a controller genome)",
        )
    if not 1 <= msg.gene_count <= max_genes:
        raise ConfigError("Genome.gene_count", msg.gene_count, f"in [1, {max_genes}]")
    expected = msg.gene_count * spec.size
    forces = np.frombuffer(msg.forces, dtype=np.float32) if len(msg.forces) else np.zeros(0, np.float32)
    if forces.size != expected:
        raise ConfigError("Genome.forces", f"{forces.size} values", f"gene_count x {spec.size} = {expected} values")
    return forces.reshape(msg.gene_count, spec.size)


def evaluation_fields(genome, worker: str, result) -> EvaluationFields:
    """Return the fields of the Evaluation of `result` for the genome (message) it answers."""
    return EvaluationFields(
        genome.run_id,
        genome.generation,
        genome.individual,
        worker,
        genome.attempt,
        float(result.fitness),
        float(result.distance),
        int(result.steps),
        int(result.genes_appended),
        str(getattr(result.end_reason, "value", result.end_reason)),
        float(result.sim_time),
        float(result.wall_time),
    )


def evaluation_msg(genome: Genome, worker: str, result) -> Evaluation:
    """Return the Evaluation message of `result` for the genome message it answers."""
    return Evaluation(**evaluation_fields(genome, worker, result)._asdict())


def episode_evaluation(answers) -> Evaluation:
    """Return the Evaluation of a genome from the answers to its N episode tasks, in episode order.

    The numbers are `expectation`'s, the same as one worker's `evaluate` of the
    whole genome; the worker and attempt are those of episode 0's answer.
    """
    from npc_ga.sim.behaviour import episode_result
    from npc_ga.sim.result import expectation

    first = answers[0]  # it carries the run, generation, individual and attempt, as a Genome does
    return evaluation_msg(first, first.worker, expectation([episode_result(a) for a in answers]))


def check_evaluation(msg: Evaluation, negative_fitness: bool = False, episode: bool = False) -> None:
    """Refuse an Evaluation whose numbers cannot come from a real episode.

    A NaN fitness is allowed: a failed episode is data and ranks last.

    Args:
        msg: the evaluation.
        negative_fitness: whether the run's fitness can be below 0 (a controller's
            reward can; the paper's R = L x T cannot).
        episode: it answers one episode task, whose distance is signed.

    Raises:
        ConfigError: naming the bad field.
    """
    for name in ("fitness", "distance"):
        value = getattr(msg, name)
        signed = negative_fitness if name == "fitness" else episode
        below = not math.isnan(value) and value < 0 and not signed
        if math.isinf(value) or below:
            allowed = "finite" if signed else "finite and >= 0"
            raise ConfigError(f"Evaluation.{name}", value, f"{allowed}, or NaN for a failed episode")
    for name in ("sim_time", "wall_time"):
        value = getattr(msg, name)
        if not math.isfinite(value) or value < 0:
            raise ConfigError(f"Evaluation.{name}", value, "finite and >= 0")
    if msg.end_reason not in END_REASONS:
        raise ConfigError("Evaluation.end_reason", msg.end_reason[:40], f"one of {END_REASONS}")


def refused_evaluations(columns, negative_fitness: bool = False, episode: bool = False) -> np.ndarray:
    """Return, per evaluation of a batch's columns (cdr.EvaluationColumns), whether
    check_evaluation refuses it: its rules, for a whole batch at once, on the facts the
    reader noted of each record's numbers (cdr.FACTS).

    Args are check_evaluation's.
    """
    rows, facts = columns.rows, cdr.FACTS
    refusing = facts["fitness_inf"] | facts["distance_inf"] | facts["time_bad"]
    if not negative_fitness:
        refusing |= facts["fitness_negative"]
    if not episode:
        refusing |= facts["distance_negative"]
    refused = (rows["facts"] & refusing) != 0
    ends = [end not in END_REASONS for _, _, end in columns.texts]
    if any(ends):
        refused |= np.array(ends)[rows["text"]]
    return refused


def summary_msg(
    run_id: str,
    stats,
    best_eval,
    *,
    resent: int,
    dropped: int,
    workers_alive: int,
    wall_time: float,
    evaluations: int,
    stop_reason: str,
) -> GenerationSummary:
    """Return the GenerationSummary message of one finished generation."""
    msg = GenerationSummary()
    msg.run_id = run_id
    msg.generation = int(stats.generation)
    msg.best_fitness = float(stats.best)
    msg.mean_fitness = float(stats.mean)
    msg.median_fitness = float(stats.median)
    msg.worst_fitness = float(stats.worst)
    msg.best_individual = int(stats.best_index)
    msg.best_distance = float(best_eval.distance) if best_eval is not None else 0.0
    msg.best_steps = int(best_eval.steps) if best_eval is not None else 0
    msg.diversity = float(stats.diversity)
    msg.genes_mean = float(stats.genes_mean)
    msg.genes_min = int(stats.genes_min)
    msg.genes_max = int(stats.genes_max)
    msg.evaluations_total = int(stats.evaluations)
    msg.resent = int(resent)
    msg.dropped = int(dropped)
    msg.workers_alive = int(workers_alive)
    msg.wall_time = float(wall_time)
    msg.evaluations_per_s = float(evaluations / wall_time) if wall_time > 0 else 0.0
    msg.stop_reason = stop_reason or ""
    return msg


def validation_msg(run_id: str, finalist, controller, stamp) -> Validation:
    """Return the Validation message of a leader's validation (a watch.select.Finalist) under
    `controller` (the run's ControllerConfig: the validation's lengths and counts)."""
    msg = Validation()
    msg.run_id = run_id
    msg.generation = int(finalist.generation)
    msg.individual = int(finalist.individual)
    msg.training_fitness = float(finalist.fitness)
    msg.nominal_seconds = float(controller.validate_seconds)
    msg.nominal_walked = bool(finalist.nominal_walked)
    msg.nominal_distance = float(finalist.nominal_distance)
    msg.nominal_time = float(finalist.nominal_time)
    msg.episodes = int(controller.validate_episodes)
    msg.walked = int(finalist.walked)
    msg.mean_reward = float(finalist.mean_reward)
    msg.sim_time = float(finalist.sim_time)
    msg.stamp = stamp
    return msg
